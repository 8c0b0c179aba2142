// G-buffer values at known pixels of a simple scene.
#include <epoxy/gl.h>
#include <gtest/gtest.h>

#include <glm/gtc/matrix_transform.hpp>

#include "gl/gl_fixture.h"
#include "renderer/gl/gpu_scene.h"
#include "renderer/gl/program.h"
#include "renderer/passes/gbuffer.h"

namespace arealight {
namespace {

using testing::GlTest;

std::vector<float> read_rgba32f(GLuint tex, int w, int h) {
  std::vector<float> px(std::size_t(w) * std::size_t(h) * 4);
  glGetTextureImage(tex, 0, GL_RGBA, GL_FLOAT, GLsizei(px.size() * 4), px.data());
  return px;  // GL order: bottom row first
}

class GBufferTest : public GlTest {};

TEST_F(GBufferTest, KnownPixelsOfAFloorAndAnEmissivePanel) {
  Scene s;
  const int floor_m = add_material(s, "floor", {0.5f, 0.25f, 0.75f}, 0.3f, 0.2f);
  add_quad(s, "floor", floor_m, {-2, 0, 2}, {2, 0, 2}, {2, 0, -2}, {-2, 0, -2});
  Material glow;
  glow.name = "glow";
  glow.emissive_factor = {1.0f, 0.5f, 0.25f};
  glow.emissive_strength = 2.0f;
  glow.base_color_factor = glm::vec4(0.1f, 0.1f, 0.1f, 1.0f);
  s.materials.push_back(glow);
  // A small upright panel facing +Z at x in [0.5, 1.5], z = 0.
  add_quad(s, "panel", int(s.materials.size()) - 1, {0.5f, 0.0f, 0.0f}, {1.5f, 0.0f, 0.0f},
           {1.5f, 1.0f, 0.0f}, {0.5f, 1.0f, 0.0f});
  s.finalize();

  Camera cam;
  cam.eye = {0.0f, 2.0f, 4.0f};
  cam.target = {0.0f, 0.0f, 0.0f};
  cam.yfov_deg = 50.0f;
  const int w = 64, h = 64;
  const CameraMatrices m = camera_matrices(cam, s.bounds, 1.0f);
  GpuScene gpu(s);
  gl::ProgramCache programs;
  GBufferPass pass;
  pass.run(programs, {{s, gpu, m}, w, h});
  const GBuffer& gb = pass.gbuffer;
  const auto pos = read_rgba32f(gb.position.id(), w, h);
  const auto nrm = read_rgba32f(gb.normal.id(), w, h);
  const auto alb = read_rgba32f(gb.albedo.id(), w, h);
  const auto emi = read_rgba32f(gb.emission.id(), w, h);
  const glm::mat4 inv = glm::inverse(m.view_proj);

  auto ray_floor = [&](int x, int y, glm::vec3& hit) {
    const glm::vec2 ndc((float(x) + 0.5f) / float(w) * 2.0f - 1.0f, (float(y) + 0.5f) / float(h) * 2.0f - 1.0f);
    glm::vec4 a = inv * glm::vec4(ndc, -1.0f, 1.0f), b = inv * glm::vec4(ndc, 1.0f, 1.0f);
    const glm::vec3 p0 = glm::vec3(a) / a.w, p1 = glm::vec3(b) / b.w;
    const float t = -p0.y / (p1.y - p0.y);
    hit = p0 + t * (p1 - p0);
    return t > 0.0f && t < 1.0f;
  };
  int floor_checked = 0;
  for (int y = 2; y < h; y += 7) {
    for (int x = 2; x < w / 2; x += 7) {  // left half: floor only (the panel is at x > 0.5)
      glm::vec3 hit;
      if (!ray_floor(x, y, hit) || std::abs(hit.x) > 1.9f || std::abs(hit.z) > 1.9f) continue;
      const std::size_t i = (std::size_t(y) * w + std::size_t(x)) * 4;
      EXPECT_NEAR(pos[i + 0], hit.x, 2e-3f) << x << "," << y;
      EXPECT_NEAR(pos[i + 1], 0.0f, 2e-3f);
      EXPECT_NEAR(pos[i + 2], hit.z, 2e-3f);
      const float depth = -(m.view * glm::vec4(hit, 1.0f)).z;
      EXPECT_NEAR(pos[i + 3], depth, 2e-3f * depth);
      EXPECT_NEAR(nrm[i + 0], 0.0f, 1e-3f);
      EXPECT_NEAR(nrm[i + 1], 1.0f, 1e-3f);
      EXPECT_NEAR(nrm[i + 3], 0.3f, 1e-3f);  // roughness
      EXPECT_NEAR(alb[i + 0], 0.5f, 1e-3f);
      EXPECT_NEAR(alb[i + 1], 0.25f, 1e-3f);
      EXPECT_NEAR(alb[i + 2], 0.75f, 1e-3f);
      EXPECT_NEAR(alb[i + 3], 0.2f, 1e-3f);  // metallic
      EXPECT_NEAR(emi[i + 0], 0.0f, 1e-6f);
      EXPECT_NEAR(emi[i + 3], 0.04f, 1e-3f);  // the dielectric F0 (ior 1.5)
      ++floor_checked;
    }
  }
  EXPECT_GT(floor_checked, 8);

  // The panel's centre (1, 0.5, 0) projects to a pixel whose emission is factor x strength.
  glm::vec4 c = m.view_proj * glm::vec4(1.0f, 0.5f, 0.0f, 1.0f);
  c /= c.w;
  const int px = int((c.x * 0.5f + 0.5f) * w), py = int((c.y * 0.5f + 0.5f) * h);
  const std::size_t i = (std::size_t(py) * w + std::size_t(px)) * 4;
  EXPECT_NEAR(emi[i + 0], 2.0f, 1e-3f);
  EXPECT_NEAR(emi[i + 1], 1.0f, 1e-3f);
  EXPECT_NEAR(emi[i + 2], 0.5f, 1e-3f);
  EXPECT_NEAR(nrm[i + 2], 1.0f, 1e-3f);
  EXPECT_NEAR(pos[i + 2], 0.0f, 2e-3f);

  // The top-left corner looks above the floor's far edge: background, no coverage.
  const std::size_t top_left = (std::size_t(h - 1) * w) * 4;
  EXPECT_EQ(pos[top_left + 3], 0.0f);
  EXPECT_EQ(emi[top_left + 3], 0.0f);
}

}  // namespace
}  // namespace arealight
