// Temporal reuse on the GL backend (settings.temporal, renderer/passes/temporal.h): which texels
// take the previous frame's lighting, and that every edit its lighting depends on stops it. The
// GL twin of cpu_temporal_test.cpp, on a real GL context.
#include "renderer/passes/temporal.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "gl_fixture.h"
#include "reuse_edits.h"
#include "renderer/scene/demo.h"
#include "renderer/technique/temporal.h"

namespace arealight {
namespace {

using testing::first_camera;

class GlTemporalTest : public testing::GlTest {
 protected:
  void TearDown() override { pipeline().keep_temporal_info(nullptr); }

  // A frame of its own pipeline (so no history), temporal off.
  Frame fresh_frame(const Scene& s, const Camera& cam, RenderSettings rs) {
    rs.temporal = false;
    Pipeline fresh(context());
    return fresh.render(s, cam, rs);
  }
};

RenderSettings temporal_settings() {
  RenderSettings s;
  s.width = s.height = 96;
  s.vpls = 64;
  s.coarsest_texels = 12;  // levels 0 to 3 at 96 pixels, so coarse texels are reprojected too
  s.backend = Backend::gl;
  s.temporal = true;
  return s;
}

// The largest difference between two radiance images, relative to the largest value.
float relative_difference(const Image& a, const Image& b) {
  EXPECT_EQ(a.rgba32f.size(), b.rgba32f.size());
  float diff = 0.0f, peak = 0.0f;
  for (std::size_t i = 0; i < std::min(a.rgba32f.size(), b.rgba32f.size()); ++i) {
    diff = std::max(diff, std::abs(a.rgba32f[i] - b.rgba32f[i]));
    peak = std::max(peak, std::abs(b.rgba32f[i]));
  }
  return peak > 0.0f ? diff / peak : diff;
}

// Reused texels copy their value; the others are gathered as a fresh frame gathers them. Both
// are float sums of the same terms in the same order, so 1e-5 of the peak allows for nothing but
// rounding.
constexpr float kSameFrame = 1e-5f;

TEST_F(GlTemporalTest, AnUnchangedFrameReusesItsLightingAndMatchesAFreshOne) {
  const Scene s = make_demo_scene();
  const Camera cam = first_camera(s);
  RenderSettings rs = temporal_settings();
  std::shared_ptr<GpuScene> gpu = pipeline().upload(s);
  TemporalInfo info;
  pipeline().keep_temporal_info(&info);
  const Frame a = pipeline().render(*gpu, s, cam, rs);
  EXPECT_TRUE(info.ran);
  EXPECT_EQ(info.reused, 0u) << "no previous frame";
  EXPECT_EQ(a.stats.texels_reused, 0u);
  ASSERT_GT(info.marked, 0u);
  const Frame b = pipeline().render(*gpu, s, cam, rs);
  EXPECT_GE(double(info.reused), 0.95 * double(info.marked));
  EXPECT_LE(info.reused, info.marked);
  EXPECT_EQ(b.stats.texels_reused, info.reused);
  EXPECT_DOUBLE_EQ(b.stats.marked_fraction, a.stats.marked_fraction) << "marks, not gathers";
  EXPECT_LE(relative_difference(b.radiance, a.radiance), kSameFrame) << "the same lighting, reused";
  EXPECT_LE(relative_difference(b.radiance, fresh_frame(s, cam, rs).radiance), kSameFrame);
  const auto reproject = std::find_if(b.timings.begin(), b.timings.end(), [](const StageTiming& t) {
    return t.name == stage::reproject;
  });
  EXPECT_NE(reproject, b.timings.end()) << "a reproject stage";
  rs.temporal = false;
  const Frame off = pipeline().render(*gpu, s, cam, rs);
  EXPECT_FALSE(info.ran);
  EXPECT_EQ(off.stats.texels_reused, 0u) << "temporal off";
  // On again: the first frame has no history (the off frame dropped it), the next reuses.
  rs.temporal = true;
  const Frame c = pipeline().render(*gpu, s, cam, rs);
  EXPECT_EQ(c.stats.texels_reused, 0u);
  const Frame d = pipeline().render(*gpu, s, cam, rs);
  EXPECT_GE(double(d.stats.texels_reused), 0.95 * double(info.marked));
  EXPECT_LE(relative_difference(c.radiance, a.radiance), kSameFrame);
  EXPECT_LE(relative_difference(d.radiance, a.radiance), kSameFrame);
}

// The camera turns and moves between two frames. Every texel of the second frame whose surface
// the first frame saw at another depth or normal (or did not see: off its image, disoccluded) is
// gathered afresh; every reused texel meets the whole rule (renderer/technique/temporal.h), which
// the test recomputes from the two frames' G-buffer levels, read back.
TEST_F(GlTemporalTest, ReprojectionNeverReusesATexelWhoseDepthOrNormalChanged) {
  const Scene s = make_demo_scene();
  const Camera cam_a = first_camera(s);
  Camera cam_b = cam_a;
  const glm::vec3 offset = cam_a.eye - cam_a.target;
  const float turn = glm::radians(1.0f);
  cam_b.eye =
      cam_a.target + glm::vec3(std::cos(turn) * offset.x + std::sin(turn) * offset.z, offset.y,
                               -std::sin(turn) * offset.x + std::cos(turn) * offset.z);
  cam_b.eye += 0.01f * glm::length(offset) * glm::vec3(0.0f, 1.0f, 0.0f);
  const RenderSettings rs = temporal_settings();
  std::shared_ptr<GpuScene> gpu = pipeline().upload(s);
  TemporalInfo a, b;
  pipeline().keep_temporal_info(&a);
  pipeline().render(*gpu, s, cam_a, rs);
  pipeline().keep_temporal_info(&b);
  pipeline().render(*gpu, s, cam_b, rs);
  ASSERT_EQ(a.levels.size(), b.levels.size());
  ASSERT_GE(b.levels.size(), 3u);
  EXPECT_EQ(a.reused, 0u) << "frame a has no history: its every value was gathered where it lies";
  const float aspect = float(rs.width) / float(rs.height);
  const CameraMatrices ma = camera_matrices(cam_a, s.bounds, aspect);
  const CameraMatrices mb = camera_matrices(cam_b, s.bounds, aspect);
  const float pixel_per_depth = 2.0f / (mb.proj[1][1] * float(rs.height));
  std::uint64_t changed = 0, reused = 0, marked = 0;
  for (std::size_t L = 0; L < b.levels.size(); ++L) {
    const TemporalInfo::Level& lb = b.levels[L];
    const TemporalInfo::Level& la = a.levels[L];
    for (int y = 0; y < lb.h; ++y) {
      for (int x = 0; x < lb.w; ++x) {
        const std::size_t i = std::size_t(y) * std::size_t(lb.w) + std::size_t(x);
        if (lb.state[i] == TemporalInfo::kNotMarked || lb.position[i].w <= 0.0f) continue;
        ++marked;
        const bool was_reused = lb.state[i] == TemporalInfo::kReused;
        reused += was_reused;
        const glm::vec3 p(lb.position[i]);
        const glm::vec4 clip = ma.view_proj * glm::vec4(p, 1.0f);
        const float sx = (clip.x / clip.w * 0.5f + 0.5f) * float(rs.width);
        const float sy = (clip.y / clip.w * 0.5f + 0.5f) * float(rs.height);
        // A point within rounding of a texel's edge may project to either side on the GPU.
        const auto near_edge = [&](float v) {
          const float f = v / float(1 << L) - std::floor(v / float(1 << L));
          return f < 1e-3f || f > 1.0f - 1e-3f;
        };
        if (near_edge(sx) || near_edge(sy)) continue;
        bool same = clip.w > 0.0f && sx >= 0.0f && sy >= 0.0f && sx < float(rs.width) &&
                    sy < float(rs.height);
        std::size_t j = 0;
        if (same) {
          const int qx = std::min(int(sx) >> L, la.w - 1), qy = std::min(int(sy) >> L, la.h - 1);
          j = std::size_t(qy) * std::size_t(la.w) + std::size_t(qx);
          const float depth = -(ma.view * glm::vec4(p, 1.0f)).z, seen = la.position[j].w;
          const float turn_cos = glm::dot(glm::normalize(glm::vec3(lb.normal[i])),
                                          glm::normalize(glm::vec3(la.normal[j])));
          same = seen > 0.0f && std::abs(depth - seen) <= kTemporalDepth * seen &&
                 1.0f - turn_cos <= kTemporalNormal;
        }
        if (!same) {
          ++changed;
          EXPECT_EQ(lb.state[i], TemporalInfo::kGathered)
              << "level " << L << " texel " << x << "," << y;
          continue;
        }
        if (!was_reused) continue;
        // The rest of the rule: the value was gathered at la's texel (frame a reused nothing),
        // within a texel's footprint of p and from nearly the same direction to the eye; and it was
        // lit.
        EXPECT_NE(la.state[j], TemporalInfo::kNotMarked)
            << "level " << L << " texel " << x << "," << y;
        const glm::vec3 origin(la.position[j]);
        EXPECT_LE(glm::length(p - origin),
                  kTemporalReach * pixel_per_depth * lb.position[i].w * float(1 << L) * 1.001f)
            << "level " << L << " texel " << x << "," << y;
        EXPECT_GE(glm::dot(glm::normalize(mb.eye - p), glm::normalize(ma.eye - origin)),
                  kTemporalView - 1e-5f)
            << "level " << L << " texel " << x << "," << y;
      }
    }
  }
  EXPECT_EQ(reused, b.reused);
  EXPECT_GT(changed, 20u) << "the move must change some texels' surfaces for the test to bite";
  EXPECT_GT(reused, marked / 4) << "most surfaces stay in view";
}

// Each edit the lighting depends on: the frame after it reuses nothing and matches a fresh frame;
// the frame after that reuses again. Exposure alone does not stop reuse.
TEST_F(GlTemporalTest, LightTextureMaterialAndGeometryEditsDisableReuseForThatFrame) {
  Scene s = make_demo_scene();
  const Camera cam = first_camera(s);
  RenderSettings rs = temporal_settings();
  std::shared_ptr<GpuScene> gpu = pipeline().upload(s);
  auto reused = [&] { return pipeline().render(*gpu, s, cam, rs).stats.texels_reused; };
  reused();
  EXPECT_GT(reused(), 0u);
  auto check_edit = [&](const char* what) {
    SCOPED_TRACE(what);
    const Frame edited = pipeline().render(*gpu, s, cam, rs);
    EXPECT_EQ(edited.stats.texels_reused, 0u);
    EXPECT_LE(relative_difference(edited.radiance, fresh_frame(s, cam, rs).radiance), kSameFrame);
    EXPECT_GT(reused(), 0u) << "nothing changed since the edit";
  };
  testing::for_each_reuse_breaking_edit(s, rs, check_edit);
  EXPECT_GT(reused(), 0u) << "exposure is applied after the lighting";
}

// Along a short orbit, the two backends reuse about the same share of the marked texels: their
// G-buffers and marks differ in detail (rasterised and mip-mapped against ray-traced levels), so
// the shares are held within 0.15 of each other, both well above nothing.
TEST_F(GlTemporalTest, GlAndCpuReuseAboutTheSameShareAlongAShortPath) {
  const Scene s = make_demo_scene();
  const Camera start = first_camera(s);
  std::shared_ptr<GpuScene> gpu = pipeline().upload(s);
  double share[2] = {0.0, 0.0};
  for (int b = 0; b < 2; ++b) {
    RenderSettings rs = temporal_settings();
    rs.backend = b == 0 ? Backend::gl : Backend::cpu;
    double reused = 0.0, marked = 0.0;
    for (int i = 0; i < 5; ++i) {
      Camera cam = start;
      const glm::vec3 d = start.eye - start.target;
      const float a = glm::radians(0.25f * float(i));
      cam.eye = start.target + glm::vec3(std::cos(a) * d.x + std::sin(a) * d.z, d.y,
                                         -std::sin(a) * d.x + std::cos(a) * d.z);
      const Frame f = pipeline().render(*gpu, s, cam, rs);
      if (i == 0) continue;  // the first frame may find an earlier test's history
      reused += double(f.stats.texels_reused);
      marked += f.stats.marked_fraction * double(rs.width) * double(rs.height);
    }
    ASSERT_GT(marked, 0.0);
    share[b] = reused / marked;
  }
  EXPECT_GT(share[0], 0.3) << "gl";
  EXPECT_GT(share[1], 0.3) << "cpu";
  EXPECT_NEAR(share[0], share[1], 0.15) << "gl " << share[0] << ", cpu " << share[1];
}

}  // namespace
}  // namespace arealight
