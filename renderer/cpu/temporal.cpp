// Temporal reuse on the CPU backend: the marked texels whose surface the previous frame saw at
// the same depth and normal take its lighting (cpu_pipeline.h states the rule); the gather shades
// the others.
#include <cmath>

#include "renderer/cpu/frame_state.h"
#include "renderer/technique/temporal.h"

namespace arealight::cpu {

namespace {

void shape_levels(std::vector<Plane>& planes, const FrameState& f) {
  planes.resize(std::size_t(f.levels));
  for (int L = 0; L < f.levels; ++L)
    planes[std::size_t(L)].reshape(std::max(1, f.w >> L), std::max(1, f.h >> L));
}

// The level-L texel of the previous frame that world point p projects to; false off its image.
bool previous_texel(const History& h, const Plane& level, int w, int hh, int L, glm::vec3 p,
                    int& qx, int& qy) {
  const glm::vec4 clip = h.cam.view_proj * glm::vec4(p, 1.0f);
  if (clip.w <= 0.0f) return false;
  const float sx = (clip.x / clip.w * 0.5f + 0.5f) * float(w);
  const float sy = (clip.y / clip.w * 0.5f + 0.5f) * float(hh);
  if (!(sx >= 0.0f && sy >= 0.0f && sx < float(w) && sy < float(hh))) return false;
  qx = std::min(int(sx) >> L, level.w - 1);
  qy = std::min(int(sy) >> L, level.h - 1);
  return true;
}

// Whether texel (L, x, y) may take the previous frame's value at (qx, qy): cpu_pipeline.h's rule.
bool agrees(const FrameState& f, int L, int x, int y, int& qx, int& qy) {
  const History& h = f.ws.history;
  const GLevel& g = f.ws.gb[std::size_t(L)];
  const glm::vec4 pos = g.position.at(x, y);
  if (pos.w <= 0.0f) return false;
  const glm::vec3 p = rgb(pos);
  if (!previous_texel(h, h.irr[std::size_t(L)], f.w, f.h, L, p, qx, qy)) return false;
  if (h.irr[std::size_t(L)].at(qx, qy).a <= 0.0f) return false;
  const glm::vec4 prev = h.gb[std::size_t(L)].position.at(qx, qy);
  const float depth = -(h.cam.view * glm::vec4(p, 1.0f)).z;
  if (prev.w <= 0.0f || std::abs(depth - prev.w) > kTemporalDepth * prev.w) return false;
  const glm::vec3 n = glm::normalize(rgb(g.normal.at(x, y)));
  const glm::vec3 pn = glm::normalize(rgb(h.gb[std::size_t(L)].normal.at(qx, qy)));
  if (1.0f - glm::dot(n, pn) > kTemporalNormal) return false;
  const float footprint = f.pixel_per_depth * pos.w * float(1 << L);
  if (glm::length(p - rgb(h.origin[std::size_t(L)].at(qx, qy))) > kTemporalReach * footprint)
    return false;
  const glm::vec3 v = glm::normalize(f.cam.eye - p);
  return glm::dot(v, rgb(h.eye_dir[std::size_t(L)].at(qx, qy))) >= kTemporalView;
}

}  // namespace

void begin_temporal(FrameState& f, bool vpls_reused) {
  Workspace& ws = f.ws;
  History& h = ws.history;
  if (!f.settings.temporal) {
    // The history's planes (a second G-buffer and lighting) go back while temporal is off.
    if (h.valid || !h.gb.empty()) h = History{};
    return;
  }
  // This frame writes into the planes of the frame before last; the last frame's become history.
  std::swap(ws.gb, h.gb);
  std::swap(ws.irr, h.irr);
  std::swap(ws.spec, h.spec);
  std::swap(ws.origin, h.origin);
  std::swap(ws.eye_dir, h.eye_dir);
  std::swap(ws.last_texels, h.texels);
  // What a texel's lighting depends on beyond its G-buffer, its view and the VPL set (VplCache's
  // key): renderer/technique/temporal.h, shared with the GL pipeline's reuse.
  std::vector<std::uint64_t> key = temporal_history_key(f.scene, f.settings);
  // The VPL set reused means the same scene copy as the last frame, its lights and geometry.
  f.reuse = h.valid && vpls_reused && key == h.key && has_level_shape(h.irr, f) &&
            h.gb.size() == std::size_t(f.levels);
  h.key = std::move(key);
  ws.gb.resize(std::size_t(f.levels));
}

void reproject(FrameState& f) {
  Workspace& ws = f.ws;
  shape_levels(ws.origin, f);
  shape_levels(ws.eye_dir, f);
  const std::vector<Texel>& texels = ws.texels;
  std::vector<char> fresh(texels.size(), 1);
  std::atomic<std::uint64_t> reused{0};
  parallel_for(int(texels.size()), f.threads, 256, [&](int b, int e) {
    std::uint64_t n = 0;
    for (int i = b; i < e; ++i) {
      const Texel& t = texels[std::size_t(i)];
      const std::size_t L = std::size_t(t.level);
      int qx = 0, qy = 0;
      if (f.reuse && agrees(f, t.level, t.x, t.y, qx, qy)) {
        const History& h = ws.history;
        ws.irr[L].at(t.x, t.y) = h.irr[L].at(qx, qy);
        ws.spec[L].at(t.x, t.y) = h.spec[L].at(qx, qy);
        ws.origin[L].at(t.x, t.y) = h.origin[L].at(qx, qy);
        ws.eye_dir[L].at(t.x, t.y) = h.eye_dir[L].at(qx, qy);
        fresh[std::size_t(i)] = 0;
        ++n;
        continue;
      }
      const glm::vec3 p = rgb(ws.gb[L].position.at(t.x, t.y));
      ws.origin[L].at(t.x, t.y) = glm::vec4(p, 0.0f);
      ws.eye_dir[L].at(t.x, t.y) = glm::vec4(glm::normalize(f.cam.eye - p), 0.0f);
    }
    reused += n;
  });
  f.reused = reused;
  ws.fresh.clear();
  for (std::size_t i = 0; i < texels.size(); ++i)
    if (fresh[i]) ws.fresh.push_back(texels[i]);
}

void end_temporal(FrameState& f) {
  History& h = f.ws.history;
  h.valid = f.settings.temporal;
  h.cam = f.cam;
}

void keep_levels(const FrameState& f, CpuFrameInfo& info) {
  info.levels.assign(std::size_t(f.levels), {});
  for (int L = 0; L < f.levels; ++L) {
    const GLevel& g = f.ws.gb[std::size_t(L)];
    CpuFrameInfo::Level& out = info.levels[std::size_t(L)];
    out.w = g.position.w;
    out.h = g.position.h;
    out.position = g.position.px;
    out.normal = g.normal.px;
    out.state.assign(out.position.size(), CpuFrameInfo::kNotMarked);
  }
  for (const Texel& t : f.ws.texels) {
    CpuFrameInfo::Level& out = info.levels[std::size_t(t.level)];
    out.state[std::size_t(t.y) * std::size_t(out.w) + std::size_t(t.x)] = CpuFrameInfo::kReused;
  }
  const std::vector<Texel>& gathered = f.settings.temporal ? f.ws.fresh : f.ws.texels;
  for (const Texel& t : gathered) {
    CpuFrameInfo::Level& out = info.levels[std::size_t(t.level)];
    out.state[std::size_t(t.y) * std::size_t(out.w) + std::size_t(t.x)] = CpuFrameInfo::kGathered;
  }
}

}  // namespace arealight::cpu
