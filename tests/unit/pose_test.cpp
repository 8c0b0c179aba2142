// Posing a scene at a scene time: node animations (LINEAR, STEP, CUBICSPLINE) and placed nodes
// move the primitives and lights their nodes carry, from glTF documents made in code.
#include "renderer/scene/pose.h"

#include <gtest/gtest.h>

#include <cmath>
#include <glm/gtc/matrix_transform.hpp>

#include "renderer/scene/build.h"
#include "renderer/scene/demo.h"
#include "renderer/scene/gltf.h"
#include "unit/gltf_builder.h"

namespace arealight {
namespace {

using gltftest::GltfBuilder;
using nlohmann::json;

Scene load(const GltfBuilder& b) {
  Scene s;
  const std::vector<std::uint8_t> bytes = b.glb();
  const GltfResult r = load_gltf(bytes.data(), bytes.size(), {}, "generated", s);
  EXPECT_TRUE(r.ok) << r.error;
  return s;
}

glm::vec3 centroid(const Scene& s, std::size_t prim) {
  const Primitive& p = s.primitives[prim];
  glm::vec3 c(0.0f);
  for (std::uint32_t i = 0; i < p.index_count; ++i)
    c += s.vertices[s.indices[p.first_index + i]].position;
  return c / float(p.index_count);
}

// A quad under a parent node (translated by +1 in y), the child moved along x by one sampler.
GltfBuilder animated_quad(const char* interpolation, const std::vector<float>& values) {
  GltfBuilder b;
  const int child = b.add_node({{"mesh", b.add_quad_mesh()}, {"translation", {0.0, 0.0, 0.0}}});
  const int parent = b.add_node({{"children", {child}}, {"translation", {0.0, 1.0, 0.0}}});
  b.set_scene({parent});
  const int times = b.add_floats({0.0f, 1.0f, 2.0f}, "SCALAR", 1);
  const int out = b.add_floats(values, "VEC3", 3);
  b.push(
      "animations",
      {{"samplers", {{{"input", times}, {"output", out}, {"interpolation", interpolation}}}},
       {"channels", {{{"sampler", 0}, {"target", {{"node", child}, {"path", "translation"}}}}}}});
  return b;
}

TEST(Pose, LinearStepAndCubicSplineMoveThePrimitive) {
  const Scene lin = load(animated_quad("LINEAR", {0, 0, 0, 2, 0, 0, 4, 0, 0}));
  const Scene step = load(animated_quad("STEP", {0, 0, 0, 2, 0, 0, 4, 0, 0}));
  // In-tangent, value, out-tangent per key: values 0, 2, 4 along x with zero tangents.
  const Scene cubic = load(animated_quad("CUBICSPLINE", {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 2, 0,
                                                         0, 0, 0, 0, 0, 0, 0, 4, 0, 0, 0, 0, 0}));
  const glm::vec3 rest = centroid(lin, 0);
  EXPECT_NEAR(rest.y, 1.5f, 1e-5f);  // the parent's translation is in the rest pose
  ScenePoser pl, ps, pc;
  EXPECT_NEAR(centroid(pl.pose(lin, 0.5), 0).x - rest.x, 1.0f, 1e-5f);
  EXPECT_NEAR(centroid(ps.pose(step, 0.5), 0).x - rest.x, 0.0f, 1e-5f);
  EXPECT_NEAR(centroid(ps.pose(step, 1.5), 0).x - rest.x, 2.0f, 1e-5f);
  // Hermite with zero tangents: halfway between keys is halfway between values, a quarter of the
  // way is 2 * (3u^2 - 2u^3) = 0.3125.
  EXPECT_NEAR(centroid(pc.pose(cubic, 0.5), 0).x - rest.x, 1.0f, 1e-5f);
  EXPECT_NEAR(centroid(pc.pose(cubic, 0.25), 0).x - rest.x, 0.3125f, 1e-5f);
  EXPECT_NEAR(centroid(pl.pose(lin, 0.5), 0).y, rest.y, 1e-5f);
  // The scene posed from is left as it was.
  EXPECT_NEAR(centroid(lin, 0).x, rest.x, 1e-6f);
}

TEST(Pose, AnimationsLoopOverTheirDuration) {
  const Scene s = load(animated_quad("LINEAR", {0, 0, 0, 2, 0, 0, 4, 0, 0}));
  ScenePoser p;
  const float rest = centroid(s, 0).x;
  EXPECT_NEAR(centroid(p.pose(s, 2.0), 0).x - rest, 4.0f, 1e-5f);  // the last key, held
  EXPECT_NEAR(centroid(p.pose(s, 2.5), 0).x - rest, 1.0f, 1e-5f);  // 2.5 mod 2 = 0.5
}

TEST(Pose, RotationTurnsNormalsAndMirroringKeepsFrontFaces) {
  GltfBuilder b;
  const int node = b.add_node({{"mesh", b.add_quad_mesh()}});
  b.set_scene({node});
  Scene s = load(b);
  ASSERT_EQ(s.primitives.size(), 1u);
  // A quarter turn about +Y: the quad's +Z normal becomes +X.
  NodeTransform t;
  t.rotation = glm::angleAxis(glm::radians(90.0f), glm::vec3(0, 1, 0));
  s.nodes[0].placed = t;
  ScenePoser p;
  const Scene& turned = p.pose(s, 0.0);
  ASSERT_NE(&turned, &s);
  for (const Vertex& v : turned.vertices) {
    EXPECT_NEAR(v.normal.x, 1.0f, 1e-5f);
    EXPECT_NEAR(v.normal.z, 0.0f, 1e-5f);
  }
  // A mirror in x: the winding is swapped, so the geometric normal still agrees with the normal.
  NodeTransform mirror;
  mirror.scale = {-1.0f, 1.0f, 1.0f};
  mirror.rotation = glm::angleAxis(glm::radians(90.0f), glm::vec3(0, 1, 0));
  s.nodes[0].placed = mirror;
  const Scene& m = p.pose(s, 0.0);
  const glm::vec3 a = m.vertices[m.indices[0]].position, b1 = m.vertices[m.indices[1]].position,
                  c = m.vertices[m.indices[2]].position;
  const glm::vec3 geometric = glm::normalize(glm::cross(b1 - a, c - a));
  EXPECT_GT(glm::dot(geometric, m.vertices[m.indices[0]].normal), 0.99f);
}

TEST(Pose, PlacedNodeWinsOverItsAnimationAndResetReturnsTheScene) {
  Scene s = load(animated_quad("LINEAR", {0, 0, 0, 2, 0, 0, 4, 0, 0}));
  const float rest = centroid(s, 0).x;
  NodeTransform t;
  t.translation = {0.0f, 0.0f, 3.0f};
  s.nodes[0].placed = t;  // the child: its animation no longer shows
  ScenePoser p;
  const Scene& placed = p.pose(s, 1.0);
  EXPECT_NEAR(centroid(placed, 0).x, rest, 1e-5f);
  EXPECT_NEAR(centroid(placed, 0).z - centroid(s, 0).z, 3.0f, 1e-5f);
  const std::uint64_t v1 = placed.geometry_version;
  EXPECT_EQ(p.pose(s, 1.5).geometry_version, v1) << "nothing moved: the GPU copy is kept";
  s.nodes[0].placed.reset();
  EXPECT_NE(p.pose(s, 1.0).geometry_version, v1);
}

TEST(Pose, APosedCopyCarriesItsRestPositionsAndEachPrimitivesMotion) {
  // What a ray caster builds its moving BVHs from: the posed vertices are each primitive's motion
  // applied to the rest positions, which stay as the scene had them.
  Scene s = load(animated_quad("LINEAR", {0, 0, 0, 2, 0, 0, 4, 0, 0}));
  EXPECT_FALSE(s.rest_positions);
  EXPECT_TRUE(s.motions.empty());
  ScenePoser p;
  for (double t : {0.5, 1.25}) {
    const Scene& posed = p.pose(s, t);
    ASSERT_NE(&posed, &s);
    ASSERT_TRUE(posed.rest_positions);
    ASSERT_EQ(posed.rest_positions->size(), s.vertices.size() + 1) << "padded by one";
    ASSERT_EQ(posed.motions.size(), s.primitives.size());
    const glm::mat4& m = posed.motions[0];
    EXPECT_NEAR(m[3].x, t <= 1.0 ? 2.0f * float(t) : 2.0f + 2.0f * float(t - 1.0), 1e-5f);
    for (std::size_t v = 0; v < s.vertices.size(); ++v) {
      EXPECT_EQ((*posed.rest_positions)[v], s.vertices[v].position) << "vertex " << v;
      EXPECT_EQ(posed.vertices[v].position, glm::vec3(m * glm::vec4((*posed.rest_positions)[v], 1.0f)))
          << "vertex " << v;
    }
  }
  // An edit of the posed copy's geometry drops them (they no longer cover its vertices).
  Scene edited = p.pose(s, 0.5);
  edited.add_rect_light("lamp", {0, 2, 0}, {0, -1, 0}, {0, 0, 1}, {1, 1}, glm::vec3(1.0f), 1.0f);
  EXPECT_FALSE(edited.rest_positions);
  EXPECT_TRUE(edited.motions.empty());
}

TEST(Pose, ASceneThatDoesNotMoveIsItselfAtEveryTime) {
  GltfBuilder b;
  const int node = b.add_node({{"mesh", b.add_quad_mesh()}, {"translation", {1.0, 2.0, 3.0}}});
  const int cam = b.add_node({{"translation", {0.0, 0.0, 5.0}}});
  b.set_scene({node, cam});
  // An animation that moves a node carrying nothing: no primitive moves.
  const int times = b.add_floats({0.0f, 1.0f}, "SCALAR", 1);
  const int out = b.add_floats({0, 0, 5, 1, 0, 5}, "VEC3", 3);
  b.push("animations",
         {{"samplers", {{{"input", times}, {"output", out}}}},
          {"channels", {{{"sampler", 0}, {"target", {{"node", cam}, {"path", "translation"}}}}}}});
  const Scene s = load(b);
  EXPECT_FALSE(animates_geometry(s));
  ScenePoser p;
  for (double t : {0.0, 0.3, 1.0, 7.5}) EXPECT_EQ(&p.pose(s, t), &s) << "t = " << t;
  // The demo's moving box stands in its rest pose at time 0 and moves later.
  const Scene demo = make_demo_scene();
  EXPECT_TRUE(animates_geometry(demo));
  EXPECT_EQ(&p.pose(demo, 0.0), &demo);
  EXPECT_NE(&p.pose(demo, 1.0), &demo);
}

TEST(Pose, AMovingEmitterCarriesItsLightAndScaleChangesItsArea) {
  Scene s;
  s.add_rect_light("panel", {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0.5f, 0.5f}, glm::vec3(1.0f), 5.0f);
  Node n;
  n.name = "panel";
  s.nodes.push_back(n);
  s.primitives[0].node = 0;
  ASSERT_EQ(s.lights.size(), 1u);
  EXPECT_NEAR(s.lights[0].area, 0.25f, 1e-6f);
  NodeTransform t;
  t.translation = {2.0f, 0.0f, 0.0f};
  t.scale = {2.0f, 1.0f, 2.0f};
  s.nodes[0].placed = t;
  ScenePoser p;
  const Scene& posed = p.pose(s, 0.0);
  ASSERT_EQ(posed.lights.size(), 1u);
  EXPECT_NEAR(posed.lights[0].area, 1.0f, 1e-5f);
  EXPECT_NEAR(centroid(posed, 0).x, 2.0f, 1e-5f);
  EXPECT_NEAR(posed.bounds.max.x, 2.5f, 1e-5f);
}

}  // namespace
}  // namespace arealight

