// The CPU pipeline's hierarchy: the G-buffer by primary rays and its mips, the discontinuity
// pyramid (with the visibility marks by shadow rays) and the refinement that picks the texels
// the gather shades.
#include <bit>
#include <cmath>

#include "renderer/cpu/frame_state.h"

namespace arealight::cpu {

namespace {

// Rows [y0, y1) of `out`, the 2x2 box filter of `in` (out has its size already).
void box_down_rows(const Plane& in, Plane& out, int y0, int y1) {
  for (int y = y0; y < y1; ++y) {
    for (int x = 0; x < out.w; ++x) {
      glm::vec4 s(0.0f);
      for (int dy = 0; dy < 2; ++dy)
        for (int dx = 0; dx < 2; ++dx) s += in.clamped(2 * x + dx, 2 * y + dy);
      out.at(x, y) = 0.25f * s;
    }
  }
}

// G-buffer level L from level L - 1, by rows on every thread.
void mip_level(FrameState& f, int L) {
  const GLevel& up = f.ws.gb[std::size_t(L - 1)];
  GLevel& g = f.ws.gb[std::size_t(L)];
  const int w = std::max(1, up.position.w / 2), h = std::max(1, up.position.h / 2);
  for (Plane* p : {&g.position, &g.normal, &g.albedo, &g.emission}) p->reshape(w, h);
  parallel_for(h, f.threads, 8, [&](int y0, int y1) {
    box_down_rows(up.position, g.position, y0, y1);
    box_down_rows(up.normal, g.normal, y0, y1);
    box_down_rows(up.albedo, g.albedo, y0, y1);
    box_down_rows(up.emission, g.emission, y0, y1);
  });
}

bool covered_footprint(const std::vector<DLevel>& d, int x, int y, int level) {
  return d[std::size_t(level)].marks.clamped(x, y).b > 0.0f;
}

// The four neighbours the edge tests compare a texel with.
constexpr int kNeighbours[4][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};

// Level 0's marks: depth and normal edges against the four neighbours, and coverage.
void mark_edges(FrameState& f) {
  const int w = f.w, h = f.h;
  const RenderSettings& settings = f.settings;
  DLevel& d0 = f.ws.pyr[0];
  d0.marks.reshape(w, h);
  d0.nmin.reshape(w, h);
  d0.nmax.reshape(w, h);
  const Plane& pos = f.ws.gb[0].position;
  const Plane& nrm = f.ws.gb[0].normal;
  parallel_for(h, f.threads, 16, [&](int y0, int y1) {
    for (int y = y0; y < y1; ++y) {
      for (int x = 0; x < w; ++x) {
        const glm::vec4 p = pos.at(x, y);
        const glm::vec3 n = rgb(nrm.at(x, y));
        const bool covered = p.w > 0.0f;
        float depth_edge = 0.0f, normal_edge = 0.0f;
        for (const auto& o : kNeighbours) {
          const int qx = std::clamp(x + o[0], 0, w - 1), qy = std::clamp(y + o[1], 0, h - 1);
          const glm::vec4 q = pos.at(qx, qy);
          const bool cq = q.w > 0.0f;
          if (covered != cq) {
            depth_edge = 1.0f;
          } else if (covered) {
            if (std::abs(q.w - p.w) > settings.depth_threshold * std::min(q.w, p.w))
              depth_edge = 1.0f;
            if (1.0f - glm::dot(n, rgb(nrm.at(qx, qy))) > settings.normal_threshold)
              normal_edge = 1.0f;
          }
        }
        d0.marks.at(x, y) = {depth_edge, normal_edge, covered ? 1.0f : 0.0f, 0.0f};
        d0.nmin.at(x, y) = covered ? glm::vec4(n, 0.0f) : glm::vec4(1e4f);
        d0.nmax.at(x, y) = covered ? glm::vec4(n, 0.0f) : glm::vec4(-1e4f);
      }
    }
  });
}

// Row y of level L's marks (`out`, sized already) from level L - 1's (`in`).
void reduce_row(const DLevel& in, DLevel& out, int y) {
  const int ow = out.marks.w, oh = out.marks.h;
  for (int x = 0; x < ow; ++x) {
    // Odd sizes: the last texel also takes the leftover row/column below it.
    const int ex = std::min(2 * x + 2 + (x == ow - 1 ? in.marks.w - 2 * ow : 0), in.marks.w);
    const int ey = std::min(2 * y + 2 + (y == oh - 1 ? in.marks.h - 2 * oh : 0), in.marks.h);
    glm::vec4 m(0.0f), lo(1e4f), hi(-1e4f);
    for (int qy = 2 * y; qy < ey; ++qy) {
      for (int qx = 2 * x; qx < ex; ++qx) {
        m = glm::max(m, in.marks.at(qx, qy));
        lo = glm::min(lo, in.nmin.at(qx, qy));
        hi = glm::max(hi, in.nmax.at(qx, qy));
      }
    }
    out.marks.at(x, y) = m;
    out.nmin.at(x, y) = lo;
    out.nmax.at(x, y) = hi;
  }
}

// Level L's marks from level L - 1's: the max of the marks and the range of the normals.
void reduce_level(FrameState& f, int L) {
  const DLevel& in = f.ws.pyr[std::size_t(L - 1)];
  DLevel& out = f.ws.pyr[std::size_t(L)];
  const int ow = std::max(1, f.w >> L), oh = std::max(1, f.h >> L);
  out.marks.reshape(ow, oh);
  out.nmin.reshape(ow, oh);
  out.nmax.reshape(ow, oh);
  parallel_for(oh, f.threads, 8, [&](int y0, int y1) {
    for (int y = y0; y < y1; ++y) reduce_row(in, out, y);
  });
}

// shaders/visibility_marks.comp with shadow rays: per texel of level L, a bit per sampled VPL
// that it sees.
std::vector<std::uint32_t> visibility_bits(FrameState& f, int L, const std::vector<int>& subset,
                                           int sampled) {
  const int ow = f.ws.pyr[std::size_t(L)].marks.w, oh = f.ws.pyr[std::size_t(L)].marks.h;
  std::vector<std::uint32_t> bits(std::size_t(ow) * std::size_t(oh), 0u);
  const Plane& lpos = f.ws.gb[std::size_t(L)].position;
  const Plane& lnrm = f.ws.gb[std::size_t(L)].normal;
  const std::vector<VplRecord>& vpls = f.vpls();
  parallel_for(oh, f.threads, 2, [&](int y0, int y1) {
    std::vector<RTCRay> batch;
    std::vector<int> which;
    std::uint64_t cast = 0;
    for (int y = y0; y < y1; ++y) {
      for (int x = 0; x < ow; ++x) {
        const glm::vec4 p = lpos.at(x, y);
        if (p.w <= 0.0f) continue;
        const glm::vec3 px = rgb(p), n = glm::normalize(rgb(lnrm.at(x, y)));
        batch.clear();
        which.clear();
        for (int k = 0; k < sampled; ++k) {
          const VplRecord& v = vpls[std::size_t(subset[std::size_t(k)])];
          const bool punctual = is_punctual(v);
          const glm::vec3 target = vpl_target(v, px);
          const glm::vec3 l = target - px;
          if (glm::dot(n, l) <= 0.0f || (!punctual && glm::dot(glm::vec3(v.normal_lod), l) >= 0.0f))
            continue;
          batch.push_back(f.shadow_ray_to(px, n, p.w, L, target));
          which.push_back(k);
        }
        f.rays->occluded(batch.data(), unsigned(batch.size()));
        cast += batch.size();
        std::uint32_t b = 0;
        for (std::size_t r = 0; r < batch.size(); ++r) {
          if (batch[r].tfar >= 0.0f) b |= 1u << unsigned(which[r]);
        }
        bits[std::size_t(y) * std::size_t(ow) + std::size_t(x)] = b;
      }
    }
    f.rays_cast += cast;
  });
  return bits;
}

// shaders/visibility_edges.comp: a covered texel of level L whose sampled visibility differs from
// a neighbour's in more than the threshold's share of the samples gets a visibility mark.
void mark_visibility(FrameState& f, int L, const std::vector<int>& subset) {
  const int sampled = std::min(32, int(subset.size()));
  const std::vector<std::uint32_t> bits = visibility_bits(f, L, subset, sampled);
  Plane& marks = f.ws.pyr[std::size_t(L)].marks;
  const int ow = marks.w, oh = marks.h;
  const int min_bits =
      int(std::floor(f.settings.visibility_threshold * float(std::max(1, sampled))));
  for (int y = 0; y < oh; ++y) {
    for (int x = 0; x < ow; ++x) {
      glm::vec4& m = marks.at(x, y);
      if (m.b <= 0.0f) continue;
      const std::uint32_t mine = bits[std::size_t(y) * std::size_t(ow) + std::size_t(x)];
      int most = 0;
      for (const auto& o : kNeighbours) {
        const int qx = std::clamp(x + o[0], 0, ow - 1), qy = std::clamp(y + o[1], 0, oh - 1);
        most = std::max(
            most, std::popcount(mine ^ bits[std::size_t(qy) * std::size_t(ow) + std::size_t(qx)]));
      }
      if (most > min_bits) m.a = 1.0f;
    }
  }
}

}  // namespace

bool discontinuous(const std::vector<DLevel>& d, int x, int y, int level, float normal_spread) {
  const Plane& marks = d[std::size_t(level)].marks;
  const int cx = std::clamp(x, 0, marks.w - 1), cy = std::clamp(y, 0, marks.h - 1);
  const glm::vec4 m = marks.at(cx, cy);
  if (m.r > 0.0f || m.g > 0.0f || m.a > 0.0f) return true;
  // A level-0 footprint is one pixel: its normals' range is 0 (nmin and nmax both hold its
  // normal) and the spread limit is positive, so the planes of the range need not be read.
  if (level == 0) return false;
  const glm::vec4 spread =
      d[std::size_t(level)].nmax.at(cx, cy) - d[std::size_t(level)].nmin.at(cx, cy);
  return m.b > 0.0f && std::max(spread.x, std::max(spread.y, spread.z)) > normal_spread;
}

void trace_gbuffer(FrameState& f) {
  const int w = f.w, h = f.h;
  const PixelRays rays(f.cam, w, h);
  GLevel& g0 = f.ws.gb[0];
  g0.position.reshape(w, h);
  g0.normal.reshape(w, h);
  g0.albedo.reshape(w, h);
  g0.emission.reshape(w, h);
  // Primary rays as packets of eight neighbouring pixels of a row.
  parallel_for(h, f.threads, 4, [&](int y0, int y1) {
    float pxs[8], pys[8];
    SurfacePoint sp[8];
    bool hit[8];
    for (int y = y0; y < y1; ++y) {
      const float py = float(h - 1 - y) + 0.5f;  // GL row y is image row h - 1 - y
      for (int x0 = 0; x0 < w; x0 += 8) {
        const int n = std::min(8, w - x0);
        for (int i = 0; i < n; ++i) {
          pxs[i] = float(x0 + i) + 0.5f;
          pys[i] = py;
        }
        f.rays->primary8(f.scene, rays, pxs, pys, n, sp, hit);
        for (int i = 0; i < n; ++i) {
          const int x = x0 + i;
          if (!hit[i]) {
            g0.position.at(x, y) = g0.normal.at(x, y) = g0.albedo.at(x, y) =
                g0.emission.at(x, y) = glm::vec4(0.0f);
            continue;
          }
          const float depth = -(f.cam.view * glm::vec4(sp[i].position, 1.0f)).z;
          g0.position.at(x, y) = glm::vec4(sp[i].position, depth);
          g0.normal.at(x, y) = glm::vec4(sp[i].normal, sp[i].roughness);
          g0.albedo.at(x, y) = glm::vec4(sp[i].base_color, sp[i].metallic);
          g0.emission.at(x, y) = glm::vec4(sp[i].emission, sp[i].dielectric_f0);
        }
      }
    }
  });
  for (int L = 1; L < f.levels; ++L) mip_level(f, L);
}

void find_discontinuities(FrameState& f) {
  mark_edges(f);
  const std::vector<int> subset =
      f.visibility ? refinement_subset(*f.sampling) : std::vector<int>{};
  // A visibility level past the coarsest compares visibility at the coarsest (as on GL).
  const int visibility_level = std::min(f.settings.visibility_level, f.levels - 1);
  const bool refine_visibility =
      f.visibility && f.settings.visibility_threshold > 0.0f && visibility_level >= 1;
  for (int L = 1; L < f.levels; ++L) {
    reduce_level(f, L);
    if (refine_visibility && L == visibility_level && !subset.empty())
      mark_visibility(f, L, subset);
  }
}

// shaders/refine.frag: a texel of level L is used when its footprint holds no discontinuity but
// its parent's does; the coarsest level wherever it has none; level 0 at the discontinuities
// themselves; never where only background is seen.
void refine(FrameState& f) {
  const std::vector<DLevel>& pyr = f.ws.pyr;
  const float spread = f.settings.normal_spread;
  const int coarsest = f.levels - 1;
  for (int L = 0; L < f.levels; ++L) {
    const glm::ivec4 r = f.layout.rects[std::size_t(L)];
    for (int y = 0; y < r.w; ++y) {
      for (int x = 0; x < r.z; ++x) {
        if (!covered_footprint(pyr, x, y, L)) continue;
        const bool parent = L == coarsest || discontinuous(pyr, x / 2, y / 2, L + 1, spread);
        if (parent && (L == 0 || !discontinuous(pyr, x, y, L, spread))) {
          f.ws.texels.push_back({L, x, y});
          ++f.marked[std::size_t(L)];
        }
      }
    }
  }
}

void mark_every_pixel(FrameState& f) {
  f.ws.texels.reserve(std::size_t(f.w) * std::size_t(f.h));
  for (int y = 0; y < f.h; ++y)
    for (int x = 0; x < f.w; ++x) f.ws.texels.push_back({0, x, y});
  f.marked[0] = f.ws.texels.size();
}

}  // namespace arealight::cpu
