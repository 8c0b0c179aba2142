// Temporal reuse on the CPU backend (settings.temporal): which texels take the previous frame's
// lighting, and that every edit its lighting depends on stops it.
#include <gtest/gtest.h>

#include <cmath>
#include <thread>

#include "gl/reuse_edits.h"
#include "renderer/cpu/cpu_pipeline.h"
#include "renderer/passes/gbuffer.h"
#include "renderer/reference/raycast.h"
#include "renderer/scene/demo.h"

namespace arealight {
namespace {

RenderSettings temporal_settings() {
  RenderSettings s;
  s.width = s.height = 96;
  s.vpls = 64;
  s.coarsest_texels = 12;  // levels 0 to 3 at 96 pixels, so coarse texels are reprojected too
  s.backend = Backend::cpu;
  s.temporal = true;
  return s;
}

Camera first_camera(const Scene& s) { return s.cameras.empty() ? frame_bounds(s.bounds) : s.cameras[0]; }

std::uint64_t total(const std::vector<std::uint64_t>& v) {
  std::uint64_t n = 0;
  for (std::uint64_t x : v) n += x;
  return n;
}

// A frame on a thread of its own (its own workspace, so no history) from a copy of its own.
Frame fresh_frame(const Scene& s, const Camera& cam, RenderSettings rs) {
  rs.temporal = false;
  Frame f;
  std::thread([&] { f = render_cpu(s, cam, rs); }).join();
  return f;
}

TEST(CpuTemporal, AnUnchangedFrameReusesItsLightingAndMatchesAFreshOne) {
  const Scene s = make_demo_scene();
  const Camera cam = first_camera(s);
  RenderSettings rs = temporal_settings();
  std::shared_ptr<RayScene> cache;
  CpuFrameInfo first, second, off;
  const Frame a = render_cpu(s, cam, rs, &cache, 0, &first);
  EXPECT_EQ(first.reused, 0u) << "no previous frame";
  EXPECT_EQ(a.stats.texels_reused, 0u);
  const Frame b = render_cpu(s, cam, rs, &cache, 0, &second);
  EXPECT_GE(double(second.reused), 0.95 * double(total(second.marked)));
  EXPECT_EQ(b.stats.texels_reused, second.reused);
  EXPECT_LE(second.gathered + second.reused, total(second.marked));
  EXPECT_EQ(b.radiance.rgba32f, a.radiance.rgba32f) << "the same lighting, reused";
  EXPECT_EQ(b.radiance.rgba32f, fresh_frame(s, cam, rs).radiance.rgba32f);
  rs.temporal = false;
  render_cpu(s, cam, rs, &cache, 0, &off);
  EXPECT_EQ(off.reused, 0u) << "temporal off";
  // On again: the first frame has no history (the off frame dropped it), the next reuses.
  rs.temporal = true;
  CpuFrameInfo on_again, after;
  const Frame c = render_cpu(s, cam, rs, &cache, 0, &on_again);
  EXPECT_EQ(on_again.reused, 0u);
  const Frame d = render_cpu(s, cam, rs, &cache, 0, &after);
  EXPECT_GE(double(after.reused), 0.95 * double(total(after.marked)));
  EXPECT_EQ(c.radiance.rgba32f, a.radiance.rgba32f);
  EXPECT_EQ(d.radiance.rgba32f, a.radiance.rgba32f);
}

// The camera turns and moves between two frames. Every texel of the second frame whose surface
// the first frame saw at another depth or normal (or did not see: off its image, disoccluded) is
// gathered afresh; the test projects each texel into the first frame itself.
TEST(CpuTemporal, ReprojectionNeverReusesATexelWhoseDepthOrNormalChanged) {
  const Scene s = make_demo_scene();
  const Camera cam_a = first_camera(s);
  Camera cam_b = cam_a;
  const glm::vec3 offset = cam_a.eye - cam_a.target;
  const float turn = glm::radians(1.0f);
  cam_b.eye = cam_a.target + glm::vec3(std::cos(turn) * offset.x + std::sin(turn) * offset.z, offset.y,
                                       -std::sin(turn) * offset.x + std::cos(turn) * offset.z);
  cam_b.eye += 0.01f * glm::length(offset) * glm::vec3(0.0f, 1.0f, 0.0f);
  const RenderSettings rs = temporal_settings();
  std::shared_ptr<RayScene> cache;
  CpuFrameInfo a, b;
  a.keep_levels = b.keep_levels = true;
  render_cpu(s, cam_a, rs, &cache, 0, &a);
  render_cpu(s, cam_b, rs, &cache, 0, &b);
  ASSERT_EQ(a.levels.size(), b.levels.size());
  ASSERT_GE(b.levels.size(), 3u);
  const CameraMatrices ma = camera_matrices(cam_a, s.bounds, float(rs.width) / float(rs.height));
  std::uint64_t changed = 0, reused = 0, marked = 0;
  for (std::size_t L = 0; L < b.levels.size(); ++L) {
    const CpuFrameInfo::Level& lb = b.levels[L];
    const CpuFrameInfo::Level& la = a.levels[L];
    for (int y = 0; y < lb.h; ++y) {
      for (int x = 0; x < lb.w; ++x) {
        const std::size_t i = std::size_t(y) * std::size_t(lb.w) + std::size_t(x);
        if (lb.state[i] == CpuFrameInfo::kNotMarked || lb.position[i].w <= 0.0f) continue;
        ++marked;
        reused += lb.state[i] == CpuFrameInfo::kReused;
        const glm::vec3 p(lb.position[i]);
        const glm::vec4 clip = ma.view_proj * glm::vec4(p, 1.0f);
        const float sx = (clip.x / clip.w * 0.5f + 0.5f) * float(rs.width);
        const float sy = (clip.y / clip.w * 0.5f + 0.5f) * float(rs.height);
        bool same = clip.w > 0.0f && sx >= 0.0f && sy >= 0.0f && sx < float(rs.width) && sy < float(rs.height);
        if (same) {
          const int qx = std::min(int(sx) >> L, la.w - 1), qy = std::min(int(sy) >> L, la.h - 1);
          const std::size_t j = std::size_t(qy) * std::size_t(la.w) + std::size_t(qx);
          const float depth = -(ma.view * glm::vec4(p, 1.0f)).z, seen = la.position[j].w;
          const float turn_cos = glm::dot(glm::normalize(glm::vec3(lb.normal[i])), glm::normalize(glm::vec3(la.normal[j])));
          same = seen > 0.0f && std::abs(depth - seen) <= kTemporalDepth * seen && 1.0f - turn_cos <= kTemporalNormal;
        }
        if (same) continue;
        ++changed;
        EXPECT_EQ(lb.state[i], CpuFrameInfo::kGathered) << "level " << L << " texel " << x << "," << y;
      }
    }
  }
  EXPECT_EQ(reused, b.reused);
  EXPECT_GT(changed, 20u) << "the move must change some texels' surfaces for the test to bite";
  EXPECT_GT(reused, marked / 4) << "most surfaces stay in view";
}

// Each edit the lighting depends on: the frame after it reuses nothing and matches a fresh frame;
// the frame after that reuses again. Exposure alone does not stop reuse.
TEST(CpuTemporal, LightTextureMaterialAndGeometryEditsDisableReuseForThatFrame) {
  Scene s = make_demo_scene();
  const Camera cam = first_camera(s);
  RenderSettings rs = temporal_settings();
  std::shared_ptr<RayScene> cache;
  auto reused = [&] {
    CpuFrameInfo info;
    render_cpu(s, cam, rs, &cache, 0, &info);
    return info.reused;
  };
  reused();
  EXPECT_GT(reused(), 0u);
  auto check_edit = [&](const char* what) {
    SCOPED_TRACE(what);
    CpuFrameInfo info;
    const Frame edited = render_cpu(s, cam, rs, &cache, 0, &info);
    EXPECT_EQ(info.reused, 0u);
    EXPECT_EQ(edited.radiance.rgba32f, fresh_frame(s, cam, rs).radiance.rgba32f);
    EXPECT_GT(reused(), 0u) << "nothing changed since the edit";
  };
  testing::for_each_reuse_breaking_edit(s, rs, check_edit);
  EXPECT_GT(reused(), 0u) << "exposure is applied after the lighting";
}

}  // namespace
}  // namespace arealight
