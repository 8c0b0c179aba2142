// The multiresolution gather's two paths on the same frame: the compute gather over the compacted
// list of marked texels (GatherPath::compacted) against the fragment gather over the stencil
// (GatherPath::stencil). The passes up to the refinement run here as the pipeline runs them.
#include "renderer/passes/gather.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "gl/gl_fixture.h"
#include "renderer/gl/gpu_scene.h"
#include "renderer/gl/program.h"
#include "renderer/passes/compact.h"
#include "renderer/passes/compose.h"
#include "renderer/passes/discontinuity.h"
#include "renderer/passes/gbuffer.h"
#include "renderer/passes/light_samples_pass.h"
#include "renderer/passes/refine.h"
#include "renderer/passes/upsample.h"
#include "renderer/passes/voxelize.h"
#include "renderer/scene/demo.h"
#include "renderer/scene/gltf.h"
#include "renderer/technique/camera.h"
#include "renderer/technique/light_sampling.h"

namespace arealight {
namespace {

using testing::cornell_box;
using testing::first_camera;
using testing::GlTest;

class GatherTest : public GlTest {};

// What a RefinedFrame differs in from the default settings.
struct FrameOptions {
  int size = 128;
  int vpls = 64;
  bool visibility = false;
  int voxel_res = 64;
  int coarsest_texels = 8;  // so a small frame has 5 levels
  int levels = RenderSettings{}.levels;
  RefinePass* refine = nullptr;  // the refinement to run (null: the frame's own)
};

// One frame's passes up to the refinement, as the pipeline runs them, and its gather by either
// path.
struct RefinedFrame {
  RefinedFrame(const Scene& s, const FrameOptions& o)
      : scene(s), gpu(std::make_shared<GpuScene>(s)), refine(o.refine ? *o.refine : own_refine) {
    settings = testing::small_settings(o.size, o.vpls);
    settings.coarsest_texels = o.coarsest_texels;
    settings.levels = o.levels;
    settings.visibility = o.visibility ? Visibility::voxel : Visibility::none;
    glBindVertexArray(vao.id());
    cam = camera_matrices(first_camera(s), s.bounds, 1.0f);
    sampling = place_vpls(s, settings.vpls, o.visibility ? settings.visibility_samples : 0);
    light.run(programs, {s, *gpu, sampling});
    gbuffer.run(programs, {{s, *gpu, cam}, o.size, o.size, true});
    glBindVertexArray(vao.id());
    layout = make_multires_layout(o.size, o.size, settings.levels, settings.coarsest_texels);
    VisibilityRefinement vis;
    if (o.visibility) {
      voxelize.run(programs, {{s, *gpu, cam},
                              1.0f,
                              gbuffer.gbuffer.position.id(),
                              DepthRange{},
                              VoxelSpace::world,
                              o.voxel_res,
                              true});
      glBindVertexArray(vao.id());
      vis = {&voxelize.grid,
             settings.march,
             settings.march_samples,
             light.buffer(),
             refinement_subset(sampling),
             std::min(settings.visibility_level, layout.levels() - 1),
             settings.visibility_threshold};
    }
    discontinuity.run(programs, {gbuffer.gbuffer,
                                 layout.levels(),
                                 {settings.depth_threshold, settings.normal_threshold},
                                 vis});
    refine.run(programs, {layout, discontinuity.pyramid, settings.normal_spread});
  }

  GatherPass::Inputs inputs(GatherPath path) const {
    GatherPass::Inputs in{gbuffer.gbuffer, light.buffer(), int(sampling.vpls.size()), cam.eye};
    if (settings.visibility == Visibility::voxel) {
      in.voxels = &voxelize.grid;
      in.march = settings.march;
      in.march_samples = settings.march_samples;
    }
    in.runs = runs;
    in.layout = &layout;
    in.stencil = refine.stencil.id();
    in.list = &refine.list;
    in.path = path;
    return in;
  }
  void gather(GatherPass& pass, GatherPath path) { pass.run(programs, inputs(path)); }

