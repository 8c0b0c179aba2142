// Compose with upsample fused into it (a multiresolution frame's final image) against the two
// passes run apart: the same image, and the stages that say which ran.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include "gl/gl_fixture.h"
#include "renderer/scene/demo.h"
#include "renderer/scene/gltf.h"
#include "renderer/stages.h"

namespace arealight {
namespace {

using testing::cornell_box;

class ComposeTest : public testing::GlTest {
 protected:
  void TearDown() override { pipeline().fuse_upsample(true); }

  // The frame rendered with the passes fused, then apart.
  std::pair<Frame, Frame> fused_and_apart(const Scene& s, const Camera& cam,
                                          const RenderSettings& rs) {
    pipeline().fuse_upsample(true);
    Frame fused = pipeline().render(s, cam, rs);
    pipeline().fuse_upsample(false);
    Frame apart = pipeline().render(s, cam, rs);
    pipeline().fuse_upsample(true);
    return {std::move(fused), std::move(apart)};
  }
};

std::vector<std::string> stage_names(const Frame& f) {
  std::vector<std::string> names;
  for (const StageTiming& t : f.timings) names.push_back(t.name);
  return names;
}

bool has(const std::vector<std::string>& names, const char* stage) {
  return std::find(names.begin(), names.end(), stage) != names.end();
}

// The tolerance of the comparison: float rounding. Linear radiance within 1e-5 relative (plus
// 1e-6 absolute, for near-black pixels); display bytes within 1 step of 255.
constexpr float kRelative = 1e-5f;
constexpr float kAbsolute = 1e-6f;
constexpr int kDisplaySteps = 1;

void expect_same_image(const Frame& fused, const Frame& apart, const std::string& what) {
  ASSERT_EQ(fused.radiance.rgba32f.size(), apart.radiance.rgba32f.size()) << what;
  ASSERT_EQ(fused.image.rgba8.size(), apart.image.rgba8.size()) << what;
  std::size_t radiance_off = 0;
  float worst = 0.0f;
  for (std::size_t i = 0; i < fused.radiance.rgba32f.size(); ++i) {
    const float a = fused.radiance.rgba32f[i], b = apart.radiance.rgba32f[i];
    const float d = std::abs(a - b);
    worst = std::max(worst, d);
    if (d > kAbsolute + kRelative * std::max(std::abs(a), std::abs(b))) ++radiance_off;
  }
  EXPECT_EQ(radiance_off, 0u) << what << ": largest radiance difference " << worst;
  int worst_step = 0;
  for (std::size_t i = 0; i < fused.image.rgba8.size(); ++i) {
    worst_step =
        std::max(worst_step, std::abs(int(fused.image.rgba8[i]) - int(apart.image.rgba8[i])));
  }
  EXPECT_LE(worst_step, kDisplaySteps) << what;
}

TEST_F(ComposeTest, FusedUpsampleGivesTheImageOfTheTwoPassesApart) {
  const Scene demo = make_demo_scene();
  const Scene box = cornell_box();
  ASSERT_FALSE(box.primitives.empty());
  struct Case {
    const char* name;
    const Scene& scene;
    Camera camera;
  };
  const Case cases[] = {
      {"demo", demo, demo.cameras[0]},
      {"cornell", box, box.cameras.empty() ? frame_bounds(box.bounds) : box.cameras[0]}};
  for (const Case& c : cases) {
    for (Visibility vis : {Visibility::none, Visibility::voxel}) {
      for (int samples : {1, 4}) {
        RenderSettings rs = testing::small_settings(96, 64);
        rs.height = 80;  // odd level sizes below: 96x80, 48x40, 24x20, 12x10
        rs.coarsest_texels = 8;
        rs.voxel_res = 32;
        rs.visibility = vis;
        rs.samples = samples;
        const std::string what = std::string(c.name) + ", visibility " + to_string(vis) +
                                 ", samples " + std::to_string(samples);
        const auto [fused, apart] = fused_and_apart(c.scene, c.camera, rs);
        // The frames interpolate: most pixels took their lighting from a coarser level.
        ASSERT_LT(fused.stats.marked_fraction, 0.5) << what;
        EXPECT_EQ(fused.stats.marked_fraction, apart.stats.marked_fraction) << what;
        expect_same_image(fused, apart, what);
        EXPECT_FALSE(has(stage_names(fused), stage::upsample)) << what;
        EXPECT_TRUE(has(stage_names(apart), stage::upsample)) << what;
      }
    }
  }
}

TEST_F(ComposeTest, AFusedFrameNamesNoUpsampleStage) {
  const Scene s = make_demo_scene();
  RenderSettings rs = testing::small_settings(64, 16);
  rs.visibility = Visibility::none;
  const std::vector<std::string> fused = {
      stage::light_samples, stage::gbuffer, stage::discontinuity, stage::refine,
      stage::gather,        stage::compose, stage::readback};
  EXPECT_EQ(stage_names(pipeline().render(s, s.cameras[0], rs)), fused);
  // A view of the lighting reads the full-resolution lighting: upsample runs apart.
  const std::vector<std::string> apart = {
      stage::light_samples, stage::gbuffer,  stage::discontinuity, stage::refine,
      stage::gather,        stage::upsample, stage::compose,       stage::readback};
  for (View v : {View::irradiance, View::visibility}) {
    rs.view = v;
    EXPECT_EQ(stage_names(pipeline().render(s, s.cameras[0], rs)), apart) << to_string(v);
  }
  rs.view = View::final;
  pipeline().fuse_upsample(false);
  EXPECT_EQ(stage_names(pipeline().render(s, s.cameras[0], rs)), apart);
}

}  // namespace
}  // namespace arealight
