// The CPU pipeline's frame, shared by its stages (renderer/cpu/*.cpp): the planes it renders
// into, kept between frames, and what every stage reads. Internal to renderer/cpu/.
#pragma once

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <glm/glm.hpp>
#include <vector>

#include "renderer/cpu/cpu_pipeline.h"
#include "renderer/cpu/kernels.h"
#include "renderer/technique/camera.h"
#include "renderer/technique/light_sampling.h"
#include "renderer/technique/multires_layout.h"
#include "renderer/technique/vpl_cache.h"
#include "renderer/reference/raycast.h"

namespace arealight::cpu {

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

struct Texel {
  int level, x, y;
};

// The previous frame, for temporal reuse: its planes are swapped with the frame's (no copies),
// so each holds what its own frame wrote.
struct History {
  bool valid = false;                   // the last frame rendered with temporal on
  std::vector<std::uint64_t> key;       // what its lighting depends on beyond the VPLs
  CameraMatrices cam;
  std::vector<GLevel> gb;
  std::vector<Plane> irr, spec, origin, eye_dir;
  std::vector<Texel> texels;  // the texels of irr and spec it set
};

// The frame's planes, kept from frame to frame on the thread that renders: fresh allocations of
// this size (tens of MB at 512^2) are page-faulted in every frame, which cost as much as the gather.
struct Workspace {
  std::vector<GLevel> gb;
  std::vector<DLevel> pyr;
  std::vector<Plane> irr, spec, up_irr, up_spec;
  // Temporal reuse: per level, where each lit texel's value was gathered (xyz) and the unit
  // direction to the eye there (xyz).
  std::vector<Plane> origin, eye_dir;
  std::vector<Texel> texels;
  std::vector<Texel> last_texels;  // what the last frame gathered (the texels of irr and spec set)
  std::vector<Texel> fresh;        // with temporal reuse: the marked texels to gather
  History history;
  // Interleaved sampling (lighting.cpp): per level, each texel's place in the gather's list (-1:
  // none; refilled every frame), and the filter's joined lighting per listed texel (irradiance,
  // specular).
  std::vector<std::vector<int>> slot;
  std::vector<glm::vec4> joined;
  VplCache vpl_cache;
};

// What the stages of one frame read, and the counts they add to.
struct FrameState {
  const Scene& scene;
  const RenderSettings& settings;
  Workspace& ws;
  int w = 0, h = 0, threads = 1, levels = 1;
  bool multires = true, visibility = true;
  const LightSampling* sampling = nullptr;
  const RayScene* rays = nullptr;
  MultiresLayout layout;
  CameraMatrices cam;
  float eps = 0.0f;
  // World size of one level-0 pixel per unit of view depth: a receiver's footprint, for the
  // offset that stops a texel shadowing itself.
  float pixel_per_depth = 0.0f;
  std::vector<std::uint64_t> marked;  // per level
  std::atomic<std::uint64_t> rays_cast{0};
  std::atomic<std::uint64_t> gathered{0};
  // Interleaved sampling: texels that gathered one subset, and subsets the filter gathered again
  // at a texel because the block texel that had gathered it failed the geometry test.
  std::atomic<std::uint64_t> interleaved{0};
  std::atomic<std::uint64_t> regathered{0};
  std::uint64_t reused = 0;
  bool reuse = false;  // temporal reuse from ws.history this frame
  // Upsample writes level 0 into ws.up_irr/up_spec[0] and compose reads them (the path the fused
  // one replaced, kept for tests: CpuFrameInfo::separate_upsample); else compose blends each
  // level-0 pixel from level 1 as it writes it, and level 0's upsampled planes are not touched.
  bool upsample_level0 = false;

  const std::vector<VplRecord>& vpls() const { return sampling->vpls; }
  // One visibility test of a VPL cluster (towards its centre) or of a single VPL from receiver
  // x (normal n, view depth `depth`) of `level`.
  RTCRay shadow_ray_to(glm::vec3 x, glm::vec3 n, float depth, int level, glm::vec3 target) const;
};

// Runs fn(b, e) over [0, n) on `threads` threads (the calling one and its pool's workers,
// worker_pool.h), in chunks of `grain`; returns when every chunk has ended.
void parallel_for(int n, int threads, int grain, const std::function<void(int, int)>& fn);

// Adds the time from its construction to its end to `out`, under `name`.
struct StageTimer {
  std::vector<StageTiming>& out;
  const char* name;
  std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
  ~StageTimer() {
    out.push_back({name, std::chrono::duration<double, std::milli>(
                             std::chrono::steady_clock::now() - t0)
                             .count()});
  }
};

inline glm::vec3 rgb(const glm::vec4& v) { return glm::vec3(v); }

// A texel's lighting: irradiance (alpha 1 where set) and specular (alpha: unshadowed luminance).
struct Lighting {
  glm::vec4 irr{0.0f}, spec{0.0f};
};

// Whether `planes` has one plane per level of this frame, each of that level's size.
inline bool has_level_shape(const std::vector<Plane>& planes, const FrameState& f) {
  if (planes.size() != std::size_t(f.levels)) return false;
  for (int L = 0; L < f.levels; ++L) {
    const Plane& p = planes[std::size_t(L)];
    if (p.w != std::max(1, f.w >> L) || p.h != std::max(1, f.h >> L)) return false;
  }
  return true;
}

// shaders/multires.glsl's discontinuous(): a depth, normal or visibility mark in the footprint, or
// a normal spread over the limit.
bool discontinuous(const std::vector<DLevel>& d, int x, int y, int level, float normal_spread);

// The stages, in the order render_cpu runs them (renderer/cpu/hierarchy.cpp, lighting.cpp,
// compose.cpp).
void trace_gbuffer(FrameState& f);          // level 0 by primary rays, then its mips
void find_discontinuities(FrameState& f);   // the pyramid of marks, visibility marks included
void refine(FrameState& f);                 // the marked texels of every level, into ws.texels
void mark_every_pixel(FrameState& f);       // full resolution: every level-0 texel
void clear_lighting_planes(FrameState& f);  // irr and spec zero but where this frame gathers
void gather(FrameState& f, const std::vector<Texel>& texels);  // irradiance and specular there
void upsample(FrameState& f);               // coarsest to finest, into up_irr and up_spec
// Upsampled level L at (x, y), from level L + 1's upsampled planes (lighting.cpp).
Lighting upsampled_texel(const FrameState& f, int L, int x, int y);
void compose(FrameState& f, Frame& frame);  // the requested view into frame.image (and radiance)
// Anti-aliasing (compose.cpp; shaders/accumulate.frag): sample k of `samples` adds its radiance,
// weighted 1/samples, into `sum`; the last moves the sum into frame.radiance and tone maps it into
// frame.image.
void accumulate(const FrameState& f, Frame& frame, int k, int samples, Image& sum);

// Temporal reuse (renderer/cpu/temporal.cpp). begin_temporal, before the G-buffer: swaps the
// previous frame's planes into ws.history and decides whether it may be reused (f.reuse).
// reproject, after clear_lighting_planes: the marked texels the history lights are written, the
// others listed in ws.fresh. end_temporal, after the frame: keeps its camera and key.
void begin_temporal(FrameState& f, bool vpls_reused);
void reproject(FrameState& f);
void end_temporal(FrameState& f);
void keep_levels(const FrameState& f, CpuFrameInfo& info);

}  // namespace arealight::cpu