namespace arealight {
namespace {

TEST(Pose, SkinsAndMorphTargetsAreDrawnInTheBindPoseWithAWarning) {
  GltfBuilder b;
  const int mesh = b.add_quad_mesh();
  const int offsets = b.add_floats({0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1}, "VEC3", 3);
  b.doc["meshes"][std::size_t(mesh)]["primitives"][0]["targets"] =
      json::array({{{"POSITION", offsets}}});
  const int joint = b.add_node({{"name", "joint"}});
  const int skinned = b.add_node({{"mesh", mesh}, {"skin", 0}});
  b.push("skins", {{"joints", {joint}}});
  b.set_scene({skinned, joint});
  Scene s;
  const std::vector<std::uint8_t> bytes = b.glb();
  const GltfResult r = load_gltf(bytes.data(), bytes.size(), {}, "generated", s);
  ASSERT_TRUE(r.ok) << r.error;
  bool skin = false, morph = false;
  for (const std::string& w : r.warnings) {
    skin =
        skin || (w.find("skin") != std::string::npos && w.find("bind pose") != std::string::npos);
    morph =
        morph || (w.find("morph") != std::string::npos && w.find("bind pose") != std::string::npos);
  }
  EXPECT_TRUE(skin) << testing::PrintToString(r.warnings);
  EXPECT_TRUE(morph) << testing::PrintToString(r.warnings);
  // Drawn as the file's positions: the quad in z = 0, the morph offset not applied.
  for (const Vertex& v : s.vertices) EXPECT_FLOAT_EQ(v.position.z, 0.0f);
}

}  // namespace
}  // namespace arealight

