// The CPU pipeline's lighting: the gather at the marked texels (one shadow ray per VPL cluster,
// cast as a stream; with interleaved sampling, one VPL subset a texel, joined by a geometry-aware
// filter: renderer/cpu/interleave.h) and the upsampling of the levels, coarsest to finest
// (shaders/upsample.frag; level 0 is blended by compose, pixel by pixel, through upsampled_texel).
#include <cmath>

#include "renderer/cpu/frame_state.h"
#include "renderer/cpu/interleave.h"
#include "renderer/reference/brdf.h"

namespace arealight::cpu {

namespace {

// The VPL clusters of the frame: each cluster's first VPL and centre, and each VPL's cluster
// (-1: none), found once per frame (the GPU's gather finds them per texel).
struct Clusters {
  std::vector<glm::vec3> centre;  // by the cluster's first VPL
  std::vector<int> cluster_of;
  std::vector<int> first;
};

Clusters find_clusters(const std::vector<VplRecord>& vpls, bool visibility) {
  Clusters c;
  c.centre.assign(vpls.size(), glm::vec3(0.0f));
  c.cluster_of.assign(vpls.size(), -1);
  if (!visibility) return c;
  for (std::size_t i = 0; i < vpls.size(); ++i) {
    const int k = cluster_size(vpls[i]);
    if (k <= 0) continue;
    glm::vec3 sum(0.0f);
    for (int j = 0; j < k && i + std::size_t(j) < vpls.size(); ++j)
      sum += glm::vec3(vpls[i + std::size_t(j)].position_area);
    c.centre[i] = sum / float(k);
    c.first.push_back(int(i));
  }
  int current = -1;
  for (std::size_t i = 0; i < vpls.size(); ++i) {
    if (cluster_size(vpls[i]) > 0) ++current;
    c.cluster_of[i] = current;
  }
  return c;
}

// One thread's buffers for the gather, kept over its chunk of texels.
struct GatherScratch {
  std::vector<RTCRay> batch;
  std::vector<int> ray_of;
  std::vector<char> seen;
  std::vector<float> visible, scratch;
  std::uint64_t cast = 0;
};

// The VPLs one texel gathers: the frame's, or (interleaved sampling) one subset's, weighted;
// their visibility clusters and SIMD arrays.
struct VplSet {
  std::vector<VplRecord> vpls;
  Clusters clusters;
  VplArrays arrays;
};

// Per VPL of `set`, whether receiver (x, n) of `level` sees it: one shadow ray per cluster that
// faces the texel, cast together, into s.visible.
void cluster_visibility(const FrameState& f, const VplSet& set, glm::vec3 x, glm::vec3 n,
                        float depth, int level, GatherScratch& s) {
  const std::vector<VplRecord>& vpls = set.vpls;
  const Clusters& cl = set.clusters;
  s.batch.clear();
  for (std::size_t c = 0; c < cl.first.size(); ++c) {
    const VplRecord& head = vpls[std::size_t(cl.first[c])];
    // A punctual light is a cluster of one, tested towards its target (shaders/gather.glsl).
    const bool punctual = is_punctual(head);
    const glm::vec3 target = punctual ? vpl_target(head, x) : cl.centre[std::size_t(cl.first[c])];
    const glm::vec3 dc = target - x;
    s.seen[c] = 1;
    s.ray_of[c] = -1;
    if (glm::dot(n, dc) <= 0.0f || (!punctual && glm::dot(glm::vec3(head.normal_lod), dc) >= 0.0f))
      continue;
    s.ray_of[c] = int(s.batch.size());
    s.batch.push_back(f.shadow_ray_to(x, n, depth, level, target));
  }
  f.rays->occluded(s.batch.data(), unsigned(s.batch.size()));
  s.cast += s.batch.size();
  for (std::size_t c = 0; c < cl.first.size(); ++c) {
    if (s.ray_of[c] >= 0) s.seen[c] = s.batch[std::size_t(s.ray_of[c])].tfar >= 0.0f;
  }
  for (std::size_t k = 0; k < vpls.size(); ++k)
    s.visible[k] = cl.cluster_of[k] >= 0 && !s.seen[std::size_t(cl.cluster_of[k])] ? 0.0f : 1.0f;
}

// Texel tx's lighting from the VPLs of `set` (zero where the texel is background: alpha 0 is
// not a value the upsampling may use).
Lighting gather_one(const FrameState& f, const VplSet& set, const Texel& tx, GatherScratch& s) {
  const GLevel& g = f.ws.gb[std::size_t(tx.level)];
  const glm::vec4 pos = g.position.at(tx.x, tx.y);
  if (pos.w <= 0.0f) return {};
  const glm::vec4 nr = g.normal.at(tx.x, tx.y);
  const glm::vec4 alb = g.albedo.at(tx.x, tx.y);
  const glm::vec3 x = rgb(pos);
  const glm::vec3 n = glm::normalize(rgb(nr));
  const glm::vec3 v = glm::normalize(f.cam.eye - x);
  const glm::vec3 f0 = reference::specular_f0(rgb(alb), alb.a, g.emission.at(tx.x, tx.y).a);
  if (f.visibility) cluster_visibility(f, set, x, n, pos.w, tx.level, s);
  const Receiver rcv{x, n, v, nr.w, f0};
  const GatherSum sum =
      gather_texel(set.arrays, set.vpls, rcv, f.visibility ? s.visible.data() : nullptr, s.scratch);
  return {glm::vec4(sum.irradiance, 1.0f), glm::vec4(sum.specular, sum.unshadowed)};
}

void store(FrameState& f, const Texel& tx, const Lighting& l) {
  f.ws.irr[std::size_t(tx.level)].at(tx.x, tx.y) = l.irr;
  f.ws.spec[std::size_t(tx.level)].at(tx.x, tx.y) = l.spec;
}

GatherScratch make_scratch(const VplSet& all) {
  GatherScratch s;
  s.ray_of.assign(all.clusters.first.size(), -1);
  s.seen.assign(all.clusters.first.size(), 1);
  s.visible.assign(all.vpls.size(), 1.0f);
  return s;
}

// The sets a frame gathers from: [0] every VPL; with interleaving (k > 1), [1 + s] subset s
// weighted k^2 (renderer/cpu/interleave.h). Every subset's scratch fits the first's.
std::vector<VplSet> vpl_sets(const FrameState& f, int k) {
  std::vector<VplSet> sets(k > 1 ? std::size_t(1 + k * k) : 1);
  sets[0].vpls = f.vpls();
  if (k > 1) {
    const std::vector<int> subsets = interleave_subsets(*f.sampling, k);
    for (int s = 0; s < k * k; ++s)
      sets[std::size_t(1 + s)].vpls = subset_vpls(f.vpls(), subsets, s, float(k * k));
  }
  for (VplSet& set : sets) {
    set.clusters = find_clusters(set.vpls, f.visibility);
    set.arrays.build(set.vpls);
  }
  return sets;
}

// Per listed texel, the subset it gathers (-1: every VPL): its place in its k x k block where
// every texel of the block is listed. Fills f.ws.slot (each level's texels' places in the list).
std::vector<int> texel_subsets(FrameState& f, const std::vector<Texel>& texels, int k) {
  std::vector<std::vector<int>>& slot = f.ws.slot;
  slot.resize(std::size_t(f.levels));
  for (int L = 0; L < f.levels; ++L) {
    const Plane& p = f.ws.irr[std::size_t(L)];
    slot[std::size_t(L)].assign(std::size_t(p.w) * std::size_t(p.h), -1);
  }
  for (std::size_t i = 0; i < texels.size(); ++i) {
    const Texel& t = texels[i];
    slot[std::size_t(t.level)][std::size_t(t.y) * std::size_t(f.ws.irr[std::size_t(t.level)].w) +
                               std::size_t(t.x)] = int(i);
  }
  std::vector<int> sub(texels.size(), -1);
  for (std::size_t i = 0; i < texels.size(); ++i) {
    const Texel& t = texels[i];
    const std::vector<int>& ls = slot[std::size_t(t.level)];
    const int w = f.ws.irr[std::size_t(t.level)].w, h = f.ws.irr[std::size_t(t.level)].h;
    sub[i] = block_subset(t.x, t.y, w, h, k, [&](int qx, int qy) {
      return ls[std::size_t(qy) * std::size_t(w) + std::size_t(qx)] >= 0;
    });
  }
  return sub;
}

// The filter at interleaved texel t: the mean of the k^2 weighted subset sums, each taken from
// the nearest texel that gathered it (interleave.h's join_candidates: its own block's, or a
// neighbouring interleaved block's where that is nearer) and is joinable with t, else gathered at
// t itself (counted in `again`).
Lighting join_block(const FrameState& f, const std::vector<VplSet>& sets,
                    const std::vector<int>& sub, const Texel& t, int k, GatherScratch& s,
                    std::uint64_t& again) {
  const GLevel& g = f.ws.gb[std::size_t(t.level)];
  const Plane& irr = f.ws.irr[std::size_t(t.level)];
  const Plane& spec = f.ws.spec[std::size_t(t.level)];
  const std::vector<int>& slot = f.ws.slot[std::size_t(t.level)];
  const glm::vec4 pa = g.position.at(t.x, t.y);
  if (pa.w <= 0.0f) return {};
  const glm::vec3 na = glm::normalize(rgb(g.normal.at(t.x, t.y)));
  glm::vec3 si(0.0f);
  glm::vec4 ss(0.0f);
  for (int q = 0; q < k * k; ++q) {
    bool found = false;
    for (const glm::ivec2 d : join_candidates(t.x, t.y, q, k)) {
      const int qx = t.x + d.x, qy = t.y + d.y;
      if (qx < 0 || qy < 0 || qx >= irr.w || qy >= irr.h) continue;
      const int i = slot[std::size_t(qy) * std::size_t(irr.w) + std::size_t(qx)];
      if (i < 0 || sub[std::size_t(i)] != q) continue;
      const glm::vec4 pb = g.position.at(qx, qy);
      const bool own = d == glm::ivec2(0);
      if (!own &&
          !(pb.w > 0.0f && joinable(pa, na, pb, glm::normalize(rgb(g.normal.at(qx, qy))),
                                    f.settings.depth_threshold, f.settings.normal_threshold)))
        continue;
      si += rgb(irr.at(qx, qy));
      ss += spec.at(qx, qy);
      found = true;
      break;
    }
    if (found) continue;
    const Lighting part = gather_one(f, sets[std::size_t(1 + q)], t, s);
    si += rgb(part.irr);
    ss += part.spec;
    ++again;
  }
  const float inv = 1.0f / float(k * k);
  return {glm::vec4(si * inv, 1.0f), ss * inv};
}

// The filter over every interleaved texel, into f.ws.joined, then into the planes (it reads the
// block's subset sums, so it writes none of them until every texel has been joined).
void join_subsets(FrameState& f, const std::vector<VplSet>& sets, const std::vector<Texel>& texels,
                  const std::vector<int>& sub, int k) {
  std::vector<glm::vec4>& out = f.ws.joined;
  out.resize(2 * texels.size());
  parallel_for(int(texels.size()), f.threads, 64, [&](int b, int e) {
    GatherScratch s = make_scratch(sets[0]);
    std::uint64_t again = 0;
    for (int i = b; i < e; ++i) {
      if (sub[std::size_t(i)] < 0) continue;
      const Lighting l = join_block(f, sets, sub, texels[std::size_t(i)], k, s, again);
      out[2 * std::size_t(i)] = l.irr;
      out[2 * std::size_t(i) + 1] = l.spec;
    }
    f.rays_cast += s.cast;
    f.regathered += again;
  });
  for (std::size_t i = 0; i < texels.size(); ++i)
    if (sub[i] >= 0) store(f, texels[i], {out[2 * i], out[2 * i + 1]});
}

void write_upsampled(const FrameState& f, int L, int x, int y) {
  const Lighting u = upsampled_texel(f, L, x, y);
  f.ws.up_irr[std::size_t(L)].at(x, y) = u.irr;
  f.ws.up_spec[std::size_t(L)].at(x, y) = u.spec;
}

}  // namespace

// One texel of upsampled level L: the gathered value where there is one, else (away from the
// discontinuities) the bilinear mean of level L + 1's upsampled covered texels.
Lighting upsampled_texel(const FrameState& f, int L, int x, int y) {
  const Plane& gi = f.ws.irr[std::size_t(L)];
  if (gi.at(x, y).a > 0.0f) return {gi.at(x, y), f.ws.spec[std::size_t(L)].at(x, y)};
  // Zero where nothing is blended (every texel is written: the planes are not cleared).
  Lighting out;
  if (L == f.levels - 1 || discontinuous(f.ws.pyr, x, y, L, f.settings.normal_spread)) return out;
  const Plane& ui = f.ws.up_irr[std::size_t(L + 1)];
  const Plane& us = f.ws.up_spec[std::size_t(L + 1)];
  const glm::vec2 c = (glm::vec2(float(x), float(y)) + 0.5f) * 0.5f - 0.5f;
  const glm::ivec2 i0(int(std::floor(c.x)), int(std::floor(c.y)));
  const glm::vec2 fr = c - glm::vec2(i0);
  glm::vec3 si(0.0f);
  glm::vec4 ss(0.0f);
  float wsum = 0.0f;
  for (int dy = 0; dy <= 1; ++dy) {
    for (int dx = 0; dx <= 1; ++dx) {
      const int qx = std::clamp(i0.x + dx, 0, ui.w - 1), qy = std::clamp(i0.y + dy, 0, ui.h - 1);
      const float wt = (dx == 1 ? fr.x : 1.0f - fr.x) * (dy == 1 ? fr.y : 1.0f - fr.y);
      const glm::vec4 q = ui.at(qx, qy);
      if (q.a <= 0.0f || wt <= 0.0f) continue;
      si += wt * rgb(q);
      ss += wt * us.at(qx, qy);
      wsum += wt;
    }
  }
  if (wsum <= 0.0f) return out;
  return {glm::vec4(si / wsum, 1.0f), ss / wsum};
}

// Gathered lighting per level: irradiance (alpha 1 where gathered) and specular (alpha: the
// unshadowed irradiance's luminance, for the visibility view). Only the gathered texels are
// non-zero: clear what the last frame gathered where the planes kept their size, instead of
// filling them all.
void clear_lighting_planes(FrameState& f) {
  std::vector<Plane>& irr = f.ws.irr;
  std::vector<Plane>& spec = f.ws.spec;
  const int levels = f.levels, w = f.w, h = f.h;
  if (has_level_shape(irr, f) && spec.size() == irr.size()) {
    for (const Texel& t : f.ws.last_texels) {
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
  f.ws.last_texels = f.ws.texels;
}

void gather(FrameState& f, const std::vector<Texel>& texels) {
  const int k = std::max(1, f.settings.interleave);
  const std::vector<VplSet> sets = vpl_sets(f, k);
  const std::vector<int> sub = k > 1 ? texel_subsets(f, texels, k) : std::vector<int>{};
  parallel_for(int(texels.size()), f.threads, 64, [&](int b, int e) {
    GatherScratch s = make_scratch(sets[0]);
    std::uint64_t one_subset = 0;
    for (int i = b; i < e; ++i) {
      const int si = sub.empty() ? -1 : sub[std::size_t(i)];
      one_subset += si >= 0 ? 1 : 0;
      const Texel& tx = texels[std::size_t(i)];
      store(f, tx, gather_one(f, sets[std::size_t(si + 1)], tx, s));
    }
    f.rays_cast += s.cast;
    f.gathered += std::uint64_t(e - b);
    f.interleaved += one_subset;
  });
  if (k > 1) join_subsets(f, sets, texels, sub, k);
}

void upsample(FrameState& f) {
  f.ws.up_irr.resize(static_cast<std::size_t>(f.levels));
  f.ws.up_spec.resize(static_cast<std::size_t>(f.levels));
  // Level 0 is blended by compose as it writes each pixel, unless asked for here.
  const int finest = f.upsample_level0 ? 0 : 1;
  for (int L = f.levels - 1; L >= finest; --L) {
    const Plane& gi = f.ws.irr[std::size_t(L)];
    f.ws.up_irr[std::size_t(L)].reshape(gi.w, gi.h);
    f.ws.up_spec[std::size_t(L)].reshape(gi.w, gi.h);
    parallel_for(gi.h, f.threads, 32, [&](int y0, int y1) {
      for (int y = y0; y < y1; ++y)
        for (int x = 0; x < gi.w; ++x) write_upsampled(f, L, x, y);
    });
  }
}

}  // namespace arealight::cpu
