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
#include "renderer/passes/light_samples_pass.h"
#include "renderer/passes/multires.h"
#include "renderer/passes/refine.h"
#include "renderer/passes/temporal.h"
#include "renderer/passes/upsample.h"
#include "renderer/passes/view.h"
#include "renderer/passes/voxelize.h"
#include "renderer/scene/demo.h"
#include "renderer/stages.h"
#include "renderer/technique/temporal.h"
#include "renderer/technique/vpl_cache.h"

namespace arealight {

std::size_t gpu_bytes(const GpuScene& gpu) { return gpu.bytes(); }

namespace {

// The GL pipeline's passes, each keeping its outputs from frame to frame.
struct Passes {
  LightSamplesPass light_samples;
  GBufferPass gbuffer;
  VoxelizePass voxelize;
  DiscontinuityPass discontinuity;
  RefinePass refine;
  TemporalPass temporal;  // reproject
  GatherPass gather;
  UpsamplePass upsample;
  ComposePass compose;
  AccumulatePass accumulate;  // anti-aliasing
  ViewPass view;              // debug views
};

}  // namespace

struct Pipeline::Impl {
  explicit Impl(bool software) : timers(software) {}
  gl::ProgramCache programs;
  gl::StageTimers timers;
  Passes passes;
  bool reuse_world_voxels = true;
  int world_compute_pixels = kWorldComputePixels;
  bool fuse_upsample = true;
  TemporalInfo* temporal_info = nullptr;
  VplCache vpl_cache;                                   // what the light samples' buffer holds
  gl::VertexArray empty_vao = gl::make_vertex_array();  // core profile draws need a bound VAO
};

Pipeline::Pipeline(gl::Context& context)
    : context_(context), impl_(std::make_unique<Impl>(context.info().software)) {}

Pipeline::~Pipeline() = default;

void Pipeline::reuse_world_voxels(bool on) { impl_->reuse_world_voxels = on; }

void Pipeline::world_voxel_compute_pixels(int pixels) { impl_->world_compute_pixels = std::max(0, pixels); }

void Pipeline::fuse_upsample(bool on) { impl_->fuse_upsample = on; }

void Pipeline::keep_temporal_info(TemporalInfo* info) { impl_->temporal_info = info; }

int Pipeline::voxel_builds() const { return impl_->passes.voxelize.grid.builds; }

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

// The VPLs' view depths, which the frustum grid's slices must reach.
DepthRange vpl_depths(const LightSampling& sampling, const glm::mat4& view) {
  DepthRange r;
  for (const VplRecord& v : sampling.vpls) {
    if (v.radiance.w > 2.5f) continue;  // directional (kVplDirectional): a direction, not a place
    r.add(-(view * glm::vec4(glm::vec3(v.position_area), 1.0f)).z);
  }
  return r;
}

// What one frame's stages share: the settings resolved for it, the VPLs, the layout, the current
// anti-aliasing sample's camera, and the named outputs the passes wrote for that sample.
class FrameRun {
 public:
  struct Context {
    Passes& passes;
    gl::ProgramCache& programs;
    gl::StageTimers& timers;
    GLuint empty_vao = 0;
    bool software = false;
    bool reuse_world_voxels = true;
    int world_compute_pixels = kWorldComputePixels;
    bool fuse_upsample = true;
    TemporalInfo* temporal_info = nullptr;
  };
  FrameRun(const Context& c, GpuScene& gpu, const Scene& scene, const Camera& camera,
           const RenderSettings& settings)
      : c_(c),
        p_(c.passes),
        gpu_(gpu),
        scene_(scene),
        settings_(settings),
        w_(settings.width),
        h_(settings.height),
        base_cam_(camera_matrices(camera, scene.bounds, float(w_) / float(h_))),
        multires_(settings.mode == RenderMode::multires),
        voxels_(settings.visibility == Visibility::voxel),
        // Anti-aliasing averages the final image's radiance; the debug views show one sample.
        samples_(settings.view == View::final ? settings.samples : 1),
        // A full-resolution frame has no refinement to show: that view shows the final image.
        view_(!multires_ && settings.view == View::refinement ? View::final : settings.view),
        // The debug views read the full-resolution lighting as a named output: they keep upsample.
        fused_upsample_(multires_ && view_ == View::final && c.fuse_upsample) {}

