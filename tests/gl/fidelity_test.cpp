// Right by default: shadows that no march steps over (open boxes, zero-thickness walls), light that
// converges as VPLs are added, an image that does not change with the scene's scale, a
// refinement subset that spans the light, and anti-aliased edges. Each runs with the default
// settings and with the other grid and per-VPL visibility.
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "gl/gl_fixture.h"
#include "renderer/image/image.h"
#include "renderer/passes/gbuffer.h"
#include "renderer/technique/light_sampling.h"
#include "renderer/scene/demo.h"

namespace arealight {
namespace {

using testing::GlTest;
using testing::look_at;
using testing::mean_rgb;

class FidelityTest : public GlTest {};

// The default settings, and the variants every shadow test also runs under.
struct Variant {
  const char* name;
  void (*apply)(RenderSettings&);
};
const Variant kVariants[] = {
    {"default", [](RenderSettings&) {}},
    {"frustum grid", [](RenderSettings& s) { s.voxels = VoxelSpace::frustum; }},
    {"per-VPL visibility", [](RenderSettings& s) { s.visibility_samples = 0; }},
};

// An open box: four walls and a lid, single quads (zero thickness), no bottom, as the Cornell box's
// boxes are. Spans x, z in [-h, h], y in [0, height].
void add_open_box(Scene& s, int material, float h, float height) {
  add_quad(s, "lid", material, {-h, height, h}, {h, height, h}, {h, height, -h}, {-h, height, -h});
  add_quad(s, "front", material, {-h, 0, h}, {h, 0, h}, {h, height, h}, {-h, height, h});
  add_quad(s, "back", material, {h, 0, -h}, {-h, 0, -h}, {-h, height, -h}, {h, height, -h});
  add_quad(s, "left", material, {-h, 0, -h}, {-h, 0, h}, {-h, height, h}, {-h, height, -h});
  add_quad(s, "right", material, {h, 0, h}, {h, 0, -h}, {h, height, -h}, {h, height, h});
}

// Mean linear irradiance over a 5x5 block around the pixel where world point p projects.
float irradiance_at(const Frame& f, const Camera& cam, const Scene& s, glm::vec3 p) {
  const CameraMatrices m = camera_matrices(cam, s.bounds, float(f.radiance.width) / float(f.radiance.height));
  const glm::vec4 c = m.view_proj * glm::vec4(p, 1.0f);
  const int x = int((c.x / c.w * 0.5f + 0.5f) * float(f.radiance.width));
  const int y = int((0.5f - 0.5f * c.y / c.w) * float(f.radiance.height));
  const glm::vec3 e = mean_rgb(f.radiance, x - 2, y - 2, x + 3, y + 3);
  return (e.r + e.g + e.b) / 3.0f;
}

// The share of its unoccluded irradiance that `receiver` gets under `r` (96x96, irradiance view).
float lit_share(Pipeline& p, const Scene& s, const Camera& cam, glm::vec3 receiver, RenderSettings r) {
  r.view = View::irradiance;
  RenderSettings open = r;
  open.visibility = Visibility::none;
  const float unoccluded = irradiance_at(p.render(s, cam, open), cam, s, receiver);
  EXPECT_GT(unoccluded, 0.0f);
  return irradiance_at(p.render(s, cam, r), cam, s, receiver) / std::max(unoccluded, 1e-12f);
}

TEST_F(FidelityTest, AnOpenBoxCastsItsUmbraAtEveryVoxelResolution) {
  // Light 1.2 wide (x in [-1.8, -0.6]) at height 2 beside an open box 0.6 wide and 0.8 tall: the
  // floor at x = 0.6 is in the umbra (as in the visibility test's closed box).
  Scene s;
  const int white = add_material(s, "white", {0.8f, 0.8f, 0.8f}, 1.0f);
  add_quad(s, "floor", white, {-3, 0, 3}, {3, 0, 3}, {3, 0, -3}, {-3, 0, -3});
  add_open_box(s, white, 0.3f, 0.8f);
  s.add_rect_light("lamp", {-1.2f, 2.0f, 0.0f}, {0, -1, 0}, {0, 0, -1}, {1.2f, 0.8f}, glm::vec3(1.0f), 6.0f);
  s.finalize();
  const Camera cam = look_at({0.6f, 3.0f, 0.01f}, {0.6f, 0.0f, 0.0f}, 50.0f, {0.0f, 0.0f, -1.0f});
  const glm::vec3 receiver{0.6f, 0.0f, 0.0f};
  for (const Variant& v : kVariants) {
    for (int res : {64, 128, 256}) {
      RenderSettings r = testing::small_settings(96, 256);
      v.apply(r);
      r.voxel_res = res;
      EXPECT_LT(lit_share(pipeline(), s, cam, receiver, r), 0.1f) << v.name << ", voxel_res " << res;
    }
  }
}

TEST_F(FidelityTest, AZeroThicknessWallBlocksTheLightBehindIt) {
  // A single quad at x = 0, 1.5 tall, between a light facing it (x = -1, y = 1) and the floor at
  // x = 0.6: every ray from the light to that point crosses x = 0 below y = 0.6.
  Scene s;
  const int white = add_material(s, "white", {0.8f, 0.8f, 0.8f}, 1.0f);
  add_quad(s, "floor", white, {-3, 0, 3}, {3, 0, 3}, {3, 0, -3}, {-3, 0, -3});
  add_quad(s, "wall", white, {0, 0, 2}, {0, 0, -2}, {0, 1.5f, -2}, {0, 1.5f, 2});
  s.add_rect_light("panel", {-1.0f, 1.0f, 0.0f}, {1, 0, 0}, {0, 1, 0}, {0.4f, 0.4f}, glm::vec3(1.0f), 20.0f);
  s.finalize();
  const Camera cam = look_at({1.2f, 3.0f, 0.01f}, {0.6f, 0.0f, 0.0f}, 50.0f, {0.0f, 0.0f, -1.0f});
  const glm::vec3 receiver{0.6f, 0.0f, 0.0f};
  for (const Variant& v : kVariants) {
    RenderSettings r = testing::small_settings(96, 256);
    v.apply(r);
    EXPECT_LT(lit_share(pipeline(), s, cam, receiver, r), 0.05f) << v.name;
  }
}

TEST_F(FidelityTest, AWallInTheGridsLastVoxelsBlocksAtEveryVoxelResolution) {
  // The world grid's occupancy pyramid halves each level rounding down, so at a voxel_res that is
  // not a power of two its coarse levels do not reach the grid's last voxels (at 100: level 3's 12
  // cells of 8 end at voxel 96). A shadow ray along that band, from a receiver at z = 0.5 to a
  // narrow light at z = 9, both at x = 9.9 on a floor x in [0, 10], crosses a wall at z = 5 over
  // x in [9.75, 10]: the march must find it from any level.
  const Scene s = testing::wall_in_the_last_voxels();
  const Camera cam = look_at({9.6f, 0.5f, 3.0f}, {9.9f, 0.5f, 0.5f}, 30.0f);
  const glm::vec3 receiver{9.9f, 0.5f, 0.5f};
  // Before the march took cells past a level's end as occupied, the receiver was fully lit (1.0)
  // at 50, 100 and 200. While the march asked textureSize for a level's end, 8-17% still came
  // through at 100, 104 and 200, with either pyramid: llvmpipe answers textureSize with one lod
  // for a whole batch of invocations (shaders/voxel.glsl). The pyramid by bricks serves every
  // resolution here, partial last bricks (100, 104, 200) included.
  for (int res : {48, 50, 96, 100, 104, 128, 192, 200}) {
    RenderSettings r = testing::small_settings(96, 64);
    r.voxel_res = res;
    EXPECT_LT(lit_share(pipeline(), s, cam, receiver, r), 0.05f) << "voxel_res " << res;
  }
}

TEST_F(FidelityTest, IrradianceConvergesAsVplsAreAdded) {
  // The demo room: at 16 points over its surfaces, 256, 1024 and 4096 VPLs agree within 2%. (A
  // march over llvmpipe's loop limit used to darken the image as VPLs were added.) Both grids; with
  // visibility_samples 0 each VPL is tested on its own, so the shadows' sampling itself changes
  // with the count (a few percent in penumbrae on the voxels' steps): not asserted here.
  const Scene s = make_demo_scene();
  const Camera& cam = s.cameras[0];
  for (const Variant& v : {kVariants[0], kVariants[1]}) {
    std::vector<Frame> frames;
    for (int vpls : {256, 1024, 4096}) {
      RenderSettings r = testing::small_settings(64, vpls);
      v.apply(r);
      r.view = View::irradiance;
      frames.push_back(pipeline().render(s, cam, r));
    }
    int points = 0;
    for (int j = 0; j < 4; ++j) {
      for (int i = 0; i < 4; ++i) {
        const int x = 8 + 16 * i, y = 8 + 16 * j;
        const glm::vec3 e0 = mean_rgb(frames[0].radiance, x - 2, y - 2, x + 3, y + 3);
        const float base = e0.r + e0.g + e0.b;
        if (base <= 1e-4f) continue;  // background
        ++points;
        for (std::size_t k = 1; k < frames.size(); ++k) {
          const glm::vec3 e = mean_rgb(frames[k].radiance, x - 2, y - 2, x + 3, y + 3);
          EXPECT_NEAR((e.r + e.g + e.b) / base, 1.0f, 0.02f)
              << v.name << " at (" << x << ", " << y << "), " << frames[k].stats.vpl_count << " VPLs";
        }
      }
    }
    EXPECT_GE(points, 12) << "points on surfaces";
  }
}

// The scene with every vertex, light and camera scaled by k about the origin.
Scene scaled(const Scene& in, float k) {
  Scene s = in;
  for (Vertex& v : s.vertices) v.position *= k;
  for (Camera& c : s.cameras) {
    c.eye *= k;
    c.target *= k;
  }
  s.finalize();
  return s;
}

TEST_F(FidelityTest, TheImageDoesNotDependOnTheScenesScale) {
  const Scene base = make_demo_scene();
  for (const Variant& v : kVariants) {
    RenderSettings r = testing::small_settings(96, 256);
    v.apply(r);
    const Frame one = pipeline().render(base, base.cameras[0], r);
    for (float k : {10.0f, 0.1f}) {
      const Scene s = scaled(base, k);
      const Frame f = pipeline().render(s, s.cameras[0], r);
      EXPECT_GE(psnr_rgb(f.radiance, one.radiance, std::max(max_rgb(one.radiance), 1e-6)), 35.0)
          << v.name << ", scaled by " << k;
    }
  }
}

TEST_F(FidelityTest, TheRefinementSubsetSpansTheLightInBothAxes) {
  Scene s;
  const int white = add_material(s, "white", {0.8f, 0.8f, 0.8f}, 1.0f);
  add_quad(s, "floor", white, {-3, 0, 3}, {3, 0, 3}, {3, 0, -3}, {-3, 0, -3});
  // 2 wide along x, 1 deep along z.
  s.add_rect_light("panel", {0.0f, 2.0f, 0.0f}, {0, -1, 0}, {0, 0, -1}, {2.0f, 1.0f}, glm::vec3(1.0f), 5.0f);
  s.finalize();
  const LightSampling sampling = place_vpls(s, 1024);
  ASSERT_EQ(sampling.vpls.size(), 1024u);
  const std::vector<int> subset = refinement_subset(sampling);
  ASSERT_GE(subset.size(), 24u);
  ASSERT_LE(subset.size(), 32u);
  std::set<int> distinct(subset.begin(), subset.end());
  EXPECT_EQ(distinct.size(), subset.size()) << "no VPL twice";
  float xmin = 1e9f, xmax = -1e9f, zmin = 1e9f, zmax = -1e9f;
  std::set<int> columns, rows;
  for (int i : subset) {
    const glm::vec3 p = glm::vec3(sampling.vpls[std::size_t(i)].position_area);
    xmin = std::min(xmin, p.x);
    xmax = std::max(xmax, p.x);
    zmin = std::min(zmin, p.z);
    zmax = std::max(zmax, p.z);
    columns.insert(int(std::floor((p.x + 1.0f) * 8.0f)));
    rows.insert(int(std::floor((p.z + 0.5f) * 8.0f)));
  }
  // Spread over at least three quarters of the light each way, in several rows and columns.
  EXPECT_GE(xmax - xmin, 1.5f);
  EXPECT_GE(zmax - zmin, 0.6f);
  EXPECT_GE(columns.size(), 6u);
  EXPECT_GE(rows.size(), 3u);
}

TEST_F(FidelityTest, AntiAliasingGivesEdgePixelsIntermediateValues) {
  // A bright emitter's slanted edge against the black background: with one sample a pixel is
  // either on it or not; with several, pixels along the edge blend both.
  Scene s;
  const int white = add_material(s, "white", {0.8f, 0.8f, 0.8f}, 1.0f);
  add_quad(s, "floor", white, {-3, -1, 3}, {3, -1, 3}, {3, -1, -3}, {-3, -1, -3});
  s.add_rect_light("panel", {0.0f, 0.0f, 0.0f}, {0, 0, 1}, glm::normalize(glm::vec3(0.3f, 1.0f, 0.0f)),
                   {1.0f, 1.0f}, glm::vec3(1.0f), 1.0f);
  s.finalize();
  const Camera cam = look_at({0.0f, 0.0f, 3.0f}, {0.0f, 0.0f, 0.0f}, 40.0f);
  auto intermediate = [&](int samples, Backend backend) {
    RenderSettings r = testing::small_settings(64, 16);
    r.samples = samples;
    r.backend = backend;
    const Frame f = pipeline().render(s, cam, r);
    int n = 0;
    for (int y = 0; y < 64; ++y) {
      for (int x = 0; x < 64; ++x) {
        const float e = testing::pixel(f.radiance, x, y).g;
        if (e > 0.15f && e < 0.85f) ++n;
      }
    }
    return n;
  };
  for (const Backend b : {Backend::gl, Backend::cpu}) {
    SCOPED_TRACE(to_string(b));
    EXPECT_EQ(intermediate(1, b), 0);
    EXPECT_GE(intermediate(8, b), 40);  // the four edges are about 4 x 30 pixels long
  }
}

TEST_F(FidelityTest, ThePixelFilterIsABlackmanHarrisWindowThreePixelsWide) {
  // An emitter's vertical edge lies exactly on the boundary between pixel columns 31 and 32 (the
  // image spans x in [-1, 1] at the emitter's depth). A box filter one pixel wide would leave
  // column 31 black; the 3 px Blackman-Harris window gives it the window's share past half a
  // pixel (11.9%), nothing 1.5 px or more from the edge, and the interior its full value.
  Scene s;
  s.add_rect_light("panel", {1.0f, 0.0f, 0.0f}, {0, 0, 1}, {0, 1, 0}, {2.0f, 4.0f}, glm::vec3(1.0f), 1.0f);
  s.finalize();
  const Camera cam = look_at({0.0f, 0.0f, 3.0f}, {0.0f, 0.0f, 0.0f}, 2.0f * glm::degrees(std::atan(1.0f / 3.0f)));
  auto column = [&](const Frame& f, int x) {
    double sum = 0.0;
    for (int y = 8; y < 56; ++y) sum += testing::pixel(f.radiance, x, y).g;
    return sum / 48.0;
  };
  // Both backends sample the same filter.
  for (const Backend b : {Backend::gl, Backend::cpu}) {
    SCOPED_TRACE(to_string(b));
    RenderSettings r = testing::small_settings(64, 16);
    r.backend = b;
    const Frame one = pipeline().render(s, cam, r);
    const double e = column(one, 48);
    ASSERT_GT(e, 0.0);
    EXPECT_LT(column(one, 31), 0.01 * e);
    EXPECT_GT(column(one, 32), 0.99 * e);
    r.samples = 16;
    const Frame aa = pipeline().render(s, cam, r);
    EXPECT_NEAR(column(aa, 48), e, 0.01 * e) << "the filter's weights sum to one";
    EXPECT_GT(column(aa, 31), 0.06 * e);
    EXPECT_LT(column(aa, 31), 0.2 * e);
    EXPECT_GT(column(aa, 32), 0.8 * e);
    EXPECT_LT(column(aa, 32), 0.94 * e);
    EXPECT_LT(column(aa, 29), 0.01 * e) << "column 29's centre is 2.5 px from the edge";
  }
}

}  // namespace
}  // namespace arealight
