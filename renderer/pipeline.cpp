#include "renderer/pipeline.h"

#include <epoxy/gl.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "renderer/cpu/cpu_pipeline.h"
#include "renderer/gl/context.h"
#include "renderer/gl/gpu_scene.h"
#include "renderer/gl/program.h"
#include "renderer/gl/timer.h"
#include "renderer/passes/compose.h"
#include "renderer/passes/discontinuity.h"
#include "renderer/passes/gather.h"
#include "renderer/passes/gbuffer.h"
#include "renderer/passes/light_samples.h"
#include "renderer/passes/multires.h"
#include "renderer/passes/refine.h"
#include "renderer/passes/upsample.h"
#include "renderer/passes/voxelize.h"
#include "renderer/scene/demo.h"

namespace arealight {

std::size_t gpu_bytes(const GpuScene& gpu) { return gpu.bytes(); }

struct Pipeline::Impl {
  explicit Impl(bool software) : timers(software) {}
  gl::ProgramCache programs;
  gl::StageTimers timers;
  GBuffer gbuffer;
  LightingTargets full_lighting;
  DiscontinuityPyramid pyramid;
  LightingTargets gathered;   // flattened multiresolution buffer, with the refinement stencil
  LightingTargets upsampled;  // flattened, filled coarsest to finest
  ComposeTargets composed;
  ComposeTargets refinement;  // the refinement view (flattened size)
  ComposeTargets accumulated;  // anti-aliasing: the sum of the samples' radiance
  VoxelGrid voxels;
  bool reuse_world_voxels = true;
  LightSamplesPass light_samples;
  VplCache vpl_cache;  // what light_samples' buffer holds
  gl::VertexArray empty_vao = gl::make_vertex_array();  // core profile draws need a bound VAO
};

Pipeline::Pipeline(gl::Context& context)
    : context_(context), impl_(std::make_unique<Impl>(context.info().software)) {}

Pipeline::~Pipeline() = default;

void Pipeline::reuse_world_voxels(bool on) { impl_->reuse_world_voxels = on; }

int Pipeline::voxel_builds() const { return impl_->voxels.builds; }

std::shared_ptr<GpuScene> Pipeline::upload(const Scene& scene) {
  return std::make_shared<GpuScene>(scene);
}

namespace {

// GL's rows run bottom to top; images run top to bottom.
template <typename T>
void flip_rows(std::vector<T>& px, int w, int h) {
  const std::size_t row = std::size_t(w) * 4;
  std::vector<T> tmp(row);
  for (int y = 0; y < h / 2; ++y) {
    T* a = px.data() + std::size_t(y) * row;
    T* b = px.data() + std::size_t(h - 1 - y) * row;
    std::memcpy(tmp.data(), a, row * sizeof(T));
    std::memcpy(a, b, row * sizeof(T));
    std::memcpy(b, tmp.data(), row * sizeof(T));
  }
}

Image read_u8(GLuint tex, int w, int h) {
  Image im = Image::make_u8(w, h);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glGetTextureImage(tex, 0, GL_RGBA, GL_UNSIGNED_BYTE, GLsizei(im.rgba8.size()), im.rgba8.data());
  flip_rows(im.rgba8, w, h);
  return im;
}

Image read_f32(GLuint tex, int w, int h) {
  Image im = Image::make_f32(w, h);
  glGetTextureImage(tex, 0, GL_RGBA, GL_FLOAT, GLsizei(im.rgba32f.size() * sizeof(float)),
                    im.rgba32f.data());
  flip_rows(im.rgba32f, w, h);
  return im;
}

}  // namespace

namespace {

// Sub-pixel offsets of the anti-aliasing samples, in pixels from the centre. The pixel filter is
// a Blackman-Harris window 3 px wide: each axis maps a Halton (2, 3) point through the window's
// inverse CDF, so the samples' plain mean is the filtered pixel. The width was measured against
// Cycles' default filter (Blackman-Harris, "width 1.5"): on the Cornell box at 16 samples, windows
// of 1.5, 2, 2.5, 3 and 3.5 px scored 37.4, 37.7, 37.9, 38.1 and 38.1 dB, a box 37.8
// (docs/validation.md). The points are the same every frame, so edges do not crawl as the camera
// moves.
constexpr float kFilterWidth = 3.0f;

// The Blackman-Harris window's CDF over t in [0, 1] (t = x / width + 1/2), normalised to 1 at t = 1.
double blackman_harris_cdf(double t) {
  constexpr double a0 = 0.35875, a1 = 0.48829, a2 = 0.14128, a3 = 0.01168;
  constexpr double two_pi = 6.283185307179586;
  const double integral = a0 * t - a1 * std::sin(two_pi * t) / two_pi +
                          a2 * std::sin(2.0 * two_pi * t) / (2.0 * two_pi) -
                          a3 * std::sin(3.0 * two_pi * t) / (3.0 * two_pi);
  return integral / a0;
}

// The offset in pixels whose filter CDF is u (bisection: the CDF is monotonic).
float filter_offset(double u) {
  double lo = 0.0, hi = 1.0;
  for (int i = 0; i < 40; ++i) {
    const double mid = 0.5 * (lo + hi);
    (blackman_harris_cdf(mid) < u ? lo : hi) = mid;
  }
  return float((0.5 * (lo + hi) - 0.5) * kFilterWidth);
}

glm::vec2 sample_offset(int k, int samples) {
  if (samples <= 1) return glm::vec2(0.0f);
  auto halton = [](int i, int base) {
    double f = 1.0, r = 0.0;
    for (; i > 0; i /= base) {
      f /= double(base);
      r += f * double(i % base);
    }
    return r;
  };
  return {filter_offset(halton(k + 1, 2)), filter_offset(halton(k + 1, 3))};
}

// The camera's projection moved by `offset` pixels (a shear of clip x, y by a constant NDC step).
CameraMatrices jittered(CameraMatrices cam, glm::vec2 offset, int w, int h) {
  cam.proj[2][0] += 2.0f * offset.x / float(w);
  cam.proj[2][1] += 2.0f * offset.y / float(h);
  cam.view_proj = cam.proj * cam.view;
  return cam;
}

// The VPLs' view depths, which the frustum grid's slices must reach.
DepthRange vpl_depths(const LightSampling& sampling, const glm::mat4& view) {
  DepthRange r;
  for (const VplRecord& v : sampling.vpls) {
    if (v.radiance.w > 2.5f) continue;  // directional (kVplDirectional): a direction, not a place
    r.add(-(view * glm::vec4(glm::vec3(v.position_area), 1.0f)).z);
  }
  return r;
}

// Stages run once per anti-aliasing sample are reported once, with their times summed.
std::vector<StageTiming> merge_by_name(const std::vector<StageTiming>& in) {
  std::vector<StageTiming> out;
  for (const StageTiming& t : in) {
    auto it = std::find_if(out.begin(), out.end(), [&](const StageTiming& o) { return o.name == t.name; });
    if (it == out.end()) out.push_back(t);
    else it->ms += t.ms;
  }
  return out;
}

}  // namespace

Frame Pipeline::render(GpuScene& gpu, const Scene& scene, const Camera& camera,
                       const RenderSettings& settings) {
  if (resolve_backend(settings, context_.info().software) == Backend::cpu) {
    return render_cpu(scene, camera, settings, &gpu.ray_scene());
  }
  Impl& s = *impl_;
  Frame frame;
  const int w = settings.width, h = settings.height;
  gpu.sync(scene);
  const CameraMatrices base_cam = camera_matrices(camera, scene.bounds, float(w) / float(h));
  const bool multires = settings.mode == RenderMode::multires;
  // Anti-aliasing averages the final image's radiance; the debug views show one sample.
  const int samples = settings.view == View::final ? settings.samples : 1;

  glBindVertexArray(s.empty_vao.id());
  const LightSampling* placed = nullptr;
  {
    // The VPL buffer (placement and the GPU's radiance pass) is rebuilt only when the lights,
    // their textures or the geometry changed (VplCache's key).
    gl::StageTimers::Scope t(s.timers, "light_samples");
    placed = &s.vpl_cache.get(
        gpu.identity(), scene, settings.vpls, settings.visibility == Visibility::voxel ? settings.visibility_samples : 0,
        [&](LightSampling& ls) { s.light_samples.run(s.programs, scene, gpu, ls); }, frame.stats.vpls_reused);
  }
  const LightSampling& sampling = *placed;
  frame.stats.vpl_count = int(sampling.vpls.size());
  const MultiresLayout layout = make_multires_layout(w, h, settings.levels, settings.coarsest_texels);
  const bool refinement_view = multires && settings.view == View::refinement;
  std::vector<gl::Query> gather_queries;  // multires: texels gathered per level, read at the end
  // Per frame, not per anti-aliasing sample: the VPL runs of the gather (set once the grid is
  // built) and the VPLs the visibility refinement compares.
  std::vector<std::pair<int, int>> runs;
  const std::vector<int> subset = multires && settings.visibility == Visibility::voxel
                                      ? refinement_subset(sampling)
                                      : std::vector<int>{};
  for (int k = 0; k < samples; ++k) {
    const CameraMatrices cam = jittered(base_cam, sample_offset(k, samples), w, h);
    {
      gl::StageTimers::Scope t(s.timers, "gbuffer");
      s.gbuffer.resize(w, h);
      run_gbuffer(s.programs, scene, gpu, cam, s.gbuffer);
      if (multires) build_gbuffer_mips(s.gbuffer);
    }
    glBindVertexArray(s.empty_vao.id());
    GatherInputs gather_in{&s.gbuffer, s.light_samples.buffer(), frame.stats.vpl_count, cam.eye};
    if (settings.visibility == Visibility::voxel) {
      // One grid serves every sample: sub-pixel offsets do not move the voxels.
      if (k == 0) {
        gl::StageTimers::Scope t(s.timers, "voxelize");
        run_voxelize(s.programs, scene, gpu, base_cam, float(w) / float(h), s.gbuffer.position.id(),
                     vpl_depths(sampling, base_cam.view), settings.voxels, settings.voxel_res, s.voxels,
                     s.reuse_world_voxels);
        glBindVertexArray(s.empty_vao.id());
      }
      gather_in.voxels = &s.voxels;
      gather_in.march = settings.march;
      gather_in.march_samples = settings.march_samples;
    }
    // A GPU gathers every VPL in one draw; llvmpipe in draws within its loop limit.
    if (k == 0) {
      runs = vpl_runs(sampling, context_.info().software ? kLlvmpipeLoopLimit - 64 : (1ll << 60),
                      march_bound(gather_in.voxels, settings.march, settings.march_samples));
    }
    gather_in.runs = runs;

    ComposeInputs compose_in;
    compose_in.gbuffer = &s.gbuffer;
    compose_in.view = settings.view;
    compose_in.exposure = settings.exposure;
    compose_in.max_depth = cam.zfar;
    if (multires) {
      {
        gl::StageTimers::Scope t(s.timers, "discontinuity");
        s.pyramid.resize(w, h, layout.levels());
        VisibilityRefinement vis;
        if (gather_in.voxels != nullptr) {
          // A visibility level past the coarsest compares visibility at the coarsest level.
          vis = {gather_in.voxels, settings.march, settings.march_samples, gather_in.vpl_buffer, subset,
                 std::min(settings.visibility_level, layout.levels() - 1), settings.visibility_threshold};
        }
        run_discontinuity(s.programs, s.gbuffer, {settings.depth_threshold, settings.normal_threshold},
                          vis, s.pyramid);
      }
      {
        gl::StageTimers::Scope t(s.timers, "refine");
        s.gathered.resize(layout.width, layout.height, true);
        run_refine(s.programs, layout, s.pyramid, settings.normal_spread, s.gathered);
      }
      {
        gl::StageTimers::Scope t(s.timers, "gather");
        std::vector<gl::Query> q = run_gather_multires(s.programs, gather_in, layout, s.gathered);
        if (k == 0) gather_queries = std::move(q);
      }
      {
        gl::StageTimers::Scope t(s.timers, "upsample");
        s.upsampled.resize(layout.width, layout.height, false);
        run_upsample(s.programs, layout, s.pyramid, settings.normal_spread, s.gathered, s.upsampled);
      }
      compose_in.irradiance = s.upsampled.irradiance.id();
      compose_in.specular = s.upsampled.specular.id();
      compose_in.layout = &layout;
      compose_in.aux = settings.view == View::discontinuities ? s.pyramid.marks.id() : s.gathered.irradiance.id();
    } else {
      {
        gl::StageTimers::Scope t(s.timers, "gather");
        s.full_lighting.resize(w, h, false);
        run_gather_full(s.programs, gather_in, s.full_lighting);
      }
      compose_in.irradiance = s.full_lighting.irradiance.id();
      compose_in.specular = s.full_lighting.specular.id();
      frame.stats.marked_fraction = 1.0;
      frame.stats.level_fraction = {1.0};
    }
    {
      gl::StageTimers::Scope t(s.timers, "compose");
      if (refinement_view) {
        s.refinement.resize(layout.width, layout.height);
        run_refinement_view(s.programs, s.gathered.irradiance.id(), settings.exposure, s.refinement);
      } else {
        s.composed.resize(w, h);
        run_compose(s.programs, compose_in, s.composed);
        if (samples > 1) {
          s.accumulated.resize(w, h);
          run_accumulate(s.programs, s.composed, k == 0, 1.0f / float(samples), s.accumulated);
          if (k == samples - 1) run_resolve(s.programs, s.accumulated, settings.exposure, s.composed);
        }
      }
    }
  }
  {
    gl::StageTimers::Scope t(s.timers, "readback");
    const ComposeTargets& out = refinement_view ? s.refinement : s.composed;
    frame.image = read_u8(out.display.id(), out.width, out.height);
    if (settings.view == View::final || settings.view == View::irradiance ||
        settings.view == View::visibility) {
      frame.radiance = read_f32(out.radiance.id(), out.width, out.height);
    }
  }
  if (!gather_queries.empty()) {
    const std::vector<std::uint64_t> counts = gathered_counts(gather_queries);
    double marked = 0.0, pixels = 0.0;
    for (std::size_t L = 0; L < counts.size(); ++L) {
      marked += double(counts[L]);
      pixels += double(counts[L]) * double(1ull << (2 * L));
    }
    frame.stats.marked_fraction = marked / (double(w) * double(h));
    for (std::size_t L = 0; L < counts.size(); ++L) {
      frame.stats.level_fraction.push_back(
          pixels > 0.0 ? double(counts[L]) * double(1ull << (2 * L)) / pixels : 0.0);
    }
  }
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  frame.timings = merge_by_name(s.timers.collect());
  const GLenum err = glGetError();
  if (err != GL_NO_ERROR) {
    throw std::runtime_error("GL error " + std::to_string(err) + " during the frame");
  }
  return frame;
}

void Pipeline::warm_up() {
  const Scene demo = make_demo_scene();
  RenderSettings rs;
  rs.width = rs.height = 16;
  rs.vpls = 16;
  // Both backends, so a broken one fails here whichever auto picks.
  rs.backend = Backend::gl;
  render(demo, demo.cameras[0], rs);
  rs.backend = Backend::cpu;
  render(demo, demo.cameras[0], rs);
}

Frame Pipeline::render(const Scene& scene, const Camera& camera, const RenderSettings& settings) {
  std::shared_ptr<GpuScene> gpu = upload(scene);
  return render(*gpu, scene, camera, settings);
}

}  // namespace arealight
