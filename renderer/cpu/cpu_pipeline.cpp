#include "renderer/cpu/cpu_pipeline.h"

#include <cmath>
#include <thread>

#include "renderer/cpu/frame_state.h"
#include "renderer/cpu/worker_pool.h"
#include "renderer/frame_bytes.h"
#include "renderer/stages.h"
#include "renderer/technique/camera.h"

namespace arealight {

namespace cpu {

void parallel_for(int n, int threads, int grain, const std::function<void(int, int)>& fn) {
  thread_pool().run(n, grain, threads, fn);
}

// The shadow ray leaves the receiver along its normal by a pixel, plus an eighth of a coarse
// texel's footprint (its position is the mean of its pixels', off a curved surface by about the
// footprint x the normal spread / 8), and stops short of the light. The whole footprint, tried
// first, lifted rays over nearby occluders: 1.5 dB lost on tv_room, 0.5 on the Cornell box
// against Cycles.
RTCRay FrameState::shadow_ray_to(glm::vec3 x, glm::vec3 n, float depth, int level,
                                 glm::vec3 target) const {
  const float off = eps + pixel_per_depth * depth * (1.0f + 0.125f * float(1 << level));
  const glm::vec3 o = x + n * off;
  const glm::vec3 d = target - o;
  const float reach = glm::length(d);
  return shadow_ray(o, d / std::max(reach, 1e-12f), reach * (1.0f - 1e-4f) - 2.0f * eps);
}

namespace {

// The scene's Embree copy, built once, then only what changed (the light texture of a video);
// and the VPLs, placed and filled only when the lights, their textures or the geometry changed.
void place_light_samples(FrameState& f, std::shared_ptr<RayScene>& rs, Frame& frame) {
  if (!rs)
    rs = std::make_shared<RayScene>(f.scene);
  else
    rs->sync(f.scene);
  f.sampling = &f.ws.vpl_cache.get(
      rs, f.scene, f.settings.vpls, f.visibility ? f.settings.visibility_samples : 0,
      [&](LightSampling& ls) { fill_vpl_radiance_cpu(f.scene, ls); }, frame.stats.vpls_reused);
  f.rays = rs.get();
  frame.stats.vpl_count = int(f.sampling->vpls.size());
}

// The frame's sizes and camera, once the VPLs are placed.
void frame_geometry(FrameState& f, const Camera& camera) {
  f.layout = make_multires_layout(f.w, f.h, f.settings.levels, f.settings.coarsest_texels);
  f.levels = f.multires ? f.layout.levels() : 1;
  f.cam = camera_matrices(camera, f.scene.bounds, float(f.w) / float(f.h));
  f.eps = f.rays->epsilon();
  f.pixel_per_depth = 2.0f * std::tan(glm::radians(camera.yfov_deg) * 0.5f) / float(f.h);
  f.ws.gb.resize(static_cast<std::size_t>(f.levels));
  f.ws.pyr.resize(static_cast<std::size_t>(f.levels));
  f.ws.texels.clear();
  f.marked.assign(std::size_t(f.levels), 0);
}

void frame_stats(const FrameState& f, Frame& frame, CpuFrameInfo* info) {
  if (f.multires) {
    double m = 0.0, pixels = 0.0;
    for (int L = 0; L < f.levels; ++L) {
      m += double(f.marked[std::size_t(L)]);
      pixels += double(f.marked[std::size_t(L)]) * double(1ull << (2 * L));
    }
    frame.stats.marked_fraction = m / (double(f.w) * double(f.h));
    for (int L = 0; L < f.levels; ++L) {
      frame.stats.level_fraction.push_back(
          pixels > 0.0 ? double(f.marked[std::size_t(L)]) * double(1ull << (2 * L)) / pixels : 0.0);
    }
  } else {
    frame.stats.marked_fraction = 1.0;
    frame.stats.level_fraction = {1.0};
  }
  frame.stats.texels_reused = f.reused;
  if (info) {
    info->marked = f.marked;
    info->gathered = f.gathered;
    info->shadow_rays = f.rays_cast;
    info->reused = f.reused;
    info->interleaved = f.interleaved;
    info->regathered = f.regathered;
    if (info->keep_levels) keep_levels(f, *info);
  }
}

// One anti-aliasing sample (the whole frame, with one), from the G-buffer to compose, on the
// camera frame_geometry and the sample's offset set.
void render_sample(FrameState& f, Frame& frame, std::vector<StageTiming>& t) {
  {
    StageTimer st{t, stage::gbuffer};
    trace_gbuffer(f);
  }
  if (f.multires) {
    {
      StageTimer st{t, stage::discontinuity};
      find_discontinuities(f);
    }
    StageTimer st{t, stage::refine};
    refine(f);
  } else {
    mark_every_pixel(f);
  }
  clear_lighting_planes(f);
  if (f.settings.temporal) {
    StageTimer st{t, stage::reproject};
    reproject(f);
  }
  {
    StageTimer st{t, stage::gather};
    gather(f, f.settings.temporal ? f.ws.fresh : f.ws.texels);
  }
  if (f.multires) {
    StageTimer st{t, stage::upsample};
    upsample(f);
  }
  StageTimer st{t, stage::compose};
  compose(f, frame);
}

}  // namespace

thread_local std::size_t workspace_held = 0;

// The calling thread's Workspace let go of before a frame that needs far less (cpu_pipeline.h).
void keep_or_release(Workspace& ws, const RenderSettings& settings) {
  const std::size_t need = cpu_frame_bytes(settings);
  if (workspace_held > 2 * need && workspace_held - need >= kCpuWorkspaceSlack) {
    ws = Workspace{};
    workspace_held = 0;
  }
  workspace_held = std::max(workspace_held, need);
}

}  // namespace cpu

std::size_t cpu_workspace_held() { return cpu::workspace_held; }

Frame render_cpu(const Scene& scene, const Camera& camera, const RenderSettings& settings,
                 std::shared_ptr<RayScene>* cache, int threads, CpuFrameInfo* info) {
  using namespace cpu;
  Frame frame;
  frame.backend = Backend::cpu;
  std::vector<StageTiming> t;
  thread_local Workspace ws;
  keep_or_release(ws, settings);
  // Anti-aliasing samples, as the GL pipeline takes them: the final view only. Temporal reuse
  // reprojects from frame to frame; within an anti-aliased frame it is off.
  const int samples = settings.view == View::final ? std::max(1, settings.samples) : 1;
  RenderSettings rs = settings;
  if (samples > 1) rs.temporal = false;
  FrameState f{scene, rs, ws};
  f.w = settings.width;
  f.h = settings.height;
  f.threads = threads > 0 ? threads : std::max(1, int(std::thread::hardware_concurrency()));
  f.multires = settings.mode == RenderMode::multires;
  f.visibility = settings.visibility == Visibility::voxel;
  f.upsample_level0 = info && info->separate_upsample;
  std::shared_ptr<RayScene> local;
  {
    StageTimer st{t, stage::light_samples};
    place_light_samples(f, cache ? *cache : local, frame);
  }
  Image sum;
  for (int k = 0; k < samples; ++k) {
    frame_geometry(f, camera);
    f.cam = jittered(f.cam, aa_sample_offset(k, samples), f.w, f.h);
    if (k == 0) begin_temporal(f, frame.stats.vpls_reused);
    render_sample(f, frame, t);
    if (samples > 1) {
      StageTimer st{t, stage::compose};
      accumulate(f, frame, k, samples, sum);
    }
  }
  end_temporal(f);
  frame.timings = merge_stage_timings(t);
  frame_stats(f, frame, info);
  return frame;
}

std::size_t cpu_scene_bytes(const RayScene& rays, const Scene& scene) {
  return rays.bytes() + scene.triangle_count() * kEmbreeBytesPerTriangle;
}

}  // namespace arealight