  bool multires() const { return multires_; }
  bool voxels() const { return voxels_; }
  int samples() const { return samples_; }
  bool fused_upsample() const { return fused_upsample_; }

  void light_samples(VplCache& cache);
  void begin_sample(int k);
  void gbuffer();
  void voxelize();
  void discontinuity();
  void refine();
  void reproject();
  void gather();
  void upsample();
  void compose();
  void upsample_compose();
  Frame finish();

 private:
  // Runs `pass` timed by its name; its named outputs join the sample's.
  template <class P>
  void run(P& pass, const typename P::Inputs& in) {
    gl::StageTimers::Scope t(c_.timers, P::name);
    pass.run(c_.programs, in);
    for (const NamedOutput& o : pass.outputs()) outputs_.push_back(o);
  }
  const VoxelGrid* grid() const { return voxels_ ? &p_.voxelize.grid : nullptr; }
  const GBuffer& gb() const { return p_.gbuffer.gbuffer; }
  std::uint64_t read_level_stats();
  void end_temporal(std::uint64_t marked);

  Context c_;
  Passes& p_;
  GpuScene& gpu_;
  const Scene& scene_;
  const RenderSettings& settings_;
  const int w_, h_;
  const CameraMatrices base_cam_;
  const bool multires_, voxels_;
  const int samples_;
  const View view_;  // what compose shows
  const bool fused_upsample_;
  Frame frame_;
  const LightSampling* sampling_ = nullptr;
  MultiresLayout layout_;
  // Per frame, not per anti-aliasing sample: the VPLs the visibility refinement compares, and the
  // VPL runs of the gather (set once the grid is built).
  std::vector<int> subset_;
  std::vector<std::pair<int, int>> runs_;
  GatherCounts gather_counts_;  // multires: texels marked per level (first sample)
  bool temporal_on_ = false;    // settings.temporal on a frame that can reuse (light_samples)
  bool temporal_ran_ = false;   // the reproject stage ran: the gather shades its fresh list
  int k_ = 0;                   // the anti-aliasing sample
  CameraMatrices cam_;
  NamedOutputs outputs_;
  const ComposeTargets* shown_ = nullptr;
};

void FrameRun::light_samples(VplCache& cache) {
  {
    // The VPL buffer (placement and the GPU's radiance pass) is rebuilt only when the lights,
    // their textures or the geometry changed (VplCache's key).
    gl::StageTimers::Scope t(c_.timers, LightSamplesPass::name);
    sampling_ = &cache.get(
        gpu_.identity(), scene_, settings_.vpls, voxels_ ? settings_.visibility_samples : 0,
        [&](LightSampling& ls) {
          p_.light_samples.run(c_.programs, {scene_, gpu_, ls});
        },
        frame_.stats.vpls_reused);
  }
  frame_.stats.vpl_count = int(sampling_->vpls.size());
  layout_ = make_multires_layout(w_, h_, settings_.levels, settings_.coarsest_texels);
  if (multires_ && voxels_) subset_ = refinement_subset(*sampling_);
  // Temporal reuse covers multiresolution frames of one sample a pixel (an anti-aliased frame's
  // samples see different G-buffers). The history's texture sets swap with the frame's here.
  const bool on = settings_.temporal && multires_ && samples_ == 1;
  std::vector<std::uint64_t> key;
  if (on) key = temporal_history_key(scene_, settings_);
  temporal_on_ = p_.temporal.begin(on, std::move(key), frame_.stats.vpls_reused, p_.gbuffer.gbuffer,
                                   p_.gather.lighting);
}

void FrameRun::begin_sample(int k) {
  k_ = k;
  cam_ = jittered(base_cam_, aa_sample_offset(k, samples_), w_, h_);
  outputs_.clear();
}

void FrameRun::gbuffer() {
  run(p_.gbuffer, {{scene_, gpu_, cam_}, w_, h_, multires_});
  glBindVertexArray(c_.empty_vao);
}

void FrameRun::voxelize() {
  run(p_.voxelize, {{scene_, gpu_, base_cam_},
                    float(w_) / float(h_),
                    gb().position.id(),
                    vpl_depths(*sampling_, base_cam_.view),
                    settings_.voxels,
                    settings_.voxel_res,
                    c_.reuse_world_voxels,
                    c_.world_compute_pixels});
  glBindVertexArray(c_.empty_vao);
}

void FrameRun::discontinuity() {
  VisibilityRefinement vis;
  if (voxels_) {
    // A visibility level past the coarsest compares visibility at the coarsest level.
    vis = {grid(),
           settings_.march,
           settings_.march_samples,
           p_.light_samples.buffer(),
           subset_,
           std::min(settings_.visibility_level, layout_.levels() - 1),
           settings_.visibility_threshold};
  }
  run(p_.discontinuity,
      {gb(), layout_.levels(), {settings_.depth_threshold, settings_.normal_threshold}, vis});
}

void FrameRun::refine() {
  run(p_.refine, {layout_, p_.discontinuity.pyramid, settings_.normal_spread});
}

void FrameRun::reproject() {
  if (!temporal_on_ || !p_.refine.list.valid) return;
  const float pixel_per_depth = 2.0f / (cam_.proj[1][1] * float(h_));
  run(p_.temporal, {layout_, gb(), p_.refine.list, p_.gather.lighting, p_.refine.stencil.id(), cam_,
                    pixel_per_depth});
  temporal_ran_ = true;
}

void FrameRun::gather() {
  // A GPU gathers every VPL in one draw; llvmpipe in draws within its loop limit.
  if (k_ == 0) {
    runs_ = vpl_runs(*sampling_, c_.software ? kLlvmpipeLoopLimit - 64 : (1ll << 60),
                     march_bound(grid(), settings_.march, settings_.march_samples));
  }
  GatherPass::Inputs in{gb(), p_.light_samples.buffer(), frame_.stats.vpl_count, cam_.eye};
  if (voxels_) {
    in.voxels = grid();
    in.march = settings_.march;
    in.march_samples = settings_.march_samples;
  }
  in.runs = runs_;
  if (multires_) {
    in.layout = &layout_;
    in.stencil = p_.refine.stencil.id();
    in.list = &p_.refine.list;
  }
  if (temporal_ran_) {
    in.list = &p_.temporal.fresh;
    in.keep_targets = true;
  }
  run(p_.gather, in);
  if (multires_ && k_ == 0) {
    gather_counts_ = std::move(temporal_ran_ ? p_.temporal.marked_counts : p_.gather.counts);
  }
  if (!multires_) {
    frame_.stats.marked_fraction = 1.0;
    frame_.stats.level_fraction = {1.0};
  }
}

void FrameRun::upsample() {
  run(p_.upsample,
      {{layout_, p_.discontinuity.pyramid, settings_.normal_spread}, p_.gather.lighting});
}

void FrameRun::compose() {
  if (view_ != View::final) {
    run(p_.view,
        {view_, outputs_, w_, h_, settings_.exposure, cam_.zfar, multires_ ? &layout_ : nullptr});
    shown_ = &p_.view.shown;
    return;
  }
  const NamedOutput* irradiance = find_output(outputs_, "irradiance");
  const NamedOutput* specular = find_output(outputs_, "specular");
  run(p_.compose, {gb(), irradiance->texture, specular->texture, settings_.exposure});
  shown_ = &p_.compose.composed;
  if (samples_ > 1) {
    const bool last = k_ == samples_ - 1;
    run(p_.accumulate, {p_.compose.composed, k_ == 0, 1.0f / float(samples_),
                        last ? &p_.compose.composed : nullptr, settings_.exposure});
  }
}

void FrameRun::upsample_compose() {
  // One stage, compose (stages.h): upsample's draws of the coarse levels, then compose upsampling
  // level 0 as it shades each pixel, and the anti-aliasing's sum.
  gl::StageTimers::Scope t(c_.timers, ComposePass::name);
  const PyramidInputs hierarchy{layout_, p_.discontinuity.pyramid, settings_.normal_spread};
  p_.upsample.run(c_.programs, {hierarchy, p_.gather.lighting, /*finest=*/1});
  const UpsampledLighting lighting{hierarchy, p_.gather.lighting, p_.upsample.lighting};
  ComposePass::Inputs in{gb(), 0, 0, settings_.exposure};
  in.upsampled = &lighting;
  p_.compose.run(c_.programs, in);
  shown_ = &p_.compose.composed;
  if (samples_ > 1) {
    const bool last = k_ == samples_ - 1;
    p_.accumulate.run(c_.programs, {p_.compose.composed, k_ == 0, 1.0f / float(samples_),
                                    last ? &p_.compose.composed : nullptr, settings_.exposure});
  }
}

std::uint64_t FrameRun::read_level_stats() {
  if (gather_counts_.empty()) return 0;
  const std::vector<std::uint64_t> counts = gathered_counts(gather_counts_);
  double marked = 0.0, pixels = 0.0;
  for (std::size_t L = 0; L < counts.size(); ++L) {
    marked += double(counts[L]);
    pixels += double(counts[L]) * double(1ull << (2 * L));
  }
  frame_.stats.marked_fraction = marked / (double(w_) * double(h_));
  for (std::size_t L = 0; L < counts.size(); ++L) {
    frame_.stats.level_fraction.push_back(
        pixels > 0.0 ? double(counts[L]) * double(1ull << (2 * L)) / pixels : 0.0);
  }
  return std::uint64_t(marked);
}

void FrameRun::end_temporal(std::uint64_t marked) {
  p_.temporal.end(temporal_ran_, cam_);
  frame_.stats.texels_reused = temporal_ran_ ? p_.temporal.reused(marked) : 0;
  TemporalInfo* info = c_.temporal_info;
  if (info == nullptr) return;
  info->ran = temporal_ran_;
  info->marked = marked;
  info->reused = frame_.stats.texels_reused;
  info->levels.clear();
  if (multires_ && p_.refine.list.valid) {
    const MarkedList* fresh = temporal_ran_ ? &p_.temporal.fresh : nullptr;
    read_temporal_levels(gb(), layout_, p_.refine.list, fresh, *info);
  }
}

Frame FrameRun::finish() {
  {
    gl::StageTimers::Scope t(c_.timers, stage::readback);
    frame_.image = read_u8(shown_->display.id(), shown_->width, shown_->height);
    const View v = settings_.view;
    if (v == View::final || v == View::irradiance || v == View::visibility) {
      frame_.radiance = read_f32(shown_->radiance.id(), shown_->width, shown_->height);
    }
  }
  end_temporal(read_level_stats());
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  frame_.timings = merge_stage_timings(c_.timers.collect());
  const GLenum err = glGetError();
  if (err != GL_NO_ERROR) {
    throw std::runtime_error("GL error " + std::to_string(err) + " during the frame");
  }
  return std::move(frame_);
}

}  // namespace

Frame Pipeline::render(GpuScene& gpu, const Scene& scene, const Camera& camera,
                       const RenderSettings& settings) {
  if (resolve_backend(settings, context_.info().software) == Backend::cpu) {
    return render_cpu(scene, camera, settings, &gpu.ray_scene());
  }
  Impl& s = *impl_;
  gpu.sync(scene);
  glBindVertexArray(s.empty_vao.id());
  FrameRun frame({s.passes, s.programs, s.timers, s.empty_vao.id(), context_.info().software,
                  s.reuse_world_voxels, s.world_compute_pixels, s.fuse_upsample, s.temporal_info},
                 gpu, scene, camera, settings);
  frame.light_samples(s.vpl_cache);
  for (int k = 0; k < frame.samples(); ++k) {
    frame.begin_sample(k);
    frame.gbuffer();
    if (frame.voxels() && k == 0) frame.voxelize();  // one grid serves every sample
    if (frame.multires()) {
      frame.discontinuity();
      frame.refine();
      frame.reproject();
    }
    frame.gather();
    if (frame.fused_upsample()) {
      frame.upsample_compose();
    } else {
      if (frame.multires()) frame.upsample();
      frame.compose();
    }
  }
  return frame.finish();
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
