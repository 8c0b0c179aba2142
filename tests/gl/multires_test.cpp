// The multiresolution pipeline against the full-resolution gather, and its refinement decisions.
#include <gtest/gtest.h>

#include <cmath>
#include <glm/gtc/matrix_transform.hpp>

#include "gl/gl_fixture.h"
#include "renderer/passes/compose.h"
#include "renderer/scene/demo.h"
#include "renderer/scene/gltf.h"

namespace arealight {
namespace {

using testing::decode_levels;
using testing::GlTest;
using testing::look_at;

double radiance_psnr(const Frame& test, const Frame& ref) {
  return psnr_rgb(test.radiance, ref.radiance, max_rgb(ref.radiance));
}

class MultiresTest : public GlTest {
 protected:
  std::pair<Frame, Frame> both(const Scene& s, const Camera& cam, RenderSettings rs) {
    rs.mode = RenderMode::full;
    Frame full = pipeline().render(s, cam, rs);
    rs.mode = RenderMode::multires;
    Frame multi = pipeline().render(s, cam, rs);
    return {std::move(full), std::move(multi)};
  }
};

TEST_F(MultiresTest, DemoSceneMatchesFullResolutionAbove30dB) {
  const Scene s = make_demo_scene();
  RenderSettings rs = testing::small_settings(256, 256);
  rs.visibility = Visibility::none;
  auto [full, multi] = both(s, s.cameras[0], rs);
  const double psnr = radiance_psnr(multi, full);
  EXPECT_GE(psnr, 30.0);
  EXPECT_TRUE(std::isfinite(psnr)) << "multires should not be bit-identical to full";
}

TEST_F(MultiresTest, CornellBoxMatchesFullResolutionAbove30dB) {
  Scene s;
  const GltfResult r =
      load_gltf_file(std::string(AREALIGHT_SHARED_SCENES) + "/cornell-box-original/CornellBox-Original.glb", s);
  ASSERT_TRUE(r.ok) << r.error;
  const Camera cam = s.cameras.empty() ? frame_bounds(s.bounds) : s.cameras[0];
  RenderSettings rs = testing::small_settings(256, 256);
  rs.visibility = Visibility::none;
  auto [full, multi] = both(s, cam, rs);
  EXPECT_GE(radiance_psnr(multi, full), 30.0);
}

TEST_F(MultiresTest, DemoSceneMarksAtMost35PercentOfThePixels) {
  const Scene s = make_demo_scene();
  RenderSettings rs = testing::small_settings(256, 64);
  rs.coarsest_texels = 16;  // the paper's depth of hierarchy at this size
  const Frame f = pipeline().render(s, s.cameras[0], rs);
  EXPECT_GT(f.stats.marked_fraction, 0.0);
  EXPECT_LE(f.stats.marked_fraction, 0.35);
  ASSERT_EQ(f.stats.level_fraction.size(), 5u);  // levels 0..4 at 256x256 (16 texels across level 4)
  double sum = 0.0;
  for (double x : f.stats.level_fraction) sum += x;
  EXPECT_NEAR(sum, 1.0, 1e-9);
}

TEST_F(MultiresTest, FlatLitPlaneUsesCoarseLevelsForOver90PercentOfItsPixels) {
  Scene s;
  const int white = add_material(s, "white", {0.8f, 0.8f, 0.8f}, 0.8f);
  add_quad(s, "floor", white, {-20, 0, 20}, {20, 0, 20}, {20, 0, -20}, {-20, 0, -20});
  // A light above and behind the camera, outside the view, lighting the floor unevenly.
  s.add_rect_light("lamp", {0.0f, 3.0f, 2.5f}, {0, -1, 0}, {0, 0, -1}, {1.0f, 1.0f}, glm::vec3(1.0f), 8.0f);
  const Camera cam = look_at({0.0f, 2.0f, 3.0f}, {0.0f, 0.0f, 0.0f}, 40.0f);
  RenderSettings rs = testing::small_settings(256, 64);
  rs.view = View::levels;
  const Frame f = pipeline().render(s, cam, rs);
  const std::vector<int> levels = decode_levels(f.image);
  int covered = 0, coarse = 0;
  for (int l : levels) {
    covered += l >= 0;
    coarse += l >= 2;
  }
  ASSERT_GT(covered, int(levels.size() * 9 / 10)) << "the floor should fill the view";
  EXPECT_GT(double(coarse) / covered, 0.9);
  // The plane is lit, and unevenly (so the coarse levels are not hiding a flat zero).
  rs.view = View::final;
  const Frame lit = pipeline().render(s, cam, rs);
  const glm::vec3 near = testing::mean_rgb(lit.radiance, 100, 230, 156, 250);
  const glm::vec3 far = testing::mean_rgb(lit.radiance, 100, 10, 156, 30);
  EXPECT_GT(near.g, 0.0f);
  EXPECT_GT(near.g, 1.5f * far.g);
}

TEST_F(MultiresTest, PixelsAlongADepthEdgeUseLevelZero) {
  Scene s;
  const int white = add_material(s, "white", {0.8f, 0.8f, 0.8f}, 0.9f);
  add_quad(s, "back", white, {-4, -4, -3}, {4, -4, -3}, {4, 4, -3}, {-4, 4, -3});
  // A panel in front covering the left of the view; its right edge at x = 0 is a depth edge.
  add_quad(s, "panel", white, {-3, -3, 0}, {0, -3, 0}, {0, 3, 0}, {-3, 3, 0});
  s.add_rect_light("lamp", {0.0f, 0.0f, 2.5f}, {0, 0, -1}, {0, 1, 0}, {2.0f, 2.0f}, glm::vec3(1.0f), 4.0f);
  const Camera cam = look_at({0.0f, 0.0f, 3.0f}, {0.0f, 0.0f, 0.0f}, 50.0f);
  RenderSettings rs = testing::small_settings(128, 64);
  rs.view = View::levels;
  rs.coarsest_texels = 16;  // levels 0..3 at this size
  const Frame f = pipeline().render(s, cam, rs);
  const std::vector<int> levels = decode_levels(f.image);
  // The edge x = 0 projects to the image's centre column: pixels 63 | 64.
  int checked = 0;
  for (int y = 8; y < 120; ++y) {
    for (int x : {63, 64}) {
      EXPECT_EQ(levels[std::size_t(y) * 128 + std::size_t(x)], 0) << "pixel " << x << "," << y;
      ++checked;
    }
  }
  EXPECT_EQ(checked, 224);
  // Away from the edge the panel and the wall use coarser levels.
  EXPECT_GE(levels[64 * 128 + 30], 2);
  EXPECT_GE(levels[64 * 128 + 100], 2);
}

TEST_F(MultiresTest, AFrameOfAnotherSizeDoesNotChangeTheNextRefinement) {
  // The pipeline keeps its targets between frames: a smaller frame before must leave the next
  // frame's refinement (its visibility marks included) as a fresh pipeline makes it.
  const Scene s = make_demo_scene();
  RenderSettings rs = testing::small_settings(256, 64);
  rs.view = View::refinement;
  Pipeline fresh(context());
  const Image expected = fresh.render(s, s.cameras[0], rs).image;
  RenderSettings small = rs;
  small.width = small.height = 128;  // the smallest size with a visibility level (3 of 0..3)
  pipeline().render(s, s.cameras[0], small);
  const Image after = pipeline().render(s, s.cameras[0], rs).image;
  ASSERT_EQ(after.rgba8.size(), expected.rgba8.size());
  std::size_t differ = 0;
  for (std::size_t i = 0; i < after.rgba8.size(); ++i) differ += after.rgba8[i] != expected.rgba8[i];
  EXPECT_EQ(differ, 0u);
}

TEST_F(MultiresTest, DebugViewsAreProducedAndDifferFromTheFinalImage) {
  const Scene s = make_demo_scene();
  RenderSettings rs = testing::small_settings(128, 64);
  const Frame final_frame = pipeline().render(s, s.cameras[0], rs);
  for (View v : {View::levels, View::refinement, View::discontinuities}) {
    rs.view = v;
    const Frame f = pipeline().render(s, s.cameras[0], rs);
    ASSERT_FALSE(f.image.empty()) << to_string(v);
    EXPECT_EQ(f.image.height, 128) << to_string(v);
    if (v == View::refinement) {
      EXPECT_GT(f.image.width, 128) << "the flattened buffer holds every level";
      EXPECT_LT(f.image.width, 256);
    } else {
      EXPECT_EQ(f.image.width, 128);
    }
    double diff = 0.0;
    for (int y = 0; y < 128; ++y) {
      for (int x = 0; x < 128; ++x) {
        diff += glm::length(testing::pixel(f.image, x, y) - testing::pixel(final_frame.image, x, y));
      }
    }
    EXPECT_GT(diff / (128.0 * 128.0), 0.05) << to_string(v) << " looks like the final image";
  }
}

}  // namespace
}  // namespace arealight
