// Interleaved sampling in the CPU backend's gather (RenderSettings::interleave,
// renderer/cpu/interleave.h): each texel of a k x k block gathers one VPL subset, weighted k^2, and
// a geometry-aware filter joins the block's subsets. Held to the plain gather on the same frames.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <limits>

#include "gl/gl_fixture.h"
#include "renderer/cpu/cpu_pipeline.h"
#include "renderer/cpu/interleave.h"
#include "renderer/image/image.h"
#include "renderer/scene/build.h"
#include "renderer/scene/demo.h"
#include "renderer/technique/light_sampling.h"

namespace arealight {
namespace {

using testing::cornell_box;
using testing::first_camera;

// PSNR of linear radiance over the pixels that show no emitter (emission is added after the
// gather, the same in both).
double psnr_unlit_emitters(const Image& test, const Image& ref, const Image& emission) {
  return testing::psnr_away_from_emitters(test, ref, emission, 0);
}

// Largest relative difference of the radiance's luminance over pixels that are lit in `ref`.
double max_relative_difference(const Image& test, const Image& ref) {
  double worst = 0.0;
  for (int y = 0; y < ref.height; ++y) {
    for (int x = 0; x < ref.width; ++x) {
      const glm::vec3 a = testing::pixel(test, x, y), b = testing::pixel(ref, x, y);
      const double lb = double(b.r + b.g + b.b);
      if (lb <= 1e-6) continue;
      worst = std::max(worst, std::abs(double(a.r + a.g + a.b) - lb) / lb);
    }
  }
  return worst;
}

RenderSettings cpu_settings(int size, int vpls) {
  RenderSettings rs = testing::small_settings(size, vpls);
  rs.backend = Backend::cpu;
  return rs;
}

TEST(CpuBackendInterleave, SubsetsPartitionEachLightAndCoverIt) {
  // The demo's light, 256 VPLs in 4 x 4 visibility blocks of its 16 x 16 grid: every area VPL is
  // in one subset, a cluster's VPLs in the same one, and each subset holds VPLs from every
  // quarter of the grid (a lattice over the whole light, not a stripe or a corner).
  const Scene s = make_demo_scene();
  const LightSampling ls = place_vpls(s, 256, 32);
  ASSERT_EQ(ls.ranges.size(), 1u);
  const LightSampling::Range& r = ls.ranges[0];
  ASSERT_EQ(r.grid_x, 16);
  for (const int k : {2, 4}) {
    SCOPED_TRACE(k);
    const std::vector<int> sub = cpu::interleave_subsets(ls, k);
    std::vector<int> count(std::size_t(k * k), 0);
    std::vector<std::array<bool, 4>> quarters(std::size_t(k * k), {false, false, false, false});
    int cluster_subset = -1;
    for (int j = 0; j < r.grid_y; ++j) {
      for (int i = 0; i < r.grid_x; ++i) {
        const std::uint32_t v = r.first + r.cell_index[std::size_t(j * r.grid_x + i)];
        ASSERT_GE(sub[v], 0);
        ASSERT_LT(sub[v], k * k);
        ++count[std::size_t(sub[v])];
        quarters[std::size_t(sub[v])][std::size_t((i >= 8 ? 1 : 0) + (j >= 8 ? 2 : 0))] = true;
      }
    }
    for (std::uint32_t v = r.first; v < r.first + r.count; ++v) {
      if (cluster_size(ls.vpls[v]) > 0) cluster_subset = sub[v];
      EXPECT_EQ(sub[v], cluster_subset) << "VPL " << v << " left its cluster's subset";
    }
    for (int q = 0; q < k * k; ++q) {
      EXPECT_EQ(count[std::size_t(q)], 256 / (k * k)) << "subset " << q;
      if (k != 2) continue;
      for (bool seen : quarters[std::size_t(q)]) EXPECT_TRUE(seen) << "subset " << q;
    }
    // Weighted k^2, the subsets together hold the light's radiance k^2 times: each VPL once.
    glm::vec3 total(0.0f), weighted(0.0f);
    for (const VplRecord& v : ls.vpls) total += glm::vec3(v.radiance);
    for (int q = 0; q < k * k; ++q)
      for (const VplRecord& v : cpu::subset_vpls(ls.vpls, sub, q, float(k * k)))
        weighted += glm::vec3(v.radiance);
    EXPECT_NEAR(weighted.g / float(k * k), total.g, 1e-3f * total.g);
  }
}

TEST(CpuBackendInterleave, StaysWithinTheStatedErrorOfThePlainGather) {
  // Demo and Cornell box at 128^2, 256 VPLs, shadows: interleaving over 2 x 2 and 4 x 4 blocks
  // against every texel gathering every VPL, on the same frame. Bound: 39 dB for 2 x 2, 35 for
  // 4 x 4 over the surfaces (measured: Cornell box 43.8 and 40.9, demo 40.9 and 37.1). And
  // against per-VPL visibility (a shadow ray per VPL, no clusters), the same bounds (measured:
  // 43.8 and 40.9, 40.7 and 37.2; the clustered gather alone is 62.1 and 49.6 dB from it).
  for (const bool cornell : {true, false}) {
    SCOPED_TRACE(cornell ? "cornell box" : "demo");
    const Scene s = cornell ? cornell_box() : make_demo_scene();
    const Camera cam = first_camera(s);
    RenderSettings rs = cpu_settings(128, 256);
    rs.view = View::emission;
    const Image emission = render_cpu(s, cam, rs).image;
    rs.view = View::final;
    const Frame plain = render_cpu(s, cam, rs);
    rs.visibility_samples = 0;
    const Frame per_vpl = render_cpu(s, cam, rs);
    rs.visibility_samples = RenderSettings{}.visibility_samples;
    const double clustered = psnr_unlit_emitters(plain.radiance, per_vpl.radiance, emission);
    for (const int k : {2, 4}) {
      SCOPED_TRACE(k);
      rs.interleave = k;
      CpuFrameInfo info;
      const Frame f = render_cpu(s, cam, rs, nullptr, 0, &info);
      EXPECT_GT(info.interleaved, info.gathered / 4) << "interleaving was used";
      const double db = psnr_unlit_emitters(f.radiance, plain.radiance, emission);
      const double db_per_vpl = psnr_unlit_emitters(f.radiance, per_vpl.radiance, emission);
      EXPECT_GE(db, k == 2 ? 39.0 : 35.0);
      EXPECT_GE(db_per_vpl, k == 2 ? 39.0 : 35.0);
      std::printf(
          "interleave %d %s: %.2f dB (per-VPL visibility: %.2f, clustered alone %.2f), "
          "%llu of %llu texels, %llu regathered\n",
          k, cornell ? "cornell" : "demo", db, db_per_vpl, clustered,
          (unsigned long long)info.interleaved, (unsigned long long)info.gathered,
          (unsigned long long)info.regathered);
    }
  }
}

// A floor 6 x 6 under a square light 8 wide facing down at height 4.5, nearly uniform over the
// view (within 6%); with `step`, a shelf at height 3 over x < 0, 1.5 from the light, which gets
// 1.8 times the floor's irradiance. The shelf has no side faces: in the image the two meet at a
// depth discontinuity only.
Scene lit_floor(bool step) {
  Scene s;
  const int white = add_material(s, "white", {0.8f, 0.8f, 0.8f}, 1.0f);
  add_quad(s, "floor", white, {-3, 0, 3}, {3, 0, 3}, {3, 0, -3}, {-3, 0, -3});
  if (step) add_quad(s, "shelf", white, {-3, 3, 3}, {0, 3, 3}, {0, 3, -3}, {-3, 3, -3});
  s.add_rect_light("lamp", {0.0f, 4.5f, 0.0f}, {0, -1, 0}, {0, 0, -1}, {8.0f, 8.0f},
                   glm::vec3(1.0f), 1.0f);
  s.finalize();
  return s;
}

// Looking straight down from under the light, from (x, 4.2, 0).
Camera from_under_the_light(float x) {
  return testing::look_at({x, 4.2f, 0.01f}, {x, 0.0f, 0.0f}, 50.0f, {0.0f, 0.0f, -1.0f});
}

// Frames of `rs` interleaved 2x2 and 4x4 against the plain gather: every texel interleaved, each
// pixel within `bound2` / `bound4` (relative); with `none_regathered`, no subset gathered again.
void expect_interleaving_within(const Scene& s, const Camera& cam, RenderSettings rs, const char* what,
                                double bound2, double bound4, bool none_regathered) {
  const Frame plain = render_cpu(s, cam, rs);
  for (const int k : {2, 4}) {
    SCOPED_TRACE(k);
    rs.interleave = k;
    CpuFrameInfo info;
    const Frame f = render_cpu(s, cam, rs, nullptr, 0, &info);
    EXPECT_EQ(info.interleaved, info.gathered);
    if (none_regathered) {
      EXPECT_EQ(info.regathered, 0u) << "the texels are all joinable";
    }
    const double worst = max_relative_difference(f.radiance, plain.radiance);
    std::printf("%s, interleave %d: at most %.4f off\n", what, k, worst);
    EXPECT_LT(worst, k == 2 ? bound2 : bound4);
  }
}

TEST(CpuBackendInterleave, AFlatUniformlyLitFloorMatchesThePlainGather) {
  // Without shadows, each subset is a lattice over the light, so on a plane the joined subsets'
  // sum is the plain sum at points a texel or two apart: within 1% everywhere with k = 2, 2.5%
  // with 4 (measured 0.65% and 1.95%, at the image's border, where the nearest texels with a
  // subset lie inside it).
  const Scene s = lit_floor(false);
  const Camera cam = from_under_the_light(0.0f);
  RenderSettings rs = cpu_settings(128, 256);
  rs.visibility = Visibility::none;
  expect_interleaving_within(s, cam, rs, "plane", 0.01, 0.025, true);
}

TEST(CpuBackendInterleave, TheFilterDoesNotBlendAcrossADepthDiscontinuity) {
  // Full resolution, so every pixel is gathered (level 0) and blocks straddle the shelf's edge.
  // Every pixel stays within 1% (k = 2) or 2% (k = 4) of the plain gather, those beside the edge
  // too (measured 0.46% and 1.4%); a box filter mixes the two sides' subsets there (measured:
  // 51% and 29% off).
  // The shelf's edge falls between image columns 36 and 37: inside a block for k = 2 and 4.
  const Scene s = lit_floor(true);
  const Camera cam = from_under_the_light(0.123f);
  RenderSettings rs = cpu_settings(96, 256);
  rs.mode = RenderMode::full;
  rs.visibility = Visibility::none;
  expect_interleaving_within(s, cam, rs, "edge", 0.01, 0.02, false);
}

}  // namespace
}  // namespace arealight
