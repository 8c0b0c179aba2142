// glTF features on small documents generated in code.
#include <gtest/gtest.h>

#include <cmath>
#include <glm/gtc/matrix_transform.hpp>

#include "renderer/image/image.h"
#include "renderer/scene/gltf.h"
#include "unit/gltf_builder.h"

namespace arealight {
namespace {

using gltftest::GltfBuilder;
using nlohmann::json;

GltfResult load(const std::vector<std::uint8_t>& bytes, Scene& s) {
  return load_gltf(bytes.data(), bytes.size(), {}, "generated", s);
}

void expect_vec_near(glm::vec3 a, glm::vec3 b, float eps = 1e-5f) {
  EXPECT_NEAR(a.x, b.x, eps);
  EXPECT_NEAR(a.y, b.y, eps);
  EXPECT_NEAR(a.z, b.z, eps);
}

std::vector<std::uint8_t> png_2x2() {
  Image im = Image::make_u8(2, 2);
  im.rgba8 = {255, 0, 0, 255, 0, 255, 0, 255, 0, 0, 255, 255, 10, 20, 30, 40};
  std::vector<std::uint8_t> png;
  std::string err;
  EXPECT_TRUE(encode_image(im, ImageFormat::png, png, err)) << err;
  return png;
}

int add_png_image(GltfBuilder& b) {
  const auto png = png_2x2();
  const int view = b.add_view(png.data(), png.size());
  return b.push("images", {{"bufferView", view}, {"mimeType", "image/png"}});
}

glm::vec3 face_normal(const Scene& s, std::size_t t) {
  const glm::vec3 a = s.vertices[s.indices[t * 3]].position;
  const glm::vec3 b = s.vertices[s.indices[t * 3 + 1]].position;
  const glm::vec3 c = s.vertices[s.indices[t * 3 + 2]].position;
  return glm::normalize(glm::cross(b - a, c - a));
}

TEST(GltfFeatures, SpecularGlossinessDiffuseIsBaseColour) {
  GltfBuilder b;
  const int img = add_png_image(b);
  b.push("textures", {{"source", img}});
  b.push("materials", {{"name", "sg"},
                       {"extensions",
                        {{"KHR_materials_pbrSpecularGlossiness",
                          {{"diffuseFactor", {0.2, 0.4, 0.6, 0.8}},
                           {"glossinessFactor", 0.25},
                           {"diffuseTexture", {{"index", 0}}}}}}}});
  b.doc["extensionsUsed"] = {"KHR_materials_pbrSpecularGlossiness"};
  b.doc["extensionsRequired"] = {"KHR_materials_pbrSpecularGlossiness"};
  b.add_node({{"mesh", b.add_quad_mesh(0)}});
  b.set_scene({0});
  Scene s;
  const GltfResult r = load(b.glb(), s);
  ASSERT_TRUE(r.ok) << r.error;
  ASSERT_EQ(s.materials.size(), 1u);
  const Material& m = s.materials[0];
  EXPECT_FLOAT_EQ(m.base_color_factor.r, 0.2f);
  EXPECT_FLOAT_EQ(m.base_color_factor.g, 0.4f);
  EXPECT_FLOAT_EQ(m.base_color_factor.b, 0.6f);
  EXPECT_FLOAT_EQ(m.base_color_factor.a, 0.8f);
  EXPECT_FLOAT_EQ(m.roughness, 0.75f);
  EXPECT_FLOAT_EQ(m.metallic, 0.0f);
  ASSERT_EQ(m.base_color_texture, 0);
  ASSERT_EQ(s.textures.size(), 1u);
  EXPECT_TRUE(s.textures[0].srgb);
  EXPECT_EQ(s.textures[0].image.rgba8[12], 10);
  EXPECT_EQ(s.textures[0].image.rgba8[15], 40);  // alpha survives (unassociated)
}

TEST(GltfFeatures, OneImageAsColourAndDataBecomesTwoTextures) {
  GltfBuilder b;
  const int img = add_png_image(b);
  b.push("textures", {{"source", img}});
  b.push("materials", {{"pbrMetallicRoughness",
                        {{"baseColorTexture", {{"index", 0}}},
                         {"metallicRoughnessTexture", {{"index", 0}}},
                         {"metallicFactor", 0.5},
                         {"roughnessFactor", 0.3}}},
                       {"emissiveTexture", {{"index", 0}}},
                       {"emissiveFactor", {1, 1, 1}},
                       {"doubleSided", true}});
  b.add_node({{"mesh", b.add_quad_mesh(0)}});
  Scene s;
  const GltfResult r = load(b.gltf(), s);
  ASSERT_TRUE(r.ok) << r.error;
  ASSERT_EQ(s.textures.size(), 2u);
  const Material& m = s.materials[0];
  EXPECT_EQ(m.base_color_texture, m.emissive_texture);
  ASSERT_NE(m.metallic_roughness_texture, m.base_color_texture);
  EXPECT_TRUE(s.textures[std::size_t(m.base_color_texture)].srgb);
  EXPECT_FALSE(s.textures[std::size_t(m.metallic_roughness_texture)].srgb);
  EXPECT_FLOAT_EQ(m.metallic, 0.5f);
  EXPECT_FLOAT_EQ(m.roughness, 0.3f);
  EXPECT_TRUE(m.double_sided);
  EXPECT_EQ(s.lights.size(), 1u);  // no scenes: root nodes are used
  EXPECT_NEAR(s.lights[0].area, 1.0f, 1e-6f);
}

TEST(GltfFeatures, HierarchyPlacesVerticesInWorldSpace) {
  GltfBuilder b;
  const int mesh = b.add_quad_mesh();
  const int child = b.add_node({{"mesh", mesh}, {"translation", {0, 0, 1}}, {"scale", {2, 2, 2}}});
  // +90 degrees about z, as the quaternion (x, y, z, w).
  const float h = std::sqrt(0.5f);
  b.add_node({{"children", {child}}, {"translation", {10, 0, 0}}, {"rotation", {0, 0, h, h}}});
  // A matrix node (column-major) translating by (0, 0, -7), sharing the mesh.
  b.add_node({{"mesh", mesh}, {"matrix", {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, -7, 1}}});
  b.set_scene({1, 2});
  Scene s;
  const GltfResult r = load(b.glb(), s);
  ASSERT_TRUE(r.ok) << r.error;
  ASSERT_EQ(s.primitives.size(), 2u);
  ASSERT_EQ(s.nodes.size(), 3u);
  EXPECT_EQ(s.nodes[0].parent, 1);
  EXPECT_EQ(s.nodes[1].parent, -1);
  EXPECT_TRUE(s.nodes[2].has_matrix);
  EXPECT_EQ(s.primitives[0].node, 0);
  // Quad corners (0,0,0) (1,0,0) (1,1,0) (0,1,0): scaled 2, lifted 1, turned 90 about z, +10 x.
  const glm::vec3 expect[4] = {{10, 0, 1}, {10, 2, 1}, {8, 2, 1}, {8, 0, 1}};
  for (int i = 0; i < 4; ++i) {
    expect_vec_near(s.vertices[std::size_t(i)].position, expect[i]);
    expect_vec_near(s.vertices[std::size_t(i)].normal, glm::vec3(0, 0, 1));
  }
  expect_vec_near(s.vertices[5].position, glm::vec3(1, 0, -7));
  const glm::mat4 w = s.node_world_matrix(0);
  expect_vec_near(glm::vec3(w * glm::vec4(1, 0, 0, 1)), expect[1]);
}

TEST(GltfFeatures, MirroringTransformFlipsWindingToKeepFrontFaces) {
  GltfBuilder b;
  b.add_node({{"mesh", b.add_quad_mesh()}, {"scale", {-1, 1, 1}}});
  Scene s;
  const GltfResult r = load(b.gltf(), s);
  ASSERT_TRUE(r.ok) << r.error;
  for (std::size_t t = 0; t < s.triangle_count(); ++t) {
    expect_vec_near(face_normal(s, t), s.vertices[s.indices[t * 3]].normal);
    expect_vec_near(face_normal(s, t), glm::vec3(0, 0, 1));
  }
}

TEST(GltfFeatures, CameraNodeGivesEyeTargetAndUp) {
  GltfBuilder b;
  b.push("cameras", {{"type", "perspective"},
                     {"name", "main"},
                     {"perspective", {{"yfov", 0.8}, {"znear", 0.1}, {"zfar", 100}}}});
  b.push("cameras", {{"type", "orthographic"},
                     {"orthographic", {{"xmag", 1}, {"ymag", 1}, {"znear", 0.1}, {"zfar", 10}}}});
  const float h = std::sqrt(0.5f);
  // +90 degrees about y turns the view direction -z into -x.
  b.add_node({{"camera", 0}, {"translation", {0, 1, 5}}, {"rotation", {0, h, 0, h}}});
  b.add_node({{"camera", 1}});
  b.add_node({{"mesh", b.add_quad_mesh()}});
  b.set_scene({0, 1, 2});
  Scene s;
  const GltfResult r = load(b.glb(), s);
  ASSERT_TRUE(r.ok) << r.error;
  ASSERT_EQ(s.cameras.size(), 1u);
  const Camera& c = s.cameras[0];
  EXPECT_EQ(c.name, "main");
  EXPECT_EQ(c.node, 0);
  EXPECT_EQ(s.nodes[0].camera, 0);
  EXPECT_EQ(s.nodes[1].camera, -1);
  expect_vec_near(c.eye, glm::vec3(0, 1, 5));
  expect_vec_near(c.target, glm::vec3(-1, 1, 5));
  expect_vec_near(c.up, glm::vec3(0, 1, 0));
  EXPECT_NEAR(c.yfov_deg, 0.8f * 180.0f / 3.14159265f, 1e-4f);
  EXPECT_FLOAT_EQ(c.znear, 0.1f);
  EXPECT_FLOAT_EQ(c.zfar, 100.0f);
  bool warned = false;
  for (const std::string& w : r.warnings) warned |= w.find("orthographic") != std::string::npos;
  EXPECT_TRUE(warned);
}

TEST(GltfFeatures, AnimationChannelsAreRead) {
  GltfBuilder b;
  const int node = b.add_node({{"mesh", b.add_quad_mesh()}});
  const int times = b.add_floats({0.0f, 1.0f, 2.5f}, "SCALAR", 1);
  const int moves = b.add_floats({0, 0, 0, 1, 0, 0, 1, 2, 0}, "VEC3", 3);
  const int turns = b.add_floats({0, 0, 0, 1, 0, 1, 0, 0, 0, 0, 1, 0}, "VEC4", 4);
  std::vector<float> cubic(9 * 3);
  for (std::size_t i = 0; i < cubic.size(); ++i) cubic[i] = float(i);
  const int sizes = b.add_floats(cubic, "VEC3", 3);
  const int weights = b.add_floats({0, 1, 0}, "SCALAR", 1);
  b.push("animations", {{"name", "move"},
                        {"samplers",
                         {{{"input", times}, {"output", moves}},
                          {{"input", times}, {"output", turns}, {"interpolation", "STEP"}},
                          {{"input", times}, {"output", sizes}, {"interpolation", "CUBICSPLINE"}},
                          {{"input", times}, {"output", weights}}}},
                        {"channels",
                         {{{"sampler", 0}, {"target", {{"node", node}, {"path", "translation"}}}},
                          {{"sampler", 1}, {"target", {{"node", node}, {"path", "rotation"}}}},
                          {{"sampler", 2}, {"target", {{"node", node}, {"path", "scale"}}}},
                          {{"sampler", 3}, {"target", {{"node", node}, {"path", "weights"}}}}}}});
  Scene s;
  const GltfResult r = load(b.glb(), s);
  ASSERT_TRUE(r.ok) << r.error;
  ASSERT_EQ(s.animations.size(), 1u);
  const Animation& a = s.animations[0];
  EXPECT_EQ(a.name, "move");
  EXPECT_FLOAT_EQ(a.duration, 2.5f);
  ASSERT_EQ(a.channels.size(), 3u);  // weights skipped
  EXPECT_EQ(a.channels[0].path, AnimationChannel::Path::translation);
  EXPECT_EQ(a.channels[0].interpolation, AnimationChannel::Interpolation::linear);
  EXPECT_EQ(a.channels[0].node, node);
  ASSERT_EQ(a.channels[0].times.size(), 3u);
  ASSERT_EQ(a.channels[0].values.size(), 3u);
  EXPECT_FLOAT_EQ(a.channels[0].values[2].y, 2.0f);
  EXPECT_EQ(a.channels[1].path, AnimationChannel::Path::rotation);
  EXPECT_EQ(a.channels[1].interpolation, AnimationChannel::Interpolation::step);
  EXPECT_FLOAT_EQ(a.channels[1].values[1].y, 1.0f);  // (x, y, z, w) order kept
  EXPECT_FLOAT_EQ(a.channels[1].values[0].w, 1.0f);
  EXPECT_EQ(a.channels[2].interpolation, AnimationChannel::Interpolation::cubic_spline);
  EXPECT_EQ(a.channels[2].values.size(), 9u);
  EXPECT_FLOAT_EQ(a.channels[2].values[8].z, 26.0f);
}

TEST(GltfFeatures, NonIndexedWithoutNormalsGetsFlatNormals) {
  GltfBuilder b;
  // Two triangles of a folded sheet: one in z=0, one in x=0.
  const int pos = b.add_floats({0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1}, "VEC3", 3);
  b.add_node({{"mesh", b.add_mesh({{"POSITION", pos}})}});
  Scene s;
  const GltfResult r = load(b.gltf(), s);
  ASSERT_TRUE(r.ok) << r.error;
  ASSERT_EQ(s.triangle_count(), 2u);
  ASSERT_EQ(s.vertices.size(), 6u);
  for (int k = 0; k < 3; ++k)
    expect_vec_near(s.vertices[std::size_t(k)].normal, glm::vec3(0, 0, 1));
  for (int k = 3; k < 6; ++k)
    expect_vec_near(s.vertices[std::size_t(k)].normal, glm::vec3(1, 0, 0));
}

TEST(GltfFeatures, StripsAndFansBecomeTriangleLists) {
  GltfBuilder b;
  const int pos = b.add_floats({0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0, 0, 2, 0}, "VEC3", 3);
  const int nrm = b.add_floats({0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1}, "VEC3", 3);
  const int strip = b.add_mesh({{"POSITION", pos}, {"NORMAL", nrm}}, -1, -1, 5);
  const int fan =
      b.add_mesh({{"POSITION", pos}, {"NORMAL", nrm}}, b.add_indices_u32({0, 1, 3, 2}), -1, 6);
  const int lines = b.add_mesh({{"POSITION", pos}}, -1, -1, 1);
  b.add_node({{"mesh", strip}});
  b.add_node({{"mesh", fan}});
  b.add_node({{"mesh", lines}});
  Scene s;
  const GltfResult r = load(b.glb(), s);
  ASSERT_TRUE(r.ok) << r.error;
  ASSERT_EQ(s.primitives.size(), 2u);
  EXPECT_EQ(s.primitives[0].index_count, 9u);  // 5 strip vertices: 3 triangles
  EXPECT_EQ(s.primitives[1].index_count, 6u);  // 4 fan indices: 2 triangles
  // Every strip and fan triangle keeps the front face towards +z.
  for (std::size_t t = 0; t < s.triangle_count(); ++t) {
    expect_vec_near(face_normal(s, t), glm::vec3(0, 0, 1));
  }
  EXPECT_FALSE(r.warnings.empty());  // the lines
}

TEST(GltfFeatures, InterleavedQuantizedAndSparseAccessors) {
  GltfBuilder b;
  // Interleaved float position + normal, 24-byte stride.
  const std::vector<float> inter = {0, 0, 0, 0, 0, 1, 1, 0, 0, 0, 0, 1, 0, 1, 0, 0, 0, 1};
  const int view = b.add_view(inter.data(), inter.size() * 4, 24);
  const int pos = b.add_accessor(view, gltftest::kFloat, 3, "VEC3");
  const int nrm = b.add_accessor(view, gltftest::kFloat, 3, "VEC3", 12);
  // Normalized unsigned-short texture coordinates.
  const std::vector<std::uint16_t> uv16 = {0, 65535, 65535, 0, 32768, 32768};
  const int uv = b.add_accessor(b.add_view(uv16.data(), 12), gltftest::kUShort, 3, "VEC2", 0, true);
  // Sparse: vertex 2 of a copy of the positions moves to z = 5.
  const std::vector<std::uint8_t> sidx = {2, 0, 0, 0};
  const std::vector<float> sval = {0, 1, 5};
  const int iv = b.add_view(sidx.data(), 1);
  const int vv = b.add_view(sval.data(), 12);
  const int sparse_pos = b.add_accessor(view, gltftest::kFloat, 3, "VEC3");
  b.doc["accessors"][std::size_t(sparse_pos)]["sparse"] = {
      {"count", 1},
      {"indices", {{"bufferView", iv}, {"componentType", gltftest::kUByte}}},
      {"values", {{"bufferView", vv}}}};
  b.add_node({{"mesh", b.add_mesh({{"POSITION", pos}, {"NORMAL", nrm}, {"TEXCOORD_0", uv}})}});
  b.add_node({{"mesh", b.add_mesh({{"POSITION", sparse_pos}, {"NORMAL", nrm}})}});
  Scene s;
  const GltfResult r = load(b.glb(), s);
  ASSERT_TRUE(r.ok) << r.error;
  ASSERT_EQ(s.vertices.size(), 6u);
  expect_vec_near(s.vertices[1].position, glm::vec3(1, 0, 0));
  expect_vec_near(s.vertices[1].normal, glm::vec3(0, 0, 1));
  EXPECT_FLOAT_EQ(s.vertices[0].uv.y, 1.0f);
  EXPECT_NEAR(s.vertices[2].uv.x, 32768.0f / 65535.0f, 1e-6f);
  expect_vec_near(s.vertices[5].position, glm::vec3(0, 1, 5));
  expect_vec_near(s.vertices[4].position, glm::vec3(1, 0, 0));
}

TEST(GltfFeatures, IorAndSpecularSetTheDielectricSpecularLevel) {
  // F0 = ((ior - 1) / (ior + 1))^2 x specularFactor x mean(specularColorFactor); 0.04 by default.
  GltfBuilder b;
  b.push("materials", {{"name", "plain"}});
  b.push("materials", {{"name", "no specular"}, {"extensions", {{"KHR_materials_ior", {{"ior", 1.0}}}}}});
  b.push("materials", {{"name", "glass"},
                       {"extensions",
                        {{"KHR_materials_ior", {{"ior", 2.0}}},
                         {"KHR_materials_specular", {{"specularFactor", 0.5}, {"specularColorFactor", {1.0, 0.5, 0.0}}}}}}});
  b.doc["extensionsUsed"] = {"KHR_materials_ior", "KHR_materials_specular"};
  for (int m = 0; m < 3; ++m) b.add_node({{"mesh", b.add_quad_mesh(m)}});
  b.set_scene({0, 1, 2});
  Scene s;
  const GltfResult r = load(b.glb(), s);
  ASSERT_TRUE(r.ok) << r.error;
  ASSERT_EQ(s.materials.size(), 3u);
  EXPECT_NEAR(s.materials[0].dielectric_f0, 0.04f, 1e-6f);
  EXPECT_NEAR(s.materials[1].dielectric_f0, 0.0f, 1e-6f);
  EXPECT_NEAR(s.materials[2].dielectric_f0, (1.0f / 9.0f) * 0.5f * 0.5f, 1e-6f);
  // An ior between 0 and 1 means nothing: the file is refused, naming the material.
  GltfBuilder bad = b;
  bad.doc["materials"][1]["extensions"]["KHR_materials_ior"]["ior"] = 0.5;
  const GltfResult refused = load(bad.glb(), s);
  EXPECT_FALSE(refused.ok);
  EXPECT_NE(refused.error.find("material 1"), std::string::npos) << refused.error;
}

TEST(GltfFeatures, UnsupportedRequiredExtensionsAreListed) {
  GltfBuilder b;
  b.add_node({{"mesh", b.add_quad_mesh()}});
  b.doc["extensionsUsed"] = {"KHR_materials_transmission", "EXT_made_up",
                             "KHR_materials_emissive_strength"};
  b.doc["extensionsRequired"] = {"KHR_materials_transmission", "KHR_materials_emissive_strength",
                                 "EXT_made_up"};
  Scene s;
  const GltfResult r = load(b.glb(), s);
  ASSERT_FALSE(r.ok);
  EXPECT_NE(r.error.find("KHR_materials_transmission"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("EXT_made_up"), std::string::npos) << r.error;
  EXPECT_EQ(r.error.find("KHR_materials_emissive_strength"), std::string::npos) << r.error;
  b.doc["extensionsRequired"] = {"KHR_materials_emissive_strength"};
  EXPECT_TRUE(load(b.glb(), s).ok);
}

TEST(GltfFeatures, DefaultSceneIsChosen) {
  GltfBuilder b;
  const int mesh = b.add_quad_mesh();
  b.add_node({{"mesh", mesh}});
  b.add_node({{"mesh", mesh}, {"translation", {5, 0, 0}}});
  b.doc["scenes"] = {{{"nodes", {0}}}, {{"nodes", {0, 1}}}};
  b.doc["scene"] = 1;
  Scene s;
  ASSERT_TRUE(load(b.glb(), s).ok);
  EXPECT_EQ(s.primitives.size(), 2u);
  b.doc.erase("scene");
  ASSERT_TRUE(load(b.glb(), s).ok);
  EXPECT_EQ(s.primitives.size(), 1u);  // scene 0
}

}  // namespace
}  // namespace arealight