  // The final image (linear radiance) from a gather's lighting, as the pipeline composes it.
  std::vector<float> compose(const GatherPass& pass) {
    UpsamplePass up;
    up.run(programs, {{layout, discontinuity.pyramid, settings.normal_spread}, pass.lighting});
    ComposePass comp;
    comp.run(programs, {gbuffer.gbuffer, up.lighting.irradiance.id(), up.lighting.specular.id(),
                        settings.exposure});
    std::vector<float> px(std::size_t(comp.composed.width) * std::size_t(comp.composed.height) * 4);
    glGetTextureImage(comp.composed.radiance.id(), 0, GL_RGBA, GL_FLOAT,
                      GLsizei(px.size() * sizeof(float)), px.data());
    return px;
  }

  // The refinement's stencil, one value a texel of the flattened buffer (row 0 at the bottom).
  std::vector<std::uint8_t> stencil() const {
    std::vector<std::uint32_t> ds(std::size_t(layout.width) * std::size_t(layout.height));
    glGetTextureImage(refine.stencil.id(), 0, GL_DEPTH_STENCIL, GL_UNSIGNED_INT_24_8,
                      GLsizei(ds.size() * sizeof(std::uint32_t)), ds.data());
    std::vector<std::uint8_t> out(ds.size());
    for (std::size_t i = 0; i < ds.size(); ++i) out[i] = std::uint8_t(ds[i] & 0xFFu);
    return out;
  }

  // The level whose block holds texel (x, y) of the flattened buffer, or -1.
  int level_at(int x, int y) const {
    for (int L = 0; L < layout.levels(); ++L) {
      const glm::ivec4 r = layout.rects[std::size_t(L)];
      if (x >= r.x && y >= r.y && x < r.x + r.z && y < r.y + r.w) return L;
    }
    return -1;
  }

