#include "renderer/scene/scene.h"

#include <gtest/gtest.h>

#include <cmath>
#include <glm/gtc/matrix_transform.hpp>

namespace arealight {
namespace {

void expect_vec_near(glm::vec3 a, glm::vec3 b, float eps = 1e-5f) {
  EXPECT_NEAR(a.x, b.x, eps);
  EXPECT_NEAR(a.y, b.y, eps);
  EXPECT_NEAR(a.z, b.z, eps);
}

TEST(SceneRectLight, AddsTwoTrianglesFacingTheNormalWithItsArea) {
  Scene s;
  const glm::vec3 center(1.0f, 2.0f, 3.0f);
  const glm::vec3 normal(0.0f, -1.0f, 0.0f);  // a ceiling light shining down
  const int li = s.add_rect_light("panel", center, normal, glm::vec3(0, 0, -1), {2.0f, 0.5f},
                                  glm::vec3(1.0f, 0.9f, 0.8f), 4.0f);
  ASSERT_EQ(li, 0);
  ASSERT_EQ(s.lights.size(), 1u);
  EXPECT_EQ(s.vertices.size(), 4u);
  EXPECT_EQ(s.indices.size(), 6u);
  EXPECT_EQ(s.triangle_count(), 2u);
  EXPECT_NEAR(s.lights[0].area, 1.0f, 1e-5f);
  EXPECT_EQ(s.lights[0].name, "panel");
  const Primitive& p = s.primitives[std::size_t(s.lights[0].primitive)];
  const Material& m = s.materials[std::size_t(p.material)];
  EXPECT_TRUE(m.is_emissive());
  EXPECT_FLOAT_EQ(m.emissive_strength, 4.0f);
  EXPECT_FALSE(m.double_sided);
  EXPECT_EQ(m.emissive_texture, -1);
  for (const Vertex& v : s.vertices) expect_vec_near(v.normal, normal);
  // The winding agrees with the normal (counter-clockwise seen from the lit side).
  for (std::size_t t = 0; t < 2; ++t) {
    const glm::vec3 a = s.vertices[s.indices[t * 3]].position;
    const glm::vec3 b = s.vertices[s.indices[t * 3 + 1]].position;
    const glm::vec3 c = s.vertices[s.indices[t * 3 + 2]].position;
    expect_vec_near(glm::normalize(glm::cross(b - a, c - a)), normal);
  }
  // uv (0,0) is the top-left corner as seen from the lit side: up is -z, right = up x normal.
  const glm::vec3 up(0, 0, -1);
  const glm::vec3 right = glm::cross(up, normal);
  expect_vec_near(right, glm::vec3(-1, 0, 0));
  for (const Vertex& v : s.vertices) {
    const glm::vec3 expect =
        center + right * ((v.uv.x - 0.5f) * 2.0f) + up * ((0.5f - v.uv.y) * 0.5f);
    expect_vec_near(v.position, expect);
  }
  expect_vec_near(s.bounds.min, glm::vec3(0.0f, 2.0f, 2.75f));
  expect_vec_near(s.bounds.max, glm::vec3(2.0f, 2.0f, 3.25f));
}

TEST(SceneRectLight, SecondLightWithTextureAndNonEmissiveRect) {
  Scene s;
  s.textures.push_back(Texture{"video", Image::make_u8(2, 2), true, 1});
  s.add_rect_light("a", glm::vec3(0), glm::vec3(0, 0, 1), glm::vec3(0, 1, 0), {1, 1}, glm::vec3(1),
                   1);
  const int b = s.add_rect_light("b", glm::vec3(5, 0, 0), glm::vec3(0, 0, 1), glm::vec3(0, 1, 0),
                                 {3, 2}, glm::vec3(1), 2, 0);
  EXPECT_EQ(b, 1);
  ASSERT_EQ(s.lights.size(), 2u);
  EXPECT_NEAR(s.lights[1].area, 6.0f, 1e-5f);
  EXPECT_EQ(s.materials[std::size_t(s.primitives[std::size_t(s.lights[1].primitive)].material)]
                .emissive_texture,
            0);
  // Black emission is geometry, not a light.
  EXPECT_EQ(s.add_rect_light("off", glm::vec3(0), glm::vec3(0, 0, 1), glm::vec3(0, 1, 0), {1, 1},
                             glm::vec3(0), 1),
            -1);
  EXPECT_EQ(s.lights.size(), 2u);
  EXPECT_EQ(s.primitives.size(), 3u);
}

TEST(SceneRectLight, UpNotInPlaneIsProjected) {
  Scene s;
  s.add_rect_light("tilted", glm::vec3(0), glm::vec3(0, 0, 1), glm::vec3(0, 1, 1), {1, 1},
                   glm::vec3(1), 1);
  for (const Vertex& v : s.vertices) EXPECT_NEAR(v.position.z, 0.0f, 1e-6f);
  EXPECT_NEAR(s.lights[0].area, 1.0f, 1e-5f);
}

TEST(SceneFinalize, LightsOnlyFromEmissivePrimitives) {
  Scene s;
  s.vertices = {{{0, 0, 0}}, {{2, 0, 0}}, {{0, 2, 0}}, {{0, 0, 5}}};
  s.indices = {0, 1, 2, 0, 1, 3};
  Material plain;
  Material glow;
  glow.emissive_factor = glm::vec3(1, 0, 0);
  s.materials = {plain, glow};
  s.primitives = {{"p0", 0, 3, 0, -1}, {"p1", 3, 3, 1, -1}, {"p2", 0, 3, -1, -1}};
  s.finalize();
  ASSERT_EQ(s.lights.size(), 1u);
  EXPECT_EQ(s.lights[0].primitive, 1);
  EXPECT_NEAR(s.lights[0].area, 5.0f, 1e-5f);
  expect_vec_near(s.bounds.min, glm::vec3(0));
  expect_vec_near(s.bounds.max, glm::vec3(2, 2, 5));
  EXPECT_EQ(s.byte_size(), 4 * sizeof(Vertex) + 6 * sizeof(std::uint32_t));
  s.textures.push_back(Texture{"t", Image::make_u8(4, 4), true, 1});
  EXPECT_EQ(s.byte_size(), 4 * sizeof(Vertex) + 6 * sizeof(std::uint32_t) + 64);
}

TEST(SceneNodes, WorldMatrixAppliesParents) {
  Scene s;
  Node root;
  root.translation = glm::vec3(10, 0, 0);
  root.rotation = glm::angleAxis(glm::radians(90.0f), glm::vec3(0, 0, 1));
  Node child;
  child.parent = 0;
  child.has_matrix = true;
  child.matrix = glm::translate(glm::mat4(1.0f), glm::vec3(1, 0, 0));
  s.nodes = {root, child};
  const glm::vec3 p = glm::vec3(s.node_world_matrix(1) * glm::vec4(0, 0, 0, 1));
  expect_vec_near(p, glm::vec3(10, 1, 0));
  // A malformed cycle ends instead of looping.
  s.nodes[0].parent = 1;
  (void)s.node_world_matrix(1);
  EXPECT_EQ(s.node_world_matrix(-1), glm::mat4(1.0f));
}

TEST(SceneFrameBounds, CameraOnPlusZSeesTheWholeSphere) {
  Bounds b{{-1, -2, -3}, {3, 2, 1}};
  for (float aspect : {0.5f, 1.0f, 2.0f}) {
    const Camera c = frame_bounds(b, 45.0f, aspect);
    expect_vec_near(c.target, b.center());
    EXPECT_NEAR(c.eye.x, b.center().x, 1e-5f);
    EXPECT_NEAR(c.eye.y, b.center().y, 1e-5f);
    EXPECT_GT(c.eye.z, b.max.z);
    EXPECT_FLOAT_EQ(c.yfov_deg, 45.0f);
    const float r = 0.5f * glm::length(b.extent());
    const float d = glm::length(c.eye - c.target);
    const float half_y = glm::radians(22.5f);
    const float half_x = std::atan(std::tan(half_y) * aspect);
    // The bounding sphere fits both fields of view, and just so for the narrower one.
    EXPECT_GE(std::asin(r / d), 0.0f);
    EXPECT_LE(std::asin(r / d), std::min(half_x, half_y) + 1e-4f);
    EXPECT_NEAR(std::asin(r / d), std::min(half_x, half_y), 1e-3f);
    EXPECT_LT(c.znear, d - r);
    EXPECT_GT(c.zfar, d + r);
    expect_vec_near(c.up, glm::vec3(0, 1, 0));
  }
  const Camera point = frame_bounds(Bounds{}, 60.0f);
  EXPECT_GT(point.eye.z, 0.0f);
}

}  // namespace
}  // namespace arealight
