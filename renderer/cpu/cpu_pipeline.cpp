#include "renderer/cpu/cpu_pipeline.h"

#include <algorithm>
#include <atomic>
#include <bit>
#include <chrono>
#include <cmath>
#include <functional>
#include <thread>

#include "renderer/cpu/kernels.h"
#include "renderer/reference/brdf.h"
#include "renderer/reference/raycast.h"
#include "renderer/technique/camera.h"
#include "renderer/technique/light_sampling.h"
#include "renderer/technique/multires_layout.h"
#include "renderer/technique/vpl_cache.h"

namespace arealight {

namespace {

using Clock = std::chrono::steady_clock;

// Images here run bottom to top, as GL's textures do, so every pass indexes its texels as the
// shaders do (odd sizes' leftover rows included) and only compose flips them.
struct Plane {
  int w = 0, h = 0;
  std::vector<glm::vec4> px;
  void resize(int nw, int nh, glm::vec4 fill = glm::vec4(0.0f)) {
    w = nw;
    h = nh;
    px.assign(std::size_t(w) * std::size_t(h), fill);
  }
  // For a writer that sets every texel: the old contents stay (no fill), memory is kept.
  void reshape(int nw, int nh) {
    w = nw;
    h = nh;
    px.resize(std::size_t(w) * std::size_t(h));
  }
  glm::vec4& at(int x, int y) { return px[std::size_t(y) * std::size_t(w) + std::size_t(x)]; }
  const glm::vec4& at(int x, int y) const {
    return px[std::size_t(y) * std::size_t(w) + std::size_t(x)];
  }
  // Clamped to the plane, as texelFetch through level_texel in shaders/multires.glsl.
  const glm::vec4& clamped(int x, int y) const {
    return at(std::clamp(x, 0, w - 1), std::clamp(y, 0, h - 1));
  }
};

// One level of the G-buffer (as shaders/gbuffer.frag writes it, with its mips box-filtered).
struct GLevel {
  Plane position;  // world xyz, linear view depth (0: background)
  Plane normal;    // normal, roughness
  Plane albedo;    // base colour, metallic
  Plane emission;  // emitted radiance, dielectric F0
};

// One level of the discontinuity pyramid: marks (depth edge, normal edge, coverage, visibility
// edge) and the per-component min and max of the footprint's normals.
struct DLevel {
  Plane marks, nmin, nmax;
};

// Runs fn(i) for i in [0, n) on `threads` threads, in chunks of `grain`.
void parallel_for(int n, int threads, int grain, const std::function<void(int, int)>& fn) {
  if (n <= 0) return;
  threads = std::max(1, std::min(threads, (n + grain - 1) / grain));
  std::atomic<int> next{0};
  auto work = [&] {
    for (int b = next.fetch_add(grain); b < n; b = next.fetch_add(grain))
      fn(b, std::min(n, b + grain));
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(work);
  work();
  for (std::thread& t : pool) t.join();
}

struct Timer {
  std::vector<StageTiming>& out;
  const char* name;
  Clock::time_point t0 = Clock::now();
  ~Timer() {
    out.push_back({name, std::chrono::duration<double, std::milli>(Clock::now() - t0).count()});
  }
};

void box_down(const Plane& in, Plane& out) {
  out.reshape(std::max(1, in.w / 2), std::max(1, in.h / 2));
  for (int y = 0; y < out.h; ++y) {
    for (int x = 0; x < out.w; ++x) {
      glm::vec4 s(0.0f);
      for (int dy = 0; dy < 2; ++dy)
        for (int dx = 0; dx < 2; ++dx) s += in.clamped(2 * x + dx, 2 * y + dy);
      out.at(x, y) = 0.25f * s;
    }
  }
}

// shaders/multires.glsl's discontinuous(): a depth, normal or visibility mark in the footprint, or
// a normal spread over the limit.
bool discontinuous(const std::vector<DLevel>& d, int x, int y, int level, float normal_range) {
  const Plane& marks = d[std::size_t(level)].marks;
  const int cx = std::clamp(x, 0, marks.w - 1), cy = std::clamp(y, 0, marks.h - 1);
  const glm::vec4 m = marks.at(cx, cy);
  if (m.r > 0.0f || m.g > 0.0f || m.a > 0.0f) return true;
  const glm::vec4 spread =
      d[std::size_t(level)].nmax.at(cx, cy) - d[std::size_t(level)].nmin.at(cx, cy);
  return m.b > 0.0f && std::max(spread.x, std::max(spread.y, spread.z)) > normal_range;
}

bool covered_footprint(const std::vector<DLevel>& d, int x, int y, int level) {
  return d[std::size_t(level)].marks.clamped(x, y).b > 0.0f;
}

struct Texel {
  int level, x, y;
};

// The frame's planes, kept from frame to frame on the thread that renders: fresh allocations of
// this size (tens of MB at 512^2) are page-faulted in every frame, which cost as much as the gather.
struct Workspace {
  std::vector<GLevel> gb;
  std::vector<DLevel> pyr;
  std::vector<Plane> irr, spec, up_irr, up_spec;
  std::vector<Texel> texels;
  std::vector<Texel> last_texels;  // what the last frame gathered (the texels of irr and spec set)
  VplArrays arrays;
  VplCache vpl_cache;
};

glm::vec3 rgb(const glm::vec4& v) { return glm::vec3(v); }

}  // namespace

Frame render_cpu(const Scene& scene, const Camera& camera, const RenderSettings& settings,
                 std::shared_ptr<RayScene>* cache, int threads, CpuFrameInfo* info) {
  Frame frame;
  frame.backend = Backend::cpu;
  std::vector<StageTiming>& timings = frame.timings;
  const int w = settings.width, h = settings.height;
  if (threads <= 0) threads = std::max(1, int(std::thread::hardware_concurrency()));
  const bool multires = settings.mode == RenderMode::multires;
  const bool visibility = settings.visibility == Visibility::voxel;
  std::atomic<std::uint64_t> rays_cast{0};

  std::shared_ptr<RayScene> local;
  std::shared_ptr<RayScene>& rs = cache ? *cache : local;
  thread_local Workspace ws;
  const LightSampling* placed = nullptr;
  {
    Timer t{timings, "light_samples"};
    // The scene's Embree copy: built once, then only what changed (the light texture of a video).
    if (!rs)
      rs = std::make_shared<RayScene>(scene);
    else
      rs->sync(scene);
    // The VPLs: placed and filled only when the lights, their textures or the geometry changed.
    placed = &ws.vpl_cache.get(
        rs, scene, settings.vpls, visibility ? settings.visibility_samples : 0,
        [&](LightSampling& ls) { fill_vpl_radiance_cpu(scene, ls); }, frame.stats.vpls_reused);
  }
  const LightSampling& sampling = *placed;
  const RayScene& rays_scene = *rs;
  frame.stats.vpl_count = int(sampling.vpls.size());
  const std::vector<VplRecord>& vpls = sampling.vpls;
  const MultiresLayout layout =
      make_multires_layout(w, h, settings.levels, settings.coarsest_texels);
  const int levels = multires ? layout.levels() : 1;
  const CameraMatrices cam = camera_matrices(camera, scene.bounds, float(w) / float(h));
  const float eps = rays_scene.epsilon();
  // World size of one level-0 pixel per unit of view depth: a receiver's footprint, for the
  // offset that stops a texel shadowing itself.
  const float pixel_per_depth = 2.0f * std::tan(glm::radians(camera.yfov_deg) * 0.5f) / float(h);

  std::vector<GLevel>& gb = ws.gb;
  gb.resize(static_cast<std::size_t>(levels));
  {
    Timer t{timings, "gbuffer"};
    const PixelRays rays(cam, w, h);
    GLevel& g0 = gb[0];
    g0.position.reshape(w, h);
    g0.normal.reshape(w, h);
    g0.albedo.reshape(w, h);
    g0.emission.reshape(w, h);
    // Primary rays as packets of eight neighbouring pixels of a row.
    parallel_for(h, threads, 4, [&](int y0, int y1) {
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
          rays_scene.primary8(scene, rays, pxs, pys, n, sp, hit);
          for (int i = 0; i < n; ++i) {
            const int x = x0 + i;
            if (!hit[i]) {
              g0.position.at(x, y) = g0.normal.at(x, y) = g0.albedo.at(x, y) =
                  g0.emission.at(x, y) = glm::vec4(0.0f);
              continue;
            }
            const float depth = -(cam.view * glm::vec4(sp[i].position, 1.0f)).z;
            g0.position.at(x, y) = glm::vec4(sp[i].position, depth);
            g0.normal.at(x, y) = glm::vec4(sp[i].normal, sp[i].roughness);
            g0.albedo.at(x, y) = glm::vec4(sp[i].base_color, sp[i].metallic);
            g0.emission.at(x, y) = glm::vec4(sp[i].emission, sp[i].dielectric_f0);
          }
        }
      }
    });
    for (int L = 1; L < levels; ++L) {
      const GLevel& up = gb[std::size_t(L - 1)];
      GLevel& g = gb[std::size_t(L)];
      box_down(up.position, g.position);
      box_down(up.normal, g.normal);
      box_down(up.albedo, g.albedo);
      box_down(up.emission, g.emission);
    }
  }