  const Scene& scene;
  std::shared_ptr<GpuScene> gpu;
  RenderSettings settings;
  gl::VertexArray vao = gl::make_vertex_array();
  gl::ProgramCache programs;
  CameraMatrices cam;
  LightSampling sampling;
  LightSamplesPass light;
  GBufferPass gbuffer;
  VoxelizePass voxelize;
  DiscontinuityPass discontinuity;
  RefinePass own_refine;
  RefinePass& refine;
  MultiresLayout layout;
  std::vector<std::pair<int, int>> runs;  // empty: one run of every VPL
};

std::vector<float> read_rgba32f(const gl::Texture& t, int w, int h) {
  std::vector<float> px(std::size_t(w) * std::size_t(h) * 4);
  glGetTextureImage(t.id(), 0, GL_RGBA, GL_FLOAT, GLsizei(px.size() * sizeof(float)), px.data());
  return px;
}

// The stencil-marked texels of `f`'s flattened buffer (row 0 at the bottom), and per level.
struct StencilMarks {
  std::vector<bool> marked;
  std::vector<std::uint64_t> per_level;
  std::size_t count = 0;
};
StencilMarks stencil_marks(const RefinedFrame& f) {
  const std::vector<std::uint8_t> stencil = f.stencil();
  const std::size_t w = std::size_t(f.layout.width);
  StencilMarks m{std::vector<bool>(stencil.size(), false),
                 std::vector<std::uint64_t>(std::size_t(f.layout.levels()), 0), 0};
  for (std::size_t i = 0; i < stencil.size(); ++i) {
    if (stencil[i] != 1) continue;
    const int level = f.level_at(int(i % w), int(i / w));
    EXPECT_GE(level, 0) << "a stencil mark outside every level's block";
    if (level < 0) continue;
    m.marked[i] = true;
    ++m.per_level[std::size_t(level)];
    ++m.count;
  }
  return m;
}

// Checks that the refinement's list holds each stencil-marked texel of `f` exactly once, at its
// level, and nothing else, sized for every level's texels; returns the stencil's marks.
StencilMarks expect_list_is_the_stencil(const RefinedFrame& f) {
  const StencilMarks stencil = stencil_marks(f);
  const MarkedList& list = f.refine.list;
  EXPECT_TRUE(list.valid);
  const std::size_t w = std::size_t(f.layout.width);
  EXPECT_EQ(list.capacity, level_texels(f.layout));
  std::vector<int> times(stencil.marked.size(), 0);
  const std::vector<MarkedTexel> listed = list.read_texels();
  for (const MarkedTexel& t : listed) {
    EXPECT_TRUE(t.x >= 0 && t.y >= 0 && t.x < f.layout.width && t.y < f.layout.height);
    if (!(t.x >= 0 && t.y >= 0 && t.x < f.layout.width && t.y < f.layout.height)) continue;
    ++times[std::size_t(t.y) * w + std::size_t(t.x)];
    EXPECT_EQ(t.level, f.level_at(t.x, t.y)) << "texel " << t.x << "," << t.y;
  }
  std::size_t wrong = 0;
  for (std::size_t i = 0; i < times.size(); ++i) wrong += times[i] != (stencil.marked[i] ? 1 : 0);
  EXPECT_EQ(wrong, 0u) << "texels listed other than once where marked, or listed where not";
  const MarkedCounts counts = list.read_counts();
  EXPECT_EQ(std::size_t(counts.count), stencil.count);
  EXPECT_EQ(listed.size(), stencil.count);
  for (int L = 0; L < f.layout.levels(); ++L) {
    EXPECT_EQ(counts.level[L], stencil.per_level[std::size_t(L)]) << "level " << L;
  }
  // The compute gather's dispatch covers the list: 64 texels a group.
  EXPECT_EQ(std::uint64_t(counts.dispatch_groups[0]) * counts.dispatch_groups[1] *
                counts.dispatch_groups[2],
            (stencil.count + 63) / 64);
  return stencil;
}

// Runs `check` on the demo and the Cornell box, each without and with voxel visibility, each case
// traced by its name.
void for_each_scene_and_visibility(const std::function<void(const Scene&, bool)>& check) {
  const Scene demo = make_demo_scene(), box = cornell_box();
  for (const Scene* s : {&demo, &box}) {
    for (const bool visibility : {false, true}) {
      SCOPED_TRACE(std::string(s == &demo ? "demo" : "cornell box") +
                   (visibility ? ", voxel visibility" : ", no visibility"));
      check(*s, visibility);
    }
  }
}

TEST_F(GatherTest, TheRefinementListsExactlyTheStencilMarkedTexelsOnce) {
  for_each_scene_and_visibility([&](const Scene& scene, bool visibility) {
    FrameOptions o;
    o.visibility = visibility;
    RefinedFrame f(scene, o);
    const StencilMarks stencil = expect_list_is_the_stencil(f);
    // Not a trivial refinement: some texels marked, at three levels or more, most not.
    EXPECT_GE(f.layout.levels(), 4);
    EXPECT_GT(stencil.count, 0u);
    EXPECT_LT(stencil.count, level_texels(f.layout) / 2);
    EXPECT_GE(std::count_if(stencil.per_level.begin(), stencil.per_level.end(),
                            [](std::uint64_t n) { return n > 0; }),
              3);
    // The compute gather reports the same counts, level by level.
    GatherPass pass;
    f.gather(pass, GatherPath::compacted);
    EXPECT_EQ(gathered_counts(pass.counts), stencil.per_level);
  });
}

TEST_F(GatherTest, AListSizedForASmallerFrameIsResizedForALargerOne) {
  // Level 0 alone: every covered pixel is marked, so a larger frame marks more texels than the
  // smaller frame's list holds (a list kept at its old size, or sized from a coarser level, would
  // drop some; a texel listed twice would show in the count).
  const Scene box = cornell_box();
  RefinePass refine;
  for (const int size : {64, 128, 96}) {
    SCOPED_TRACE("size " + std::to_string(size));
    FrameOptions o;
    o.size = size;
    o.levels = 0;
    o.refine = &refine;
    RefinedFrame f(box, o);
    const StencilMarks stencil = expect_list_is_the_stencil(f);
    EXPECT_GT(stencil.count, std::size_t(size * size / 3)) << "the box covers over a third";
    if (size == 128) {
      EXPECT_GT(stencil.count, std::size_t(64 * 64)) << "more than the 64^2 frame's list holds";
    }
  }
}

TEST_F(GatherTest, AFrameTooLargeToListIsGatheredOverTheStencil) {
  // A layout past the list's packing (x in 15 bits) is not listed, and neither is one past GL's
  // storage block size; the refinement then marks the stencil alone and the compute path's gather
  // falls back to it, with the same lighting and counts.
  MultiresLayout wide;
  wide.width = 40000;
  wide.height = 16;
  wide.rects = {{0, 0, 40000, 16}};
  EXPECT_FALSE(MarkedList::fits(wide));
  GLint64 max_block = 0;
  glGetInteger64v(GL_MAX_SHADER_STORAGE_BLOCK_SIZE, &max_block);
  const MultiresLayout big = make_multires_layout(8192, 8192, 8, 1);
  EXPECT_EQ(MarkedList::fits(big), level_texels(big) * 4 <= std::size_t(max_block));
  const Scene demo = make_demo_scene();
  RefinedFrame f(demo, FrameOptions{});
  EXPECT_TRUE(MarkedList::fits(f.layout));
  GatherPass listed, fragment, fallback;
  f.gather(listed, GatherPath::compacted);
  f.gather(fragment, GatherPath::stencil);
  f.refine.list.valid = false;  // as for a frame too large to list
  f.gather(fallback, GatherPath::compacted);
  EXPECT_TRUE(fallback.counts.levels.id() == 0 && !fallback.counts.queries.empty())
      << "the fallback counts by occlusion queries, as the stencil path does";
  EXPECT_EQ(gathered_counts(fallback.counts), gathered_counts(listed.counts));
  const int w = f.layout.width, h = f.layout.height;
  EXPECT_EQ(read_rgba32f(fallback.lighting.irradiance, w, h),
            read_rgba32f(fragment.lighting.irradiance, w, h));
}

// The largest difference between two lighting readbacks relative to the larger magnitude (1 where
// one is zero and the other is not), over the RGBA of every texel.
double max_relative_difference(const std::vector<float>& a, const std::vector<float>& b,
                               std::size_t* differing) {
  double worst = 0.0;
  *differing = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const double d = std::abs(double(a[i]) - double(b[i]));
    const double m = std::max(std::abs(double(a[i])), std::abs(double(b[i])));
    if (d > 0.0) ++*differing;
    worst = std::max(worst, m > 0.0 ? d / m : 0.0);
  }
  return worst;
}

// The compute gather runs the fragment gather's code (gather.glsl) on the same texels: both give
// the same lighting at every texel of the flattened buffer to float rounding (relative 1e-5; the
// two stages may round a sum differently), zero where nothing is marked, and the same final image.
TEST_F(GatherTest, ComputeGatherEqualsTheFragmentGatherAndTheFinalImagesMatch) {
  for_each_scene_and_visibility([&](const Scene& scene, bool visibility) {
    FrameOptions o;
    o.vpls = 128;
    o.visibility = visibility;
    RefinedFrame f(scene, o);
    // Several VPL runs, as llvmpipe's loop limit splits them: each run adds to the ones before.
    f.runs = vpl_runs(f.sampling, visibility ? 2000 : 48,
                      march_bound(visibility ? &f.voxelize.grid : nullptr, f.settings.march,
                                  f.settings.march_samples));
    ASSERT_GE(f.runs.size(), 2u);
    GatherPass compute, fragment;
    f.gather(compute, GatherPath::compacted);
    f.gather(fragment, GatherPath::stencil);
    EXPECT_EQ(gathered_counts(compute.counts), gathered_counts(fragment.counts));
    const int w = f.layout.width, h = f.layout.height;
    const std::vector<float> ci = read_rgba32f(compute.lighting.irradiance, w, h);
    const std::vector<float> fi = read_rgba32f(fragment.lighting.irradiance, w, h);
    const std::vector<float> cs = read_rgba32f(compute.lighting.specular, w, h);
    const std::vector<float> fs = read_rgba32f(fragment.lighting.specular, w, h);
    std::size_t lit = 0;
    for (std::size_t i = 0; i < ci.size(); i += 4) lit += ci[i] + ci[i + 1] + ci[i + 2] > 0.0f;
    EXPECT_GT(lit, 100u) << "the gather lit texels";
    std::size_t differing = 0;
    EXPECT_LE(max_relative_difference(ci, fi, &differing), 1e-5) << differing << " values differ";
    EXPECT_LE(max_relative_difference(cs, fs, &differing), 1e-5) << differing << " values differ";
    const std::vector<float> compute_image = f.compose(compute),
                             fragment_image = f.compose(fragment);
    EXPECT_LE(max_relative_difference(compute_image, fragment_image, &differing), 1e-5)
        << differing << " values differ";
  });
}

}  // namespace
}  // namespace arealight
