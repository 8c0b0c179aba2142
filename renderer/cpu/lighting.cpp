// The CPU pipeline's lighting: the gather at the marked texels (one shadow ray per VPL cluster,
// cast as a stream) and the upsampling of the levels, coarsest to finest (shaders/upsample.frag;
// level 0 is blended by compose, pixel by pixel, through upsampled_texel).
#include <cmath>

#include "renderer/cpu/frame_state.h"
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

// Per VPL of `vpls`, whether receiver (x, n) of `level` sees it: one shadow ray per cluster that
// faces the texel, cast together, into s.visible.
void cluster_visibility(const FrameState& f, const Clusters& cl, glm::vec3 x, glm::vec3 n,
                        float depth, int level, GatherScratch& s) {
  const std::vector<VplRecord>& vpls = f.vpls();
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

// Gathers texel tx into the irradiance and specular planes.
void gather_one(FrameState& f, const Clusters& cl, const Texel& tx, GatherScratch& s) {
  const GLevel& g = f.ws.gb[std::size_t(tx.level)];
  const glm::vec4 pos = g.position.at(tx.x, tx.y);
  if (pos.w <= 0.0f) return;  // alpha 0: not a value the upsampling may use
  const glm::vec4 nr = g.normal.at(tx.x, tx.y);
  const glm::vec4 alb = g.albedo.at(tx.x, tx.y);
  const glm::vec3 x = rgb(pos);
  const glm::vec3 n = glm::normalize(rgb(nr));
  const glm::vec3 v = glm::normalize(f.cam.eye - x);
  const glm::vec3 f0 = reference::specular_f0(rgb(alb), alb.a, g.emission.at(tx.x, tx.y).a);
  if (f.visibility) cluster_visibility(f, cl, x, n, pos.w, tx.level, s);
  const Receiver rcv{x, n, v, nr.w, f0};
  const GatherSum sum = gather_texel(f.ws.arrays, f.vpls(), rcv,
                                     f.visibility ? s.visible.data() : nullptr, s.scratch);
  f.ws.irr[std::size_t(tx.level)].at(tx.x, tx.y) = glm::vec4(sum.irradiance, 1.0f);
  f.ws.spec[std::size_t(tx.level)].at(tx.x, tx.y) = glm::vec4(sum.specular, sum.unshadowed);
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
  const std::vector<VplRecord>& vpls = f.vpls();
  const Clusters clusters = find_clusters(vpls, f.visibility);
  f.ws.arrays.build(vpls);
  parallel_for(int(texels.size()), f.threads, 64, [&](int b, int e) {
    GatherScratch s;
    s.ray_of.assign(clusters.first.size(), -1);
    s.seen.assign(clusters.first.size(), 1);
    s.visible.assign(vpls.size(), 1.0f);
    for (int i = b; i < e; ++i) gather_one(f, clusters, texels[std::size_t(i)], s);
    f.rays_cast += s.cast;
    f.gathered += std::uint64_t(e - b);
  });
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