  // One visibility test of a VPL cluster (towards its centre) or of a single VPL: the shadow ray
  // leaves the receiver along its normal by a pixel, plus an eighth of a coarse texel's footprint
  // (its position is the mean of its pixels', off a curved surface by about the footprint x the
  // normal spread / 8), and stops short of the light. The whole footprint, tried first, lifted
  // rays over nearby occluders: 1.5 dB lost on tv_room, 0.5 on the Cornell box against Cycles.
  auto shadow_ray_to = [&](glm::vec3 x, glm::vec3 n, float depth, int level, glm::vec3 target) {
    const float off = eps + pixel_per_depth * depth * (1.0f + 0.125f * float(1 << level));
    const glm::vec3 o = x + n * off;
    const glm::vec3 d = target - o;
    const float reach = glm::length(d);
    return shadow_ray(o, d / std::max(reach, 1e-12f), reach * (1.0f - 1e-4f) - 2.0f * eps);
  };

  std::vector<DLevel>& pyr = ws.pyr;
  pyr.resize(static_cast<std::size_t>(levels));
  std::vector<Texel>& texels = ws.texels;  // the marked texels, every level in one list
  texels.clear();
  std::vector<std::uint64_t> marked(std::size_t(levels), 0);
  if (multires) {
    {
      Timer t{timings, "discontinuity"};
      DLevel& d0 = pyr[0];
      d0.marks.reshape(w, h);
      d0.nmin.reshape(w, h);
      d0.nmax.reshape(w, h);
      const Plane& pos = gb[0].position;
      const Plane& nrm = gb[0].normal;
      parallel_for(h, threads, 16, [&](int y0, int y1) {
        const int off[4][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
        for (int y = y0; y < y1; ++y) {
          for (int x = 0; x < w; ++x) {
            const glm::vec4 p = pos.at(x, y);
            const glm::vec3 n = rgb(nrm.at(x, y));
            const bool covered = p.w > 0.0f;
            float depth_edge = 0.0f, normal_edge = 0.0f;
            for (const auto& o : off) {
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
      const std::vector<int> subset = visibility ? refinement_subset(sampling) : std::vector<int>{};
      // A visibility level past the coarsest compares visibility at the coarsest (as on GL).
      const int visibility_level = std::min(settings.visibility_level, levels - 1);
      const bool refine_visibility = visibility && settings.visibility_threshold > 0.0f &&
                                     visibility_level >= 1;
      for (int L = 1; L < levels; ++L) {
        const DLevel& in = pyr[std::size_t(L - 1)];
        DLevel& out = pyr[std::size_t(L)];
        const int ow = std::max(1, w >> L), oh = std::max(1, h >> L);
        out.marks.reshape(ow, oh);
        out.nmin.reshape(ow, oh);
        out.nmax.reshape(ow, oh);
        for (int y = 0; y < oh; ++y) {
          for (int x = 0; x < ow; ++x) {
            // Odd sizes: the last texel also takes the leftover row/column below it.
            const int ex =
                std::min(2 * x + 2 + (x == ow - 1 ? in.marks.w - 2 * ow : 0), in.marks.w);
            const int ey =
                std::min(2 * y + 2 + (y == oh - 1 ? in.marks.h - 2 * oh : 0), in.marks.h);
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
        if (refine_visibility && L == visibility_level && !subset.empty()) {
          // shaders/visibility_marks.comp and visibility_edges.comp, with shadow rays.
          const int sampled = std::min(32, int(subset.size()));
          std::vector<std::uint32_t> bits(std::size_t(ow) * std::size_t(oh), 0u);
          const Plane& lpos = gb[std::size_t(L)].position;
          const Plane& lnrm = gb[std::size_t(L)].normal;
          parallel_for(oh, threads, 2, [&](int y0, int y1) {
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
                  batch.push_back(shadow_ray_to(px, n, p.w, L, target));
                  which.push_back(k);
                }
                rays_scene.occluded(batch.data(), unsigned(batch.size()));
                cast += batch.size();
                std::uint32_t b = 0;
                for (std::size_t r = 0; r < batch.size(); ++r) {
                  if (batch[r].tfar >= 0.0f) b |= 1u << unsigned(which[r]);
                }
                bits[std::size_t(y) * std::size_t(ow) + std::size_t(x)] = b;
              }
            }
            rays_cast += cast;
          });
          const int min_bits =
              int(std::floor(settings.visibility_threshold * float(std::max(1, sampled))));
          for (int y = 0; y < oh; ++y) {
            for (int x = 0; x < ow; ++x) {
              glm::vec4& m = out.marks.at(x, y);
              if (m.b <= 0.0f) continue;
              const std::uint32_t mine = bits[std::size_t(y) * std::size_t(ow) + std::size_t(x)];
              const int off[4][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
              int most = 0;
              for (const auto& o : off) {
                const int qx = std::clamp(x + o[0], 0, ow - 1),
                          qy = std::clamp(y + o[1], 0, oh - 1);
                most = std::max(
                    most, std::popcount(mine ^
                                        bits[std::size_t(qy) * std::size_t(ow) + std::size_t(qx)]));
              }
              if (most > min_bits) m.a = 1.0f;
            }
          }
        }
      }
    }
    {
      // shaders/refine.frag: a texel of level L is used when its footprint holds no discontinuity
      // but its parent's does; the coarsest level wherever it has none; level 0 at the
      // discontinuities themselves; never where only background is seen.
      Timer t{timings, "refine"};
      const int coarsest = levels - 1;
      for (int L = 0; L < levels; ++L) {
        const glm::ivec4 r = layout.rects[std::size_t(L)];
        for (int y = 0; y < r.w; ++y) {
          for (int x = 0; x < r.z; ++x) {
            if (!covered_footprint(pyr, x, y, L)) continue;
            const bool parent =
                L == coarsest || discontinuous(pyr, x / 2, y / 2, L + 1, settings.normal_spread);
            if (parent && (L == 0 || !discontinuous(pyr, x, y, L, settings.normal_spread))) {
              texels.push_back({L, x, y});
              ++marked[std::size_t(L)];
            }
          }
        }
      }
    }
  } else {
    texels.reserve(std::size_t(w) * std::size_t(h));
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) texels.push_back({0, x, y});
    marked[0] = texels.size();
  }

  // Gathered lighting per level: irradiance (alpha 1 where gathered) and specular (alpha: the
  // unshadowed irradiance's luminance, for the visibility view).
  std::vector<Plane>& irr = ws.irr;
  std::vector<Plane>& spec = ws.spec;
  // Only the gathered texels are non-zero: clear what the last frame gathered where the planes
  // kept their size, instead of filling them all.
  bool same = irr.size() == std::size_t(levels) && spec.size() == std::size_t(levels);
  for (int L = 0; same && L < levels; ++L) {
    same = irr[std::size_t(L)].w == std::max(1, w >> L) && irr[std::size_t(L)].h == std::max(1, h >> L);
  }
  if (same) {
    for (const Texel& t : ws.last_texels) {
      irr[std::size_t(t.level)].at(t.x, t.y) = glm::vec4(0.0f);
      spec[std::size_t(t.level)].at(t.x, t.y) = glm::vec4(0.0f);
    }
  } else {
    irr.resize(static_cast<std::size_t>(levels));
    spec.resize(static_cast<std::size_t>(levels));
    for (int L = 0; L < levels; ++L) {
      const int lw = std::max(1, w >> L), lh = std::max(1, h >> L);
      irr[std::size_t(L)].resize(lw, lh);
      spec[std::size_t(L)].resize(lw, lh);
    }
  }
  ws.last_texels = texels;
  std::atomic<std::uint64_t> gathered{0};
  {
    Timer t{timings, "gather"};
    // Cluster centres once per frame (the GPU's gather finds them per texel).
    std::vector<glm::vec3> centre(vpls.size(), glm::vec3(0.0f));
    std::vector<int> cluster_of(vpls.size(), -1);
    std::vector<int> cluster_first;
    if (visibility) {
      for (std::size_t i = 0; i < vpls.size(); ++i) {
        const int k = cluster_size(vpls[i]);
        if (k <= 0) continue;
        glm::vec3 c(0.0f);
        for (int j = 0; j < k && i + std::size_t(j) < vpls.size(); ++j)
          c += glm::vec3(vpls[i + std::size_t(j)].position_area);
        centre[i] = c / float(k);
        cluster_first.push_back(int(i));
      }
      int current = -1;
      for (std::size_t i = 0; i < vpls.size(); ++i) {
        if (cluster_size(vpls[i]) > 0) ++current;
        cluster_of[i] = current;
      }
    }
    const glm::vec3 eye = cam.eye;
    VplArrays& arrays = ws.arrays;
    arrays.build(vpls);
    parallel_for(int(texels.size()), threads, 64, [&](int b, int e) {
      std::vector<RTCRay> batch;
      std::vector<int> ray_of(cluster_first.size(), -1);
      std::vector<char> seen(cluster_first.size(), 1);
      std::vector<float> visible(vpls.size(), 1.0f), scratch;
      std::uint64_t cast = 0, done = 0;
      for (int i = b; i < e; ++i) {
        const Texel& tx = texels[std::size_t(i)];
        const GLevel& g = gb[std::size_t(tx.level)];
        const glm::vec4 pos = g.position.at(tx.x, tx.y);
        ++done;
        if (pos.w <= 0.0f) continue;  // alpha 0: not a value the upsampling may use
        const glm::vec4 nr = g.normal.at(tx.x, tx.y);
        const glm::vec4 alb = g.albedo.at(tx.x, tx.y);
        const glm::vec3 x = rgb(pos);
        const glm::vec3 n = glm::normalize(rgb(nr));
        const glm::vec3 v = glm::normalize(eye - x);
        const glm::vec3 f0 = reference::specular_f0(rgb(alb), alb.a, g.emission.at(tx.x, tx.y).a);
        if (visibility) {
          // One shadow ray per cluster that faces the texel, cast together.
          batch.clear();
          for (std::size_t c = 0; c < cluster_first.size(); ++c) {
            const VplRecord& head = vpls[std::size_t(cluster_first[c])];
            // A punctual light is a cluster of one, tested towards its target (shaders/gather.frag).
            const bool punctual = is_punctual(head);
            const glm::vec3 target = punctual ? vpl_target(head, x) : centre[std::size_t(cluster_first[c])];
            const glm::vec3 dc = target - x;
            seen[c] = 1;
            ray_of[c] = -1;
            if (glm::dot(n, dc) <= 0.0f || (!punctual && glm::dot(glm::vec3(head.normal_lod), dc) >= 0.0f))
              continue;
            ray_of[c] = int(batch.size());
            batch.push_back(shadow_ray_to(x, n, pos.w, tx.level, target));
          }
          rays_scene.occluded(batch.data(), unsigned(batch.size()));
          cast += batch.size();
          for (std::size_t c = 0; c < cluster_first.size(); ++c) {
            if (ray_of[c] >= 0) seen[c] = batch[std::size_t(ray_of[c])].tfar >= 0.0f;
          }
        }
        if (visibility) {
          for (std::size_t k = 0; k < vpls.size(); ++k)
            visible[k] = cluster_of[k] >= 0 && !seen[std::size_t(cluster_of[k])] ? 0.0f : 1.0f;
        }
        const Receiver rcv{x, n, v, nr.w, f0};
        const GatherSum sum =
            gather_texel(arrays, vpls, rcv, visibility ? visible.data() : nullptr, scratch);
        const glm::vec3 irradiance = sum.irradiance, specular = sum.specular;
        const float unshadowed = sum.unshadowed;
        irr[std::size_t(tx.level)].at(tx.x, tx.y) = glm::vec4(irradiance, 1.0f);
        spec[std::size_t(tx.level)].at(tx.x, tx.y) = glm::vec4(specular, unshadowed);
      }
      rays_cast += cast;
      gathered += done;
    });
  }

  // Upsampling (shaders/upsample.frag), coarsest to finest.
  std::vector<Plane>& up_irr = ws.up_irr;
  std::vector<Plane>& up_spec = ws.up_spec;
  up_irr.resize(static_cast<std::size_t>(levels));
  up_spec.resize(static_cast<std::size_t>(levels));
  if (multires) {
    Timer t{timings, "upsample"};
    for (int L = levels - 1; L >= 0; --L) {
      const Plane& gi = irr[std::size_t(L)];
      const Plane& gs = spec[std::size_t(L)];
      Plane& oi = up_irr[std::size_t(L)];
      Plane& os = up_spec[std::size_t(L)];
      oi.reshape(gi.w, gi.h);
      os.reshape(gi.w, gi.h);
      parallel_for(gi.h, threads, 32, [&](int y0, int y1) {
        for (int y = y0; y < y1; ++y) {
          for (int x = 0; x < gi.w; ++x) {
            if (gi.at(x, y).a > 0.0f) {
              oi.at(x, y) = gi.at(x, y);
              os.at(x, y) = gs.at(x, y);
              continue;
            }
            // Every texel is written (the planes are not cleared between frames).
            oi.at(x, y) = os.at(x, y) = glm::vec4(0.0f);
            if (L == levels - 1 || discontinuous(pyr, x, y, L, settings.normal_spread)) continue;
            const Plane& ui = up_irr[std::size_t(L + 1)];
            const Plane& us = up_spec[std::size_t(L + 1)];
            const glm::vec2 c = (glm::vec2(float(x), float(y)) + 0.5f) * 0.5f - 0.5f;
            const glm::ivec2 i0(int(std::floor(c.x)), int(std::floor(c.y)));
            const glm::vec2 f = c - glm::vec2(i0);
            glm::vec3 si(0.0f);
            glm::vec4 ss(0.0f);
            float wsum = 0.0f;
            for (int dy = 0; dy <= 1; ++dy) {
              for (int dx = 0; dx <= 1; ++dx) {
                const int qx = std::clamp(i0.x + dx, 0, ui.w - 1),
                          qy = std::clamp(i0.y + dy, 0, ui.h - 1);
                const float wt = (dx == 1 ? f.x : 1.0f - f.x) * (dy == 1 ? f.y : 1.0f - f.y);
                const glm::vec4 q = ui.at(qx, qy);
                if (q.a <= 0.0f || wt <= 0.0f) continue;
                si += wt * rgb(q);
                ss += wt * us.at(qx, qy);
                wsum += wt;
              }
            }
            if (wsum <= 0.0f) continue;
            oi.at(x, y) = glm::vec4(si / wsum, 1.0f);
            os.at(x, y) = ss / wsum;
          }
        }
      });
    }
  }
  // The lighting compose reads: upsampled, or in full mode the gather's own planes.
  const Plane& final_irr = multires ? up_irr[0] : irr[0];
  const Plane& final_spec = multires ? up_spec[0] : spec[0];

  {
    // shaders/compose.frag (and refinement_view.frag), writing images top to bottom.
    Timer t{timings, "compose"};
    const View view = settings.view;
    const bool keep_radiance =
        view == View::final || view == View::irradiance || view == View::visibility;
    const float exposure = settings.exposure;
    auto to_u8 = [](float c) {
      return std::uint8_t(std::lround(std::clamp(c, 0.0f, 1.0f) * 255.0f));
    };
    auto encode = [&](glm::vec3 c) {
      return glm::vec3(linear_to_srgb(c.r), linear_to_srgb(c.g), linear_to_srgb(c.b));
    };
    auto display_of = [&](glm::vec3 radiance) {
      return encode(reference::tonemap_aces(radiance * exposure));
    };
    const Srgb8Encoder& srgb8 = srgb8_encoder();
    if (multires && view == View::refinement) {
      frame.image = Image::make_u8(layout.width, layout.height);
      for (int L = 0; L < levels; ++L) {
        const glm::ivec4 r = layout.rects[std::size_t(L)];
        const Plane& gi = irr[std::size_t(L)];
        for (int y = 0; y < gi.h; ++y) {
          for (int x = 0; x < gi.w; ++x) {
            const glm::vec4 g = gi.at(x, y);
            glm::vec3 c(0.0f);
            if (g.a > 0.0f)
              c = glm::max(display_of(rgb(g) / reference::kPi), glm::vec3(0.12f, 0.12f, 0.2f));
            const std::size_t o =
                (std::size_t(layout.height - 1 - (r.y + y)) * std::size_t(layout.width) +
                 std::size_t(r.x + x)) *
                4;
            for (int k = 0; k < 3; ++k) frame.image.rgba8[o + std::size_t(k)] = to_u8(c[k]);
            frame.image.rgba8[o + 3] = 255;
          }
        }
      }
      // Texels outside every level's block stay black, as the GL view leaves them.
      for (std::size_t i = 3; i < frame.image.rgba8.size(); i += 4) frame.image.rgba8[i] = 255;
    } else {
      frame.image = Image::make_u8(w, h);
      if (keep_radiance) frame.radiance = Image::make_f32(w, h);
      const GLevel& g = gb[0];
      // The level whose gathered texel covers pixel (x, y), -1: none (compose.frag's level_used).
      auto level_used = [&](int x, int y) {
        for (int L = 0; L < levels; ++L) {
          const Plane& gi = irr[std::size_t(L)];
          if (gi.at(std::min(x >> L, gi.w - 1), std::min(y >> L, gi.h - 1)).a > 0.0f) return L;
        }
        return -1;
      };
      parallel_for(h, threads, 32, [&](int y0, int y1) {
        for (int y = y0; y < y1; ++y) {
          for (int x = 0; x < w; ++x) {
            const glm::vec4 pos = g.position.at(x, y);
            const glm::vec4 nr = g.normal.at(x, y);
            const glm::vec4 alb = g.albedo.at(x, y);
            const glm::vec3 emission = rgb(g.emission.at(x, y));
            const bool covered = pos.w > 0.0f;
            const glm::vec4 e = final_irr.at(x, y), s = final_spec.at(x, y);
            glm::vec3 radiance(0.0f);
            if (covered)
              radiance = rgb(alb) * (1.0f - alb.a) / reference::kPi * rgb(e) + rgb(s) + emission;
            // `display` is linear where `srgb` (encoded on output), else written as it is.
            glm::vec3 display = reference::tonemap_aces(radiance * exposure);
            bool srgb = true;
            if (view == View::albedo) {
              display = glm::clamp(rgb(alb), 0.0f, 1.0f);
            } else if (view == View::normal) {
              display = covered ? rgb(nr) * 0.5f + 0.5f : glm::vec3(0.0f);
              srgb = false;
            } else if (view == View::depth) {
              display = glm::vec3(covered ? 1.0f - pos.w / cam.zfar : 0.0f);
              srgb = false;
            } else if (view == View::emission) {
              display = reference::tonemap_aces(emission * exposure);
            } else if (view == View::irradiance) {
              radiance = covered ? rgb(e) : glm::vec3(0.0f);
              display = reference::tonemap_aces(radiance / reference::kPi * exposure);
            } else if (view == View::visibility) {
              const float unshadowed = s.a, shadowed = reference::luminance(rgb(e));
              const float vis =
                  covered
                      ? (unshadowed > 0.0f ? std::clamp(shadowed / unshadowed, 0.0f, 1.0f) : 1.0f)
                      : 0.0f;
              radiance = glm::vec3(vis);
              display = glm::vec3(vis);
              srgb = false;
            } else if (view == View::levels) {
              const int L = covered && multires ? level_used(x, y) : (covered ? 0 : -1);
              display =
                  L >= 0 ? glm::vec3(kLevelPalette[L][0], kLevelPalette[L][1], kLevelPalette[L][2])
                         : glm::vec3(0.0f);
              srgb = false;
            } else if (view == View::discontinuities) {
              const glm::vec4 m = multires ? pyr[0].marks.at(x, y) : glm::vec4(0.0f);
              display = glm::vec3(m.x, m.y, 0.0f) + (covered ? glm::vec3(0.15f) : glm::vec3(0.0f));
              srgb = false;
            }
            const std::size_t o = (std::size_t(h - 1 - y) * std::size_t(w) + std::size_t(x)) * 4;
            for (int k = 0; k < 3; ++k)
              frame.image.rgba8[o + std::size_t(k)] = srgb ? srgb8(display[k]) : to_u8(display[k]);
            frame.image.rgba8[o + 3] = 255;
            if (keep_radiance) {
              for (int k = 0; k < 3; ++k) frame.radiance.rgba32f[o + std::size_t(k)] = radiance[k];
              frame.radiance.rgba32f[o + 3] = covered ? 1.0f : 0.0f;
            }
          }
        }
      });
    }
  }

  if (multires) {
    double m = 0.0, pixels = 0.0;
    for (int L = 0; L < levels; ++L) {
      m += double(marked[std::size_t(L)]);
      pixels += double(marked[std::size_t(L)]) * double(1ull << (2 * L));
    }
    frame.stats.marked_fraction = m / (double(w) * double(h));
    for (int L = 0; L < levels; ++L) {
      frame.stats.level_fraction.push_back(
          pixels > 0.0 ? double(marked[std::size_t(L)]) * double(1ull << (2 * L)) / pixels : 0.0);
    }
  } else {
    frame.stats.marked_fraction = 1.0;
    frame.stats.level_fraction = {1.0};
  }
  if (info) {
    info->marked = marked;
    info->gathered = gathered;
    info->shadow_rays = rays_cast;
  }
  return frame;
}

}  // namespace arealight
