// Voxel visibility against exact ray-triangle visibility, soft shadows, acne, the world grid.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "gl/gl_fixture.h"
#include "renderer/passes/gbuffer.h"
#include "renderer/reference/reference.h"
#include "renderer/scene/demo.h"

namespace arealight {
namespace {

using testing::decode_levels;
using testing::GlTest;
using testing::look_at;
using testing::mean_rgb;
using testing::pixel;

class VisibilityTest : public GlTest {};

// A closed slab of the given half sizes and thickness whose underside is at `height`.
void add_slab(Scene& s, int material, glm::vec2 half, float thickness, float height) {
  add_box(s, "slab", material, {0.0f, 0.0f}, half, thickness, 0.0f);
  for (std::size_t v = s.vertices.size() - 24; v < s.vertices.size(); ++v) s.vertices[v].position.y += height;
  s.finalize();
}

TEST_F(VisibilityTest, BoxCastsAShadowWithAGradedPenumbra) {
  // A light 1.2 wide (x in [-1.8, -0.6]) at height 2 beside a 0.8-tall box (x in [-0.3, 0.3]):
  // on the floor, the umbra spans x in [0.3, 0.9] and the penumbra x in [0.9, 1.7] (similar
  // triangles over the box's top edge). Walk along +x from the box's side.
  Scene s;
  const int white = add_material(s, "white", {0.8f, 0.8f, 0.8f}, 1.0f);
  add_quad(s, "floor", white, {-3, 0, 3}, {3, 0, 3}, {3, 0, -3}, {-3, 0, -3});
  add_box(s, "box", white, {0.0f, 0.0f}, {0.3f, 0.3f}, 0.8f, 0.0f);
  s.add_rect_light("lamp", {-1.2f, 2.0f, 0.0f}, {0, -1, 0}, {0, 0, -1}, {1.2f, 0.8f}, glm::vec3(1.0f), 6.0f);
  const Camera cam = look_at({0.0f, 4.5f, 0.01f}, {0.0f, 0.0f, 0.0f}, 60.0f, {0.0f, 0.0f, -1.0f});
  RenderSettings rs = testing::small_settings(128, 256);
  rs.view = View::visibility;
  const Frame f = pipeline().render(s, cam, rs);
  // Image row through z = 0 (the image centre row), columns over x from the box's +x face on.
  const CameraMatrices m = camera_matrices(cam, s.bounds, 1.0f);
  auto column_of = [&](float x) {
    glm::vec4 c = m.view_proj * glm::vec4(x, 0.0f, 0.0f, 1.0f);
    return int((c.x / c.w * 0.5f + 0.5f) * 128.0f);
  };
  const int y = 64;
  auto vis_at = [&](float x) {
    const int cx = column_of(x);
    return (pixel(f.radiance, cx, y - 1).r + pixel(f.radiance, cx, y).r + pixel(f.radiance, cx, y + 1).r) / 3.0f;
  };
  // The exact reference's visibility along the same row.
  const ReferenceImage ref = render_reference(s, cam, rs);
  auto ref_at = [&](float x) { return pixel(ref.visibility, column_of(x), y).r; };
  auto penumbra = [](auto&& vis, float& lo, float& hi) {
    lo = hi = -1.0f;
    for (float x = 0.45f; x <= 2.25f; x += 0.05f) {
      if (lo < 0.0f && vis(x) > 0.1f) lo = x;
      if (hi < 0.0f && vis(x) > 0.9f) hi = x;
    }
  };
  float lo = 0, hi = 0, ref_lo = 0, ref_hi = 0;
  penumbra(vis_at, lo, hi);
  penumbra(ref_at, ref_lo, ref_hi);
  EXPECT_LT(vis_at(0.45f), 0.1f) << "umbra next to the box";
  EXPECT_GT(vis_at(2.2f), 0.95f) << "lit outside the shadow";
  ASSERT_GT(lo, 0.0f);
  ASSERT_GT(hi, 0.0f);
  // Graded: the rise from 10% to 90% takes a real width (the light is 1.2 wide), not one step.
  EXPECT_GE(hi - lo, 0.3f) << "penumbra " << lo << ".." << hi;
  const float mid = vis_at(0.5f * (lo + hi));
  EXPECT_GT(mid, 0.2f);
  EXPECT_LT(mid, 0.8f);
  for (float x = lo; x + 0.1f <= hi; x += 0.1f) EXPECT_GT(vis_at(x + 0.1f), vis_at(x) - 0.1f) << "at x = " << x;
  // Where the exact reference puts it, within the voxels' offsets.
  EXPECT_NEAR(0.5f * (lo + hi), 0.5f * (ref_lo + ref_hi), 0.3f);
  EXPECT_NEAR(hi - lo, ref_hi - ref_lo, 0.3f);
}

TEST_F(VisibilityTest, VoxelVisibilityAgreesWithExactOnNinetyPercentOfPixels) {
  const Scene s = make_demo_scene();
  RenderSettings rs = testing::small_settings(128, 256);
  rs.view = View::visibility;
  rs.mode = RenderMode::full;
  const Frame gpu = pipeline().render(s, s.cameras[0], rs);
  const ReferenceImage ref = render_reference(s, s.cameras[0], rs);
  int covered = 0, agree = 0;
  for (int y = 0; y < 128; ++y) {
    for (int x = 0; x < 128; ++x) {
      const std::size_t i = (std::size_t(y) * 128 + std::size_t(x)) * 4;
      if (ref.radiance.rgba32f[i + 3] <= 0.0f) continue;
      ++covered;
      agree += std::abs(pixel(gpu.radiance, x, y).r - ref.visibility.rgba32f[i]) <= 0.1f;
    }
  }
  ASSERT_GT(covered, 128 * 100);
  EXPECT_GE(double(agree) / covered, 0.9) << agree << " of " << covered;
}

TEST_F(VisibilityTest, MultiresWithVoxelsIsWithin26dBOfTheExactReference) {
  const Scene s = make_demo_scene();
  RenderSettings rs = testing::small_settings(128, 256);
  const Frame gpu = pipeline().render(s, s.cameras[0], rs);
  const ReferenceImage ref = render_reference(s, s.cameras[0], rs);
  EXPECT_GE(psnr_rgb(gpu.radiance, ref.radiance, max_rgb(ref.radiance)), 26.0);
  // And the shadows matter: without visibility the image is further from the reference.
  rs.visibility = Visibility::none;
  const Frame unshadowed = pipeline().render(s, s.cameras[0], rs);
  EXPECT_LT(psnr_rgb(unshadowed.radiance, ref.radiance, max_rgb(ref.radiance)),
            psnr_rgb(gpu.radiance, ref.radiance, max_rgb(ref.radiance)));
}

// Mean |a - b| over the pixels `b` covers, relative to b's mean there (irradiance views).
double relative_l1(const Image& a, const Image& b) {
  double diff = 0.0, sum = 0.0;
  for (std::size_t i = 0; i + 3 < b.rgba32f.size(); i += 4) {
    if (b.rgba32f[i + 3] <= 0.0f) continue;
    for (int c = 0; c < 3; ++c) {
      diff += std::abs(double(a.rgba32f[i + std::size_t(c)]) - double(b.rgba32f[i + std::size_t(c)]));
      sum += double(b.rgba32f[i + std::size_t(c)]);
    }
  }
  return sum > 0.0 ? diff / sum : 1.0;
}

TEST_F(VisibilityTest, ClusteredVisibilityStaysWithinTwoPercentOfPerVplVisibility) {
  // 1024 VPLs with visibility_samples 32 (the default): each visibility test stands for a block of
  // 32 VPLs. Against a test per VPL the irradiance differs by at most 2% (relative L1 over the
  // image; 1.1% measured, 2.6% with one test a light), on both backends, at full resolution so
  // that only the visibility differs. The shadows the clusters keep are real: dropping visibility
  // moves the image at least six times as far (ten measured, four with one test a light).
  const Scene s = make_demo_scene();
  for (Backend b : {Backend::gl, Backend::cpu}) {
    RenderSettings rs = testing::small_settings(96, 1024);
    rs.backend = b;
    rs.mode = RenderMode::full;
    rs.view = View::irradiance;
    RenderSettings per_vpl = rs;
    per_vpl.visibility_samples = 0;
    RenderSettings open = rs;
    open.visibility = Visibility::none;
    const Frame clustered = pipeline().render(s, s.cameras[0], rs);
    const Frame exact_clusters = pipeline().render(s, s.cameras[0], per_vpl);
    const Frame unshadowed = pipeline().render(s, s.cameras[0], open);
    const double err = relative_l1(clustered.radiance, exact_clusters.radiance);
    const double shadows = relative_l1(unshadowed.radiance, exact_clusters.radiance);
    EXPECT_LE(err, 0.02) << to_string(b);
    EXPECT_GT(err, 0.0) << to_string(b) << ": the clustered frame is the per-VPL one (no clusters ran)";
    EXPECT_GE(shadows, 6.0 * err) << to_string(b) << ": clustered " << err << ", unshadowed " << shadows;
  }
}

TEST_F(VisibilityTest, LitUnoccludedPlaneShowsNoAcne) {
  Scene s;
  const int white = add_material(s, "white", {0.8f, 0.8f, 0.8f}, 1.0f);
  add_quad(s, "floor", white, {-3, 0, 3}, {3, 0, 3}, {3, 0, -3}, {-3, 0, -3});
  s.add_rect_light("lamp", {0.0f, 1.5f, 0.0f}, {0, -1, 0}, {0, 0, -1}, {1.0f, 1.0f}, glm::vec3(1.0f), 4.0f);
  const Camera cam = look_at({0.0f, 2.5f, 3.0f}, {0.0f, 0.0f, 0.0f}, 45.0f);
  for (VoxelSpace space : {VoxelSpace::frustum, VoxelSpace::world}) {
    for (March march : {March::jitter, March::dda}) {
      RenderSettings rs = testing::small_settings(128, 64);
      rs.view = View::visibility;
      rs.voxels = space;
      rs.march = march;
      const Frame f = pipeline().render(s, cam, rs);
      // Bound: every floor pixel sees at least 99% of the VPLs it faces (nothing occludes).
      float lowest = 1.0f;
      int covered = 0;
      for (int y = 0; y < 128; ++y) {
        for (int x = 0; x < 128; ++x) {
          const std::size_t i = (std::size_t(y) * 128 + std::size_t(x)) * 4;
          if (f.radiance.rgba32f[i + 3] <= 0.0f) continue;
          ++covered;
          lowest = std::min(lowest, f.radiance.rgba32f[i]);
        }
      }
      EXPECT_GT(covered, 5000);
      EXPECT_GE(lowest, 0.99f) << to_string(space) << "/" << to_string(march);
    }
  }
}

TEST_F(VisibilityTest, OccluderOutsideTheViewShadowsWithTheWorldGrid) {
  // The camera looks down at the floor; a slab hangs between the light and the floor, above the
  // camera's field of view. The frustum grid cannot see it; the world grid can.
  Scene s;
  const int white = add_material(s, "white", {0.8f, 0.8f, 0.8f}, 1.0f);
  add_quad(s, "floor", white, {-3, 0, 3}, {3, 0, 3}, {3, 0, -3}, {-3, 0, -3});
  add_slab(s, white, {0.6f, 0.6f}, 0.2f, 2.5f);  // 1.2 x 1.2, 0.2 thick, at height 2.5
  s.add_rect_light("lamp", {0.0f, 4.0f, 0.0f}, {0, -1, 0}, {0, 0, -1}, {0.6f, 0.6f}, glm::vec3(1.0f), 20.0f);
  const Camera cam = look_at({0.0f, 1.5f, 0.01f}, {0.0f, 0.0f, 0.0f}, 60.0f, {0.0f, 0.0f, -1.0f});
  RenderSettings rs = testing::small_settings(96, 64);
  rs.view = View::visibility;
  rs.voxels = VoxelSpace::frustum;
  const Frame frustum = pipeline().render(s, cam, rs);
  rs.voxels = VoxelSpace::world;
  rs.march = March::dda;
  const Frame world = pipeline().render(s, cam, rs);
  const glm::vec3 centre_frustum = mean_rgb(frustum.radiance, 40, 40, 56, 56);
  const glm::vec3 centre_world = mean_rgb(world.radiance, 40, 40, 56, 56);
  EXPECT_GT(centre_frustum.r, 0.95f) << "the frustum grid misses an occluder it cannot see";
  EXPECT_LT(centre_world.r, 0.2f) << "the world grid holds it";
  // The exact reference agrees with the world grid.
  rs.view = View::visibility;
  const ReferenceImage ref = render_reference(s, cam, rs);
  EXPECT_LT(mean_rgb(ref.visibility, 40, 40, 56, 56).r, 0.2f);
}

// The world grid depends on the geometry alone: it is kept while the geometry and the alpha-masked
// materials' textures are unchanged, and rebuilt (with the shadow where the geometry now is) after
// either changes. The frustum grid follows the camera and is rebuilt every frame.
TEST_F(VisibilityTest, TheWorldGridIsKeptUntilTheGeometryChanges) {
  Scene s;
  const int white = add_material(s, "white", {0.8f, 0.8f, 0.8f}, 1.0f);
  add_quad(s, "floor", white, {-3, 0, 3}, {3, 0, 3}, {3, 0, -3}, {-3, 0, -3});
  // The slab's own material is alpha-masked through a texture that starts opaque.
  Texture mask;
  mask.name = "mask";
  mask.image = Image::make_u8(2, 2);
  std::fill(mask.image.rgba8.begin(), mask.image.rgba8.end(), std::uint8_t(255));
  s.textures.push_back(mask);
  const int cut = add_material(s, "cut", {0.8f, 0.8f, 0.8f}, 1.0f);
  s.materials[std::size_t(cut)].alpha_mask = true;
  s.materials[std::size_t(cut)].base_color_texture = 0;
  // A strip 0.6 wide at height 1 and a lamp at x = -2, height 4: the umbra on the floor spans
  // x in [0.47, 0.87] (similar triangles), right of where the strip hides the floor from above.
  add_slab(s, cut, {0.3f, 0.6f}, 0.2f, 0.8f);
  const std::size_t slab_first = s.vertices.size() - 24;
  s.add_rect_light("lamp", {-2.0f, 4.0f, 0.0f}, {0, -1, 0}, {0, 0, -1}, {0.6f, 0.6f}, glm::vec3(1.0f), 20.0f);
  const Camera cam = look_at({0.0f, 6.0f, 0.01f}, {0.0f, 0.0f, 0.0f}, 60.0f, {0.0f, 0.0f, -1.0f});
  RenderSettings rs = testing::small_settings(96, 64);
  rs.view = View::visibility;
  rs.voxels = VoxelSpace::world;
  rs.march = March::dda;
  std::shared_ptr<GpuScene> gpu = pipeline().upload(s);
  // Visibility on the floor at the umbra's centre (x = 0.67), and at x = 2, where it falls when
  // the strip moves 1 to +x (umbra [1.8, 2.2]; x = 0.67 is then fully lit).
  auto column = [](float x) { return 48 + int(std::lround(x / (6.0f * std::tan(glm::radians(30.0f))) * 48.0f)); };
  const int old_col = column(0.67f), moved_col = column(2.0f);
  auto under = [](const Frame& f, int cx) { return mean_rgb(f.radiance, cx - 1, 46, cx + 2, 51).r; };

  const int b0 = pipeline().voxel_builds();
  const Frame first = pipeline().render(*gpu, s, cam, rs);
  EXPECT_EQ(pipeline().voxel_builds(), b0 + 1);
  const Frame again = pipeline().render(*gpu, s, cam, rs);
  EXPECT_EQ(pipeline().voxel_builds(), b0 + 1) << "unchanged geometry reuses the grid";
  EXPECT_LT(under(first, old_col), 0.3f) << "the strip's umbra";
  EXPECT_GT(under(first, moved_col), 0.7f);
  EXPECT_EQ(again.radiance.rgba32f, first.radiance.rgba32f);

  // Move the strip 1 to +x: the shadow follows.
  for (std::size_t v = slab_first; v < slab_first + 24; ++v) s.vertices[v].position.x += 1.0f;
  s.finalize();
  ++s.geometry_version;
  const Frame moved = pipeline().render(*gpu, s, cam, rs);
  EXPECT_EQ(pipeline().voxel_builds(), b0 + 2);
  EXPECT_GT(under(moved, old_col), 0.7f) << "a kept grid would still shadow the old place";
  EXPECT_LT(under(moved, moved_col), 0.3f);

  // Cut the whole strip away through its mask texture: no shadow at all.
  std::fill(s.textures[0].image.rgba8.begin(), s.textures[0].image.rgba8.end(), std::uint8_t(0));
  ++s.textures[0].version;
  const Frame cut_away = pipeline().render(*gpu, s, cam, rs);
  EXPECT_EQ(pipeline().voxel_builds(), b0 + 3);
  EXPECT_GT(under(cut_away, moved_col), 0.7f);

  // Off, or with the frustum grid, every frame voxelizes.
  pipeline().reuse_world_voxels(false);
  pipeline().render(*gpu, s, cam, rs);
  pipeline().reuse_world_voxels(true);
  EXPECT_EQ(pipeline().voxel_builds(), b0 + 4);
  rs.voxels = VoxelSpace::frustum;
  pipeline().render(*gpu, s, cam, rs);
  pipeline().render(*gpu, s, cam, rs);
  EXPECT_EQ(pipeline().voxel_builds(), b0 + 6);
}

// Refinement splits texels where visibility changes: with it on, more of a shadow's edge is lit
// at fine levels than with it off (the geometry alone has no discontinuity there).
TEST_F(VisibilityTest, ShadowEdgesGetFinerLevels) {
  Scene s;
  const int white = add_material(s, "white", {0.8f, 0.8f, 0.8f}, 1.0f);
  add_quad(s, "floor", white, {-3, 0, 3}, {3, 0, 3}, {3, 0, -3}, {-3, 0, -3});
  // A thin high slab casting a hard-edged shadow onto open floor, away from any geometric edge.
  add_slab(s, white, {0.5f, 0.5f}, 0.05f, 1.0f);
  s.add_rect_light("lamp", {0.0f, 2.5f, 0.0f}, {0, -1, 0}, {0, 0, -1}, {0.3f, 0.3f}, glm::vec3(1.0f), 30.0f);
  const Camera cam = look_at({0.0f, 0.6f, 3.0f}, {0.0f, 0.0f, 0.0f}, 60.0f);
  auto fine_pixels = [&](float threshold) {
    RenderSettings rs = testing::small_settings(128, 64);
    rs.view = View::levels;
    rs.coarsest_texels = 16;  // levels 0..3 at this size, so the visibility level (3) exists
    rs.visibility_threshold = threshold;
    const Frame f = pipeline().render(s, cam, rs);
    // Below the visibility level: its marked texels are lit from the level below it.
    int fine = 0;
    for (int level : decode_levels(f.image)) fine += level >= 0 && level < rs.visibility_level;
    return fine;
  };
  const int off = fine_pixels(0.0f), on = fine_pixels(0.1f);
  EXPECT_GT(on, off + 200) << "fine-level pixels: " << off << " without, " << on << " with visibility refinement";
}

}  // namespace
}  // namespace arealight