namespace arealight {
namespace {

TEST(Pose, PunctualLightsFollowTheirNodesAndTheAreaLightsStay) {
  Scene s;
  s.add_rect_light("panel", {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0.5f, 0.5f}, glm::vec3(1.0f), 5.0f);
  Node n;
  n.name = "bulb";
  n.translation = {0.0f, 2.0f, 0.0f};
  s.nodes.push_back(n);
  PunctualLight bulb;
  bulb.node = 0;
  bulb.position = {0.0f, 2.0f, 0.0f};
  s.punctual_lights.push_back(bulb);
  NodeTransform t;
  t.translation = {1.0f, 3.0f, 0.0f};
  t.rotation = glm::angleAxis(glm::radians(90.0f), glm::vec3(0, 1, 0));
  s.nodes[0].placed = t;
  ScenePoser p;
  const Scene& posed = p.pose(s, 0.0);
  ASSERT_NE(&posed, &s);
  ASSERT_EQ(posed.punctual_lights.size(), 1u);
  EXPECT_NEAR(posed.punctual_lights[0].position.x, 1.0f, 1e-5f);
  EXPECT_NEAR(posed.punctual_lights[0].position.y, 3.0f, 1e-5f);
  // -Z turned a quarter about +Y points along -X.
  EXPECT_NEAR(posed.punctual_lights[0].direction.x, -1.0f, 1e-5f);
  ASSERT_EQ(posed.lights.size(), 1u) << "the area light, which did not move, is still there";
  EXPECT_NEAR(posed.lights[0].area, 0.25f, 1e-6f);
  EXPECT_EQ(posed.bounds.max.x, s.bounds.max.x);
}

}  // namespace
}  // namespace arealight
