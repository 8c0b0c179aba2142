// glTF as exporters ship it: punctual lights, alpha modes, texture transforms, second uv sets,
// vertex colours, samplers, normal and occlusion textures, tangents, and the warnings for what is
// skipped. Documents are built in code.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include "renderer/image/image.h"
#include "renderer/scene/draco_header.h"
#include "renderer/scene/gltf.h"
#include "unit/compressed_builder.h"
#include "unit/gltf_builder.h"

#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define AREALIGHT_TEST_HAS_ASAN 1
#endif
#endif
#ifndef AREALIGHT_TEST_HAS_ASAN
#define AREALIGHT_TEST_HAS_ASAN 0
#endif

namespace arealight {
namespace {

using gltftest::GltfBuilder;
using nlohmann::json;

GltfResult load(const std::vector<std::uint8_t>& bytes, Scene& s) {
  return load_gltf(bytes.data(), bytes.size(), {}, "generated", s);
}

bool has_warning(const GltfResult& r, const std::string& a, const std::string& b = "") {
  for (const std::string& w : r.warnings) {
    if (w.find(a) != std::string::npos && w.find(b) != std::string::npos) return true;
  }
  return false;
}

int add_png(GltfBuilder& b, int w, int h, const std::vector<std::uint8_t>& rgba) {
  Image im = Image::make_u8(w, h);
  im.rgba8 = rgba;
  std::vector<std::uint8_t> png;
  std::string err;
  EXPECT_TRUE(encode_image(im, ImageFormat::png, png, err)) << err;
  const int view = b.add_view(png.data(), png.size());
  return b.push("images", {{"bufferView", view}, {"mimeType", "image/png"}});
}

TEST(GltfExtensions, PunctualLightsArePlacedByTheirNodes) {
  GltfBuilder b;
  b.doc["extensionsUsed"] = {"KHR_lights_punctual"};
  b.doc["extensions"]["KHR_lights_punctual"]["lights"] = {
      {{"type", "point"}, {"name", "bulb"}, {"color", {1.0, 0.5, 0.25}}, {"intensity", 20.0}, {"range", 4.0}},
      {{"type", "spot"}, {"intensity", 5.0}, {"spot", {{"innerConeAngle", 0.2}, {"outerConeAngle", 0.5}}}},
      {{"type", "directional"}, {"intensity", 3.0}}};
  const float h = std::sqrt(0.5f);
  b.add_node({{"mesh", b.add_quad_mesh()}});
  b.add_node({{"translation", {1, 2, 3}}, {"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}});
  // -90 degrees about x: the node's -z (where lights shine) turns to -y.
  b.add_node({{"translation", {0, 4, 0}}, {"rotation", {-h, 0, 0, h}},
              {"extensions", {{"KHR_lights_punctual", {{"light", 1}}}}}});
  b.add_node({{"extensions", {{"KHR_lights_punctual", {{"light", 2}}}}}});
  b.set_scene({0, 1, 2, 3});
  Scene s;
  const GltfResult r = load(b.glb(), s);
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_TRUE(r.ignored_extensions.empty());
  ASSERT_EQ(s.punctual_lights.size(), 3u);
  const PunctualLight& p = s.punctual_lights[0];
  EXPECT_EQ(p.type, PunctualLight::Type::point);
  EXPECT_EQ(p.name, "bulb");
  EXPECT_FLOAT_EQ(p.intensity, 20.0f);
  EXPECT_FLOAT_EQ(p.range, 4.0f);
  EXPECT_FLOAT_EQ(p.color.g, 0.5f);
  EXPECT_NEAR(glm::length(p.position - glm::vec3(1, 2, 3)), 0.0f, 1e-6f);
  const PunctualLight& spot = s.punctual_lights[1];
  EXPECT_EQ(spot.type, PunctualLight::Type::spot);
  EXPECT_FLOAT_EQ(spot.inner_cone, 0.2f);
  EXPECT_FLOAT_EQ(spot.outer_cone, 0.5f);
  EXPECT_NEAR(glm::length(spot.direction - glm::vec3(0, -1, 0)), 0.0f, 1e-5f);
  EXPECT_NEAR(glm::length(spot.position - glm::vec3(0, 4, 0)), 0.0f, 1e-5f);
  EXPECT_EQ(s.punctual_lights[2].type, PunctualLight::Type::directional);
  EXPECT_NEAR(glm::length(s.punctual_lights[2].direction - glm::vec3(0, 0, -1)), 0.0f, 1e-6f);

  // A node naming a light that does not exist, and a cone wider than a hemisphere, are refused.
  GltfBuilder bad = b;
  bad.doc["nodes"][1]["extensions"]["KHR_lights_punctual"]["light"] = 7;
  GltfResult refused = load(bad.glb(), s);
  EXPECT_FALSE(refused.ok);
  EXPECT_NE(refused.error.find("node 1"), std::string::npos) << refused.error;
  bad = b;
  bad.doc["extensions"]["KHR_lights_punctual"]["lights"][1]["spot"]["outerConeAngle"] = 2.0;
  refused = load(bad.glb(), s);
  EXPECT_FALSE(refused.ok);
  EXPECT_NE(refused.error.find("light 1"), std::string::npos) << refused.error;
}

TEST(GltfExtensions, AlphaMaskKeepsItsCutoffAndBlendIsMaskAtHalfWithAWarning) {
  GltfBuilder b;
  b.push("materials", {{"name", "fence"}, {"alphaMode", "MASK"}, {"alphaCutoff", 0.3}});
  b.push("materials", {{"name", "glass"}, {"alphaMode", "BLEND"}});
  b.push("materials", {{"name", "solid"}});
  b.add_node({{"mesh", b.add_quad_mesh(0)}});
  b.set_scene({0});
  Scene s;
  const GltfResult r = load(b.glb(), s);
  ASSERT_TRUE(r.ok) << r.error;
  ASSERT_EQ(s.materials.size(), 3u);
  EXPECT_TRUE(s.materials[0].alpha_mask);
  EXPECT_FLOAT_EQ(s.materials[0].alpha_cutoff, 0.3f);
  EXPECT_TRUE(s.materials[1].alpha_mask);
  EXPECT_FLOAT_EQ(s.materials[1].alpha_cutoff, 0.5f);
  EXPECT_FALSE(s.materials[2].alpha_mask);
  EXPECT_TRUE(has_warning(r, "glass", "BLEND"));
  EXPECT_FALSE(has_warning(r, "fence"));
  b.doc["materials"][0]["alphaMode"] = "CUTOUT";
  const GltfResult refused = load(b.glb(), s);
  EXPECT_FALSE(refused.ok);
  EXPECT_NE(refused.error.find("CUTOUT"), std::string::npos) << refused.error;
}

TEST(GltfExtensions, TextureTransformAndSecondUvSetAreRead) {
  GltfBuilder b;
  b.doc["extensionsUsed"] = {"KHR_texture_transform"};
  b.doc["extensionsRequired"] = {"KHR_texture_transform"};
  const int img = add_png(b, 1, 1, {255, 255, 255, 255});
  b.push("textures", {{"source", img}});
  b.push("materials",
         {{"pbrMetallicRoughness",
           {{"baseColorTexture",
             {{"index", 0},
              {"extensions",
               {{"KHR_texture_transform", {{"offset", {0.25, 0.5}}, {"rotation", 0.3}, {"scale", {2.0, 3.0}}}}}}}},
            {"metallicRoughnessTexture", {{"index", 0}, {"texCoord", 1}}}}},
          {"emissiveTexture",
           {{"index", 0}, {"extensions", {{"KHR_texture_transform", {{"texCoord", 1}}}}}}}});
  const int pos = b.add_floats({0, 0, 0, 1, 0, 0, 1, 1, 0}, "VEC3", 3);
  const int uv0 = b.add_floats({0, 0, 1, 0, 1, 1}, "VEC2", 2);
  const int uv1 = b.add_floats({0.5f, 0.5f, 0.75f, 0.5f, 0.75f, 0.25f}, "VEC2", 2);
  b.add_node({{"mesh", b.add_mesh({{"POSITION", pos}, {"TEXCOORD_0", uv0}, {"TEXCOORD_1", uv1}}, -1, 0)}});
  b.set_scene({0});
  Scene s;
  const GltfResult r = load(b.glb(), s);
  ASSERT_TRUE(r.ok) << r.error;
  const Material& m = s.materials[0];
  EXPECT_EQ(m.base_color_uv.tex_coord, 0);
  EXPECT_EQ(m.metallic_roughness_uv.tex_coord, 1);
  EXPECT_EQ(m.emissive_uv.tex_coord, 1);  // the extension's texCoord overrides the textureInfo's
  // The extension's matrix: translation * rotation * scale on (u, v, 1).
  const float c = std::cos(0.3f), sn = std::sin(0.3f);
  const glm::vec2 uv(0.4f, 0.7f);
  const glm::vec2 scaled(2.0f * uv.x, 3.0f * uv.y);
  const glm::vec2 expected(c * scaled.x - sn * scaled.y + 0.25f, sn * scaled.x + c * scaled.y + 0.5f);
  const glm::vec2 got = glm::vec2(m.base_color_uv.matrix() * glm::vec3(uv, 1.0f));
  EXPECT_NEAR(got.x, expected.x, 1e-5f);
  EXPECT_NEAR(got.y, expected.y, 1e-5f);
  ASSERT_EQ(s.vertices.size(), 3u);
  EXPECT_FLOAT_EQ(s.vertices[2].uv1.x, 0.75f);
  EXPECT_FLOAT_EQ(s.vertices[2].uv1.y, 0.25f);
  EXPECT_FLOAT_EQ(s.vertices[2].uv.x, 1.0f);
  EXPECT_FALSE(has_warning(r, "TEXCOORD"));
  // A third uv set is refused by name.
  b.doc["materials"][0]["pbrMetallicRoughness"]["metallicRoughnessTexture"]["texCoord"] = 2;
  const GltfResult refused = load(b.glb(), s);
  EXPECT_FALSE(refused.ok);
  EXPECT_NE(refused.error.find("TEXCOORD_2"), std::string::npos) << refused.error;
}

TEST(GltfExtensions, VertexColoursAreReadAsLinearRgba) {
  GltfBuilder b;
  const int pos = b.add_floats({0, 0, 0, 1, 0, 0, 1, 1, 0}, "VEC3", 3);
  const std::vector<std::uint8_t> rgb = {255, 0, 0, 0, 0, 255, 0, 0, 51, 102, 255, 0};
  const int view = b.add_view(rgb.data(), rgb.size(), 4);
  const int col = b.add_accessor(view, gltftest::kUByte, 3, "VEC3", 0, true);
  b.add_node({{"mesh", b.add_mesh({{"POSITION", pos}, {"COLOR_0", col}, {"COLOR_1", col}})}});
  b.set_scene({0});
  Scene s;
  const GltfResult r = load(b.glb(), s);
  ASSERT_TRUE(r.ok) << r.error;
  ASSERT_EQ(s.vertices.size(), 3u);
  EXPECT_FLOAT_EQ(s.vertices[0].color.r, 1.0f);
  EXPECT_FLOAT_EQ(s.vertices[0].color.g, 0.0f);
  EXPECT_FLOAT_EQ(s.vertices[2].color.r, 0.2f);
  EXPECT_FLOAT_EQ(s.vertices[2].color.g, 0.4f);
  EXPECT_FLOAT_EQ(s.vertices[2].color.a, 1.0f);  // VEC3: opaque
  EXPECT_TRUE(has_warning(r, "COLOR_1"));
}

TEST(GltfExtensions, SamplersSetWrapPerAxisAndFilters) {
  GltfBuilder b;
  const int img = add_png(b, 1, 1, {255, 255, 255, 255});
  b.push("samplers", {{"wrapS", 33648}, {"wrapT", 33071}, {"magFilter", 9728}, {"minFilter", 9984}});
  b.push("samplers", {{"magFilter", 9729}, {"minFilter", 9729}});
  b.push("textures", {{"source", img}, {"sampler", 0}});
  b.push("textures", {{"source", img}, {"sampler", 1}});
  b.push("materials", {{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}},
                       {"emissiveTexture", {{"index", 1}}}});
  b.add_node({{"mesh", b.add_quad_mesh(0)}});
  b.set_scene({0});
  Scene s;
  const GltfResult r = load(b.glb(), s);
  ASSERT_TRUE(r.ok) << r.error;
  // One image, two samplers: two textures.
  ASSERT_EQ(s.textures.size(), 2u);
  const Texture& t = s.textures[std::size_t(s.materials[0].base_color_texture)];
  EXPECT_EQ(t.wrap_s, Wrap::mirror);
  EXPECT_EQ(t.wrap_t, Wrap::clamp);
  EXPECT_TRUE(t.mag_nearest);
  EXPECT_TRUE(t.min_nearest);
  EXPECT_TRUE(t.min_mipmaps);
  EXPECT_TRUE(t.min_mip_nearest);
  const Texture& u = s.textures[std::size_t(s.materials[0].emissive_texture)];
  EXPECT_EQ(u.wrap_s, Wrap::repeat);
  EXPECT_FALSE(u.mag_nearest);
  EXPECT_FALSE(u.min_mipmaps);
}

TEST(GltfExtensions, NormalAndOcclusionTexturesWithTangentsFromTheFileOrComputed) {
  GltfBuilder b;
  const int img = add_png(b, 1, 1, {128, 128, 255, 255});
  b.push("textures", {{"source", img}});
  b.push("materials", {{"normalTexture", {{"index", 0}, {"scale", 0.5}}},
                       {"occlusionTexture", {{"index", 0}, {"strength", 0.75}}}});
  // The builder's quad: u along +x, v down +y's opposite. Computed tangents run along +u.
  b.add_node({{"mesh", b.add_quad_mesh(0)}});
  const int pos = b.add_floats({0, 0, 0, 1, 0, 0, 1, 1, 0}, "VEC3", 3);
  const int nrm = b.add_floats({0, 0, 1, 0, 0, 1, 0, 0, 1}, "VEC3", 3);
  const int tan = b.add_floats({0, 1, 0, -1, 0, 1, 0, -1, 0, 1, 0, -1}, "VEC4", 4);
  b.add_node({{"mesh", b.add_mesh({{"POSITION", pos}, {"NORMAL", nrm}, {"TANGENT", tan}}, -1, 0)}});
  b.set_scene({0, 1});
  Scene s;
  const GltfResult r = load(b.glb(), s);
  ASSERT_TRUE(r.ok) << r.error;
  const Material& m = s.materials[0];
  EXPECT_GE(m.normal_texture, 0);
  EXPECT_FLOAT_EQ(m.normal_scale, 0.5f);
  EXPECT_GE(m.occlusion_texture, 0);
  EXPECT_FLOAT_EQ(m.occlusion_strength, 0.75f);
  EXPECT_FALSE(s.textures[std::size_t(m.normal_texture)].srgb);
  ASSERT_EQ(s.vertices.size(), 7u);
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(glm::length(glm::vec3(s.vertices[std::size_t(i)].tangent) - glm::vec3(1, 0, 0)), 0.0f, 1e-5f);
    // v grows down the quad (-y), so the bitangent that follows decreasing v is +y = n x t.
    EXPECT_FLOAT_EQ(s.vertices[std::size_t(i)].tangent.w, 1.0f);
  }
  for (int i = 4; i < 7; ++i) {
    EXPECT_NEAR(glm::length(glm::vec3(s.vertices[std::size_t(i)].tangent) - glm::vec3(0, 1, 0)), 0.0f, 1e-5f);
    EXPECT_FLOAT_EQ(s.vertices[std::size_t(i)].tangent.w, -1.0f);
  }
}

TEST(GltfExtensions, SkippedFeaturesAreWarnedAbout) {
  GltfBuilder b;
  b.doc["extensionsUsed"] = {"KHR_texture_basisu", "KHR_materials_clearcoat"};
  b.push("textures", {{"extensions", {{"KHR_texture_basisu", {{"source", 0}}}}}});
  b.push("materials", {{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}});
  const int mesh = b.add_quad_mesh(0);
  const int pos = b.add_floats({0, 0, 0, 1, 0, 0, 1, 1, 0}, "VEC3", 3);
  b.doc["meshes"][std::size_t(mesh)]["primitives"][0]["targets"] = {{{"POSITION", pos}}};
  b.add_node({{"mesh", mesh}});
  b.set_scene({0});
  Scene s;
  const GltfResult r = load(b.gltf(), s);
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_TRUE(has_warning(r, "KTX2"));
  EXPECT_TRUE(has_warning(r, "morph targets"));
  EXPECT_TRUE(has_warning(r, "KHR_materials_clearcoat"));
  EXPECT_EQ(r.ignored_extensions, (std::vector<std::string>{"KHR_texture_basisu", "KHR_materials_clearcoat"}));
}

// Each triangle as its three corners (position, normal, uv) rotated to start at the smallest, and
// the triangles sorted: a mesh's content whatever order an encoder put it in.
std::vector<std::array<float, 24>> canonical_triangles(const Scene& s) {
  std::vector<std::array<float, 24>> out;
  for (std::size_t t = 0; t < s.triangle_count(); ++t) {
    std::array<std::array<float, 8>, 3> c;
    for (int k = 0; k < 3; ++k) {
      const Vertex& v = s.vertices[s.indices[t * 3 + std::size_t(k)]];
      c[std::size_t(k)] = {v.position.x, v.position.y, v.position.z, v.normal.x, v.normal.y, v.normal.z, v.uv.x, v.uv.y};
    }
    const std::size_t first = std::size_t(std::min_element(c.begin(), c.end()) - c.begin());
    std::array<float, 24> tri;
    for (std::size_t k = 0; k < 3; ++k) std::copy(c[(first + k) % 3].begin(), c[(first + k) % 3].end(), tri.begin() + long(k * 8));
    out.push_back(tri);
  }
  std::sort(out.begin(), out.end());
  return out;
}

TEST(GltfCompressed, DracoPrimitiveDecodesToTheTrianglesOfItsUncompressedTwin) {
  const gltftest::Soup soup = gltftest::bumpy_grid(4, -1.0f, 1.0f, -1.0f, 1.0f);
  GltfBuilder plain, packed;
  plain.add_node({{"mesh", gltftest::add_plain(plain, soup)}});
  plain.set_scene({0});
  const int mesh = gltftest::add_draco(packed, soup);
  ASSERT_GE(mesh, 0);
  packed.add_node({{"mesh", mesh}});
  packed.set_scene({0});
  Scene a, b;
  const GltfResult ra = load(plain.glb(), a);
  const GltfResult rb = load(packed.glb(), b);
  ASSERT_TRUE(ra.ok) << ra.error;
  ASSERT_TRUE(rb.ok) << rb.error;  // the extension is required: it is read, not refused
  EXPECT_TRUE(rb.ignored_extensions.empty());
  ASSERT_EQ(b.triangle_count(), 32u);
  EXPECT_LT(b.vertices.size(), a.vertices.size());  // shared corners are welded
  const auto ta = canonical_triangles(a), tb = canonical_triangles(b);
  ASSERT_EQ(ta.size(), tb.size());
  float worst = 0.0f;
  for (std::size_t t = 0; t < ta.size(); ++t)
    for (std::size_t k = 0; k < 24; ++k) worst = std::max(worst, std::abs(ta[t][k] - tb[t][k]));
  EXPECT_LT(worst, 1e-6f);

  // A truncated payload is refused by name, not read.
  GltfBuilder cut = packed;
  const int view = cut.doc["meshes"][0]["primitives"][0]["extensions"]["KHR_draco_mesh_compression"]["bufferView"];
  cut.doc["bufferViews"][std::size_t(view)]["byteLength"] = 12;
  const GltfResult rc = load(cut.glb(), b);
  EXPECT_FALSE(rc.ok);
  EXPECT_NE(rc.error.find("KHR_draco_mesh_compression"), std::string::npos) << rc.error;
  // More points than the accessors declare is refused too.
  GltfBuilder lying = packed;
  for (const auto& [name, accessor] : lying.doc["meshes"][0]["primitives"][0]["attributes"].items()) {
    lying.doc["accessors"][accessor.get<std::size_t>()]["count"] = 3;
  }
  const GltfResult rl = load(lying.glb(), b);
  EXPECT_FALSE(rl.ok);
  EXPECT_NE(rl.error.find("KHR_draco_mesh_compression"), std::string::npos) << rl.error;
}

namespace {

std::vector<std::uint8_t> draco_varint(std::uint32_t v) {
  std::vector<std::uint8_t> out;
  do {
    out.push_back(std::uint8_t((v & 0x7f) | (v >= 0x80 ? 0x80 : 0)));
    v >>= 7;
  } while (v != 0);
  return out;
}

// The payload with its header's two counts (edgebreaker: vertices, faces; sequential: faces,
// points; bitstream 2.2 writes both as varints) replaced.
std::vector<std::uint8_t> patch_draco_counts(const std::vector<std::uint8_t>& bytes, std::uint32_t first,
                                             std::uint32_t second) {
  gltf_detail::DracoHeader h;
  std::string error;
  if (!gltf_detail::read_draco_header(bytes.data(), bytes.size(), h, error)) return {};
  const std::uint32_t a = h.edgebreaker ? h.vertices : h.faces, b = h.edgebreaker ? h.faces : h.points;
  const std::size_t start = h.connectivity_at - draco_varint(a).size() - draco_varint(b).size();
  std::vector<std::uint8_t> out(bytes.begin(), bytes.begin() + std::ptrdiff_t(start));
  for (std::uint32_t v : {first, second}) {
    const std::vector<std::uint8_t> e = draco_varint(v);
    out.insert(out.end(), e.begin(), e.end());
  }
  out.insert(out.end(), bytes.begin() + std::ptrdiff_t(h.connectivity_at), bytes.end());
  return out;
}

// Loads the glb in a forked child whose address space is capped at 512 MB over what it holds: the
// child's exit status is 0 when the load was refused with an error containing `expect`, 1 when it
// loaded, 2 for another error (printed), 3 when an allocation failed. Under ASan (which reserves
// terabytes of shadow) the cap is left off.
int load_capped(const std::vector<std::uint8_t>& glb, const std::string& expect) {
  std::fflush(nullptr);
  const pid_t pid = fork();
  if (pid == 0) {
#if !defined(__SANITIZE_ADDRESS__) && !AREALIGHT_TEST_HAS_ASAN
    long pages = 0;
    if (FILE* f = std::fopen("/proc/self/statm", "r")) {
      if (std::fscanf(f, "%ld", &pages) != 1) pages = 0;
      std::fclose(f);
    }
    const rlim_t cap = rlim_t(pages) * rlim_t(sysconf(_SC_PAGESIZE)) + (rlim_t(512) << 20);
    const rlimit lim{cap, cap};
    setrlimit(RLIMIT_AS, &lim);
#endif
    int code = 2;
    try {
      Scene scene;
      const GltfResult r = load(glb, scene);
      code = r.ok ? 1 : r.error.find(expect) != std::string::npos ? 0 : 2;
      if (code == 2) std::fprintf(stderr, "error: %s\n", r.error.c_str());
    } catch (const std::bad_alloc&) {
      code = 3;
    }
    std::fflush(nullptr);
    _exit(code);
  }
  int status = 0;
  if (pid < 0 || waitpid(pid, &status, 0) != pid) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 100 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
}

std::vector<std::uint8_t> draco_glb(const gltftest::DracoPayload& d) {
  GltfBuilder b;
  b.add_node({{"mesh", gltftest::add_draco_payload(b, d)}});
  b.set_scene({0});
  return b.glb();
}

}  // namespace

TEST(GltfCompressed, DracoHeaderIsReadAsLibdracoWritesIt) {
  const gltftest::Soup soup = gltftest::bumpy_grid(4, -1.0f, 1.0f, -1.0f, 1.0f);
  for (const int method : {draco::MESH_EDGEBREAKER_ENCODING, draco::MESH_SEQUENTIAL_ENCODING}) {
    for (const bool metadata : {false, true}) {
      SCOPED_TRACE(testing::Message() << "method " << method << " metadata " << metadata);
      const gltftest::DracoPayload d = gltftest::encode_draco(soup, method, metadata);
      ASSERT_FALSE(d.bytes.empty());
      gltf_detail::DracoHeader h;
      std::string error;
      ASSERT_TRUE(gltf_detail::read_draco_header(d.bytes.data(), d.bytes.size(), h, error)) << error;
      EXPECT_EQ(h.version_major, 2);
      EXPECT_EQ(h.version_minor, 2);
      EXPECT_EQ(h.edgebreaker, method == draco::MESH_EDGEBREAKER_ENCODING);
      EXPECT_EQ(h.faces, d.faces);
      if (h.edgebreaker) {
        EXPECT_GT(h.vertices, 0u);
        EXPECT_LE(h.vertices, d.points);
      } else {
        EXPECT_EQ(h.points, d.points);
      }
      // The payload still decodes and loads whole, header read first.
      Scene scene;
      const GltfResult r = load(draco_glb(d), scene);
      ASSERT_TRUE(r.ok) << r.error;
      EXPECT_EQ(scene.triangle_count(), d.faces);
    }
  }
  // Bitstream 2.1 wrote a sequential mesh's counts as two u32: the same payload with its header
  // rewritten so is read with the same counts, by us and by libdraco (which still decodes 2.1).
  gltftest::DracoPayload d = gltftest::encode_draco(soup, draco::MESH_SEQUENTIAL_ENCODING);
  gltf_detail::DracoHeader h;
  std::string error;
  ASSERT_TRUE(gltf_detail::read_draco_header(d.bytes.data(), d.bytes.size(), h, error)) << error;
  std::vector<std::uint8_t> v21(d.bytes.begin(), d.bytes.begin() + 11);
  v21[6] = 1;
  for (const std::uint32_t v : {h.faces, h.points})
    for (int k = 0; k < 4; ++k) v21.push_back(std::uint8_t(v >> (8 * k)));
  v21.insert(v21.end(), d.bytes.begin() + std::ptrdiff_t(h.connectivity_at), d.bytes.end());
  d.bytes = v21;
  gltf_detail::DracoHeader h21;
  ASSERT_TRUE(gltf_detail::read_draco_header(d.bytes.data(), d.bytes.size(), h21, error)) << error;
  EXPECT_EQ(h21.version_minor, 1);
  EXPECT_EQ(h21.faces, h.faces);
  EXPECT_EQ(h21.points, h.points);
  EXPECT_EQ(h21.connectivity_at, 19u);
  Scene scene;
  const GltfResult r = load(draco_glb(d), scene);
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_EQ(scene.triangle_count(), d.faces);
}

TEST(GltfCompressed, DracoHeaderClaimingMoreThanTheAccessorsIsRefusedBeforeDecoding) {
  const gltftest::Soup soup = gltftest::bumpy_grid(4, -1.0f, 1.0f, -1.0f, 1.0f);
  const gltftest::DracoPayload eb = gltftest::encode_draco(soup, draco::MESH_EDGEBREAKER_ENCODING);
  const gltftest::DracoPayload seq = gltftest::encode_draco(soup, draco::MESH_SEQUENTIAL_ENCODING);
  ASSERT_FALSE(eb.bytes.empty());
  ASSERT_FALSE(seq.bytes.empty());
  gltf_detail::DracoHeader h;
  std::string error;
  ASSERT_TRUE(gltf_detail::read_draco_header(eb.bytes.data(), eb.bytes.size(), h, error)) << error;
  const std::uint32_t eb_vertices = h.vertices;
  struct Case {
    const char* what;
    gltftest::DracoPayload payload;
    std::string expect;
  };
  std::vector<Case> cases;
  // Edgebreaker: 2^28 faces (a corner table of gigabytes) for the same few vertices...
  cases.push_back({"edgebreaker faces", eb, "header declares 268435456 faces"});
  cases.back().payload.bytes = patch_draco_counts(eb.bytes, eb_vertices, 1u << 28);
  // ... and 2^31 vertices for 2^30 faces.
  cases.push_back({"edgebreaker vertices", eb, "header declares 1073741824 faces and 2147483648 vertices"});
  cases.back().payload.bytes = patch_draco_counts(eb.bytes, 1u << 31, 1u << 30);
  // Sequential: 2^31 points for its 32 faces (compressed indices: no size check applies).
  cases.push_back({"sequential points", seq, "header declares 32 faces and 2147483648 points"});
  cases.back().payload.bytes = patch_draco_counts(seq.bytes, std::uint32_t(seq.faces), 1u << 31);
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    ASSERT_FALSE(c.payload.bytes.empty());
    const std::vector<std::uint8_t> glb = draco_glb(c.payload);
    Scene scene;
    const GltfResult r = load(glb, scene);
    EXPECT_FALSE(r.ok);
    EXPECT_NE(r.error.find("mesh 0 primitive 0 KHR_draco_mesh_compression: Draco: " + c.expect), std::string::npos)
        << r.error;
    // Refused without allocating what the header claims: under a 512 MB cap the child is refused
    // by the same check rather than running out of memory.
    EXPECT_EQ(load_capped(glb, c.expect), 0);
  }
}

TEST(GltfCompressed, DracoHeaderTruncatedMalformedOrUnreadIsRefusedByName) {
  const gltftest::Soup soup = gltftest::bumpy_grid(2, -1.0f, 1.0f, -1.0f, 1.0f);
  for (const int method : {draco::MESH_EDGEBREAKER_ENCODING, draco::MESH_SEQUENTIAL_ENCODING}) {
    for (const bool metadata : {false, true}) {
      SCOPED_TRACE(testing::Message() << "method " << method << " metadata " << metadata);
      const gltftest::DracoPayload d = gltftest::encode_draco(soup, method, metadata);
      gltf_detail::DracoHeader h;
      std::string error;
      ASSERT_TRUE(gltf_detail::read_draco_header(d.bytes.data(), d.bytes.size(), h, error)) << error;
      // Every prefix that stops inside the header (its counts, the sequential connectivity byte).
      const std::size_t end = h.connectivity_at + (h.edgebreaker ? 0 : 1);
      for (std::size_t n = 0; n < end; ++n) {
        EXPECT_FALSE(gltf_detail::read_draco_header(d.bytes.data(), n, h, error)) << n;
        EXPECT_NE(error.find(n < 5 ? "no DRACO magic" : "truncated"), std::string::npos) << n << ": " << error;
      }
      // Through the importer too: a bufferView cut to 12 bytes is refused by this check.
      GltfBuilder cut;
      cut.add_node({{"mesh", gltftest::add_draco_payload(cut, d)}});
      cut.set_scene({0});
      cut.doc["bufferViews"][0]["byteLength"] = 12;
      Scene scene;
      const GltfResult r = load(cut.glb(), scene);
      EXPECT_FALSE(r.ok);
      EXPECT_NE(r.error.find("KHR_draco_mesh_compression: Draco: header is truncated"), std::string::npos) << r.error;
    }
  }
  const gltftest::DracoPayload d = gltftest::encode_draco(soup);
  auto refused = [&](std::size_t at, std::uint8_t value, const std::string& expect) {
    std::vector<std::uint8_t> bytes = d.bytes;
    bytes[at] = value;
    gltf_detail::DracoHeader h;
    std::string error;
    EXPECT_FALSE(gltf_detail::read_draco_header(bytes.data(), bytes.size(), h, error));
    EXPECT_NE(error.find(expect), std::string::npos) << error;
  };
  refused(0, 'd', "no DRACO magic");
  refused(5, 1, "bitstream version 1.2 is not read (versions 2.0 to 2.2 are)");
  refused(6, 3, "bitstream version 2.3 is not read");
  refused(7, 0, "a point cloud, not a triangle mesh");
  refused(8, 2, "unknown encoding method 2");
  refused(11, 7, "unknown edgebreaker traversal 7");
  // A varint longer than five bytes.
  std::vector<std::uint8_t> longer(d.bytes.begin(), d.bytes.begin() + 12);
  longer.insert(longer.end(), {0xff, 0xff, 0xff, 0xff, 0xff, 0x01, 0x00});
  gltf_detail::DracoHeader h;
  std::string error;
  EXPECT_FALSE(gltf_detail::read_draco_header(longer.data(), longer.size(), h, error));
  EXPECT_NE(error.find("truncated or malformed at the count of vertices"), std::string::npos) << error;
  // Metadata nested past the bound: 40 elements, each with no entries and one unnamed child.
  std::vector<std::uint8_t> deep(d.bytes.begin(), d.bytes.begin() + 11);
  deep[9] = 0x00, deep[10] = 0x80;  // the metadata flag
  deep.push_back(0);                // no attribute metadata
  for (int k = 0; k < 40; ++k) deep.insert(deep.end(), {0, 1, 0});
  EXPECT_FALSE(gltf_detail::read_draco_header(deep.data(), deep.size(), h, error));
  EXPECT_NE(error.find("metadata nests deeper than 32"), std::string::npos) << error;
}

TEST(GltfCompressed, MeshoptBufferViewsDecodeToTheTrianglesOfTheirUncompressedTwin) {
  const gltftest::Soup soup = gltftest::bumpy_grid(4, -1.0f, 1.0f, -1.0f, 1.0f);
  GltfBuilder plain, packed;
  plain.add_node({{"mesh", gltftest::add_plain(plain, soup)}});
  plain.set_scene({0});
  packed.add_node({{"mesh", gltftest::add_meshopt(packed, soup)}});
  packed.set_scene({0});
  Scene a, b;
  ASSERT_TRUE(load(plain.glb(), a).ok);
  const GltfResult rb = load(gltftest::meshopt_glb(packed), b);
  ASSERT_TRUE(rb.ok) << rb.error;  // required, and read
  EXPECT_TRUE(rb.ignored_extensions.empty());
  EXPECT_EQ(canonical_triangles(a), canonical_triangles(b));  // lossless: bit for bit

  // Corrupt compressed bytes are refused by name.
  GltfBuilder bad = packed;
  const std::size_t at = bad.doc["bufferViews"][0]["byteOffset"];
  for (std::size_t k = 0; k < 8; ++k) bad.bin[at + k] = 0xFF;
  const GltfResult rc = load(gltftest::meshopt_glb(bad), b);
  EXPECT_FALSE(rc.ok);
  EXPECT_NE(rc.error.find("EXT_meshopt_compression"), std::string::npos) << rc.error;
  // A view claiming more decoded bytes than the limit for the file is refused before decoding.
  GltfBuilder huge = packed;
  for (auto& v : huge.doc["bufferViews"]) {
    if (!v.contains("extensions")) continue;
    v["extensions"]["EXT_meshopt_compression"]["count"] = 40'000'000;
    v["byteLength"] = 40'000'000ull * v["extensions"]["EXT_meshopt_compression"]["byteStride"].get<std::size_t>();
    break;
  }
  const GltfResult rh = load(gltftest::meshopt_glb(huge), b);
  EXPECT_FALSE(rh.ok);
  EXPECT_NE(rh.error.find("limit"), std::string::npos) << rh.error;
}

// A WebP of RGBA8 pixels, encoded in memory by OpenImageIO's WebP writer (lossy colour: 2.4 has
// no lossless switch; its alpha plane is lossless).
std::vector<std::uint8_t> webp(int w, int h, const std::vector<std::uint8_t>& rgba) {
  std::vector<unsigned char> out;
  OIIO::Filesystem::IOVecOutput proxy(out);
  OIIO::ImageSpec spec(w, h, 4, OIIO::TypeDesc::UINT8);
  void* p = &proxy;
  spec.attribute("oiio:ioproxy", OIIO::TypeDesc::PTR, &p);
  spec.attribute("CompressionQuality", 100);
  auto writer = OIIO::ImageOutput::create("t.webp");
  EXPECT_TRUE(writer && writer->open("t.webp", spec) && writer->write_image(OIIO::TypeDesc::UINT8, rgba.data()) &&
              writer->close());
  return {out.begin(), out.end()};
}

TEST(GltfExtensions, WebpTexturesAreReadThroughTheirExtension) {
  GltfBuilder b;
  b.doc["extensionsUsed"] = {"EXT_texture_webp"};
  b.doc["extensionsRequired"] = {"EXT_texture_webp"};
  // One colour (lossy coding keeps a flat colour) over 8x8 texels, the left half cut out (alpha
  // exact: what an alpha mask reads).
  std::vector<std::uint8_t> px;
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 8; ++x) px.insert(px.end(), {200, 100, 50, std::uint8_t(x < 4 ? 0 : 255)});
  const std::vector<std::uint8_t> bytes = webp(8, 8, px);
  ASSERT_GT(bytes.size(), 12u);
  const int img = b.push("images", {{"bufferView", b.add_view(bytes.data(), bytes.size())}, {"mimeType", "image/webp"}});
  b.push("textures", {{"extensions", {{"EXT_texture_webp", {{"source", img}}}}}});
  b.push("materials", {{"alphaMode", "MASK"}, {"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}});
  b.add_node({{"mesh", b.add_quad_mesh(0)}});
  b.set_scene({0});
  Scene s;
  const GltfResult r = load(b.glb(), s);
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_TRUE(r.ignored_extensions.empty());
  ASSERT_EQ(s.materials[0].base_color_texture, 0);
  const Image& im = s.textures[0].image;
  ASSERT_EQ(im.width, 8);
  ASSERT_EQ(im.height, 8);
  for (std::size_t i = 0; i < 64; ++i) {
    EXPECT_EQ(im.rgba8[i * 4 + 3], px[i * 4 + 3]) << "alpha of texel " << i;
    if (px[i * 4 + 3] == 0) continue;
    for (std::size_t k = 0; k < 3; ++k) EXPECT_NEAR(im.rgba8[i * 4 + k], px[i * 4 + k], 3) << "texel " << i;
  }
  // A source that is not an image is refused by name.
  b.doc["textures"][0]["extensions"]["EXT_texture_webp"]["source"] = 5;
  const GltfResult refused = load(b.glb(), s);
  EXPECT_FALSE(refused.ok);
  EXPECT_NE(refused.error.find("EXT_texture_webp"), std::string::npos) << refused.error;
}

}  // namespace
}  // namespace arealight
