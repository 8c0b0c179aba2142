// Import of the shared sample scenes, and the refusal of URIs that leave the upload.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <set>

#include "renderer/image/image.h"
#include "renderer/scene/gltf.h"
#include "unit/gltf_builder.h"

namespace arealight {
namespace {

using gltftest::GltfBuilder;
using nlohmann::json;

const std::string kScenes = AREALIGHT_SHARED_SCENES;
const std::string kCornell = kScenes + "/cornell-box-original/CornellBox-Original.glb";
const std::string kEmissionDir = kScenes + "/emission-strength";
const std::string kEmission = kEmissionDir + "/14_emission_strength.gltf";

std::vector<std::uint8_t> read_bytes(const std::string& path) {
  std::vector<std::uint8_t> out;
  std::string err;
  EXPECT_TRUE(read_file_bytes(path, out, err)) << err;
  return out;
}

json glb_json(const std::vector<std::uint8_t>& glb) {
  const std::uint32_t len = std::uint32_t(glb[12]) | std::uint32_t(glb[13]) << 8 |
                            std::uint32_t(glb[14]) << 16 | std::uint32_t(glb[15]) << 24;
  return json::parse(glb.begin() + 20, glb.begin() + 20 + len);
}

// What the file itself says, counted independently of the loader: triangles of every mesh
// primitive instanced by the default scene's nodes, and those whose material emits.
struct Expected {
  std::size_t triangles = 0;
  std::size_t emissive_primitives = 0;
  std::set<std::string> emissive_materials;
};

Expected expected_from(const json& j) {
  Expected e;
  std::function<void(int)> visit = [&](int n) {
    const json& node = j["nodes"][std::size_t(n)];
    if (node.contains("mesh")) {
      for (const json& p : j["meshes"][node["mesh"].get<std::size_t>()]["primitives"]) {
        EXPECT_EQ(p.value("mode", 4), 4);
        const std::size_t count =
            p.contains("indices")
                ? j["accessors"][p["indices"].get<std::size_t>()]["count"].get<std::size_t>()
                : j["accessors"][p["attributes"]["POSITION"].get<std::size_t>()]["count"]
                      .get<std::size_t>();
        e.triangles += count / 3;
        if (p.contains("material")) {
          const json& m = j["materials"][p["material"].get<std::size_t>()];
          const json ef = m.value("emissiveFactor", json::array({0, 0, 0}));
          if (ef[0].get<double>() > 0 || ef[1].get<double>() > 0 || ef[2].get<double>() > 0) {
            ++e.emissive_primitives;
            e.emissive_materials.insert(m.value("name", ""));
          }
        }
      }
    }
    for (const json& c : node.value("children", json::array())) visit(c.get<int>());
  };
  for (const json& r : j["scenes"][j.value("scene", 0)]["nodes"]) visit(r.get<int>());
  return e;
}

void expect_lights_match(const Scene& s, const Expected& e) {
  EXPECT_EQ(s.triangle_count(), e.triangles);
  ASSERT_EQ(s.lights.size(), e.emissive_primitives);
  for (const AreaLight& l : s.lights) {
    ASSERT_GE(l.primitive, 0);
    const Primitive& p = s.primitives[std::size_t(l.primitive)];
    ASSERT_GE(p.material, 0);
    const Material& m = s.materials[std::size_t(p.material)];
    EXPECT_TRUE(m.is_emissive()) << m.name;
    EXPECT_TRUE(e.emissive_materials.count(m.name)) << m.name;
    EXPECT_GT(l.area, 0.0f);
  }
  for (const std::uint32_t i : s.indices) ASSERT_LT(i, s.vertices.size());
  for (const Vertex& v : s.vertices) ASSERT_NEAR(glm::length(v.normal), 1.0f, 1e-4f);
}

const Material* material_named(const Scene& s, const std::string& name) {
  for (const Material& m : s.materials) {
    if (m.name == name) return &m;
  }
  return nullptr;
}

TEST(GltfImport, CornellBoxGlb) {
  const auto bytes = read_bytes(kCornell);
  Scene s;
  const GltfResult r = load_gltf(bytes.data(), bytes.size(), {}, "CornellBox-Original.glb", s);
  ASSERT_TRUE(r.ok) << r.error;
  const json j = glb_json(bytes);
  const Expected e = expected_from(j);
  EXPECT_EQ(e.triangles, 32u);  // five quads and the light (2 each), boxes of 12 and 10
  EXPECT_EQ(e.emissive_primitives, 1u);
  expect_lights_match(s, e);
  const Material* light = material_named(s, "light");
  ASSERT_NE(light, nullptr);
  EXPECT_FLOAT_EQ(light->emissive_strength, 17.0f);  // KHR_materials_emissive_strength
  EXPECT_NEAR(light->emissive_factor.g, 0.7058823529411765f, 1e-6f);
  EXPECT_TRUE(light->double_sided);
  EXPECT_EQ(s.primitives.size(), 7u);
  EXPECT_GT(s.bounds.extent().x, 0.5f);
  EXPECT_GT(s.bounds.extent().y, 0.5f);
  EXPECT_GT(s.bounds.extent().z, 0.5f);
}

FileMap emission_files(bool with_png) {
  FileMap files;
  files["14_emission_strength.bin"] = read_bytes(kEmissionDir + "/14_emission_strength.bin");
  if (with_png)
    files["14_emission_strength.png"] = read_bytes(kEmissionDir + "/14_emission_strength.png");
  return files;
}

void check_emission_scene(const Scene& s) {
  std::ifstream f(kEmission);
  const json j = json::parse(f);
  const Expected e = expected_from(j);
  EXPECT_EQ(e.triangles, 18u * 960u);  // 18 spheres of 2880 indices each
  expect_lights_match(s, e);
  EXPECT_EQ(s.lights.size(), 16u);
  const Material* strong = material_named(s, "pbrEmissiveStrength");
  ASSERT_NE(strong, nullptr);
  EXPECT_FLOAT_EQ(strong->emissive_strength, 5.0f);
  const Material* plain = material_named(s, "pbrEmissive");
  ASSERT_NE(plain, nullptr);
  EXPECT_FLOAT_EQ(plain->emissive_strength, 1.0f);
  const Material* textured = material_named(s, "pbrEmissiveStrengthTexture");
  ASSERT_NE(textured, nullptr);
  ASSERT_GE(textured->emissive_texture, 0);
  // One image, used only as an emissive (colour) texture: one sRGB texture.
  ASSERT_EQ(s.textures.size(), 1u);
  EXPECT_TRUE(s.textures[0].srgb);
  EXPECT_EQ(s.textures[0].image.width, 128);
  EXPECT_EQ(s.textures[0].image.height, 128);
  const Material* sg = material_named(s, "SpecGloss");
  ASSERT_NE(sg, nullptr);
  EXPECT_FLOAT_EQ(sg->roughness, 1.0f);  // glossinessFactor 0
  EXPECT_FLOAT_EQ(sg->metallic, 0.0f);
  // 18 nodes 2 apart along x.
  EXPECT_NEAR(s.bounds.max.x - s.bounds.min.x, 34.0f + 2.0f, 1e-3f);
}

TEST(GltfImport, EmissionStrengthGltfWithFileMap) {
  const auto bytes = read_bytes(kEmission);
  Scene s;
  const GltfResult r =
      load_gltf(bytes.data(), bytes.size(), emission_files(true), "14_emission_strength.gltf", s);
  ASSERT_TRUE(r.ok) << r.error;
  check_emission_scene(s);
}

TEST(GltfImport, EmissionStrengthGltfFromFile) {
  Scene s;
  const GltfResult r = load_gltf_file(kEmission, s);
  ASSERT_TRUE(r.ok) << r.error;
  check_emission_scene(s);
  Scene c;
  const GltfResult rc = load_gltf_file(kCornell, c);
  ASSERT_TRUE(rc.ok) << rc.error;
  EXPECT_EQ(c.lights.size(), 1u);
}

TEST(GltfImport, MissingUploadPartIsNamed) {
  const auto bytes = read_bytes(kEmission);
  Scene s;
  GltfResult r = load_gltf(bytes.data(), bytes.size(), emission_files(false), "e.gltf", s);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("14_emission_strength.png"), std::string::npos) << r.error;
  r = load_gltf(bytes.data(), bytes.size(), {}, "e.gltf", s);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("14_emission_strength.bin"), std::string::npos) << r.error;
  EXPECT_TRUE(s.vertices.empty());
}

// --- URIs that point outside the upload -----------------------------------------------------

const char* const kHostileUris[] = {"../../etc/passwd",       "/etc/passwd",
                                    "file:///etc/passwd",     "http://example.com/a.bin",
                                    "..%2F..%2Fetc%2Fpasswd", "sub/../../x.bin"};

std::string passwd_size() {
  std::error_code ec;
  const auto n = std::filesystem::file_size("/etc/passwd", ec);
  return ec ? std::string("no-such-size") : std::to_string(n);
}

void expect_refused(const GltfResult& r, const std::string& uri) {
  EXPECT_FALSE(r.ok) << uri;
  // Named as written, or percent-decoded (tinygltf decodes buffer URIs before asking for them).
  std::string decoded;
  for (std::size_t i = 0; i < uri.size(); ++i) {
    if (uri.compare(i, 3, "%2F") == 0) {
      decoded += '/';
      i += 2;
    } else {
      decoded += uri[i];
    }
  }
  EXPECT_TRUE(r.error.find(uri) != std::string::npos || r.error.find(decoded) != std::string::npos)
      << r.error;
  EXPECT_EQ(r.error.find("root:"), std::string::npos) << r.error;
  const std::string size = passwd_size();
  if (size.size() >= 3) {
    EXPECT_EQ(r.error.find(size), std::string::npos) << r.error;
  }
}

TEST(GltfSecurity, BufferUriOutsideTheUploadIsRefused) {
  for (const char* uri : kHostileUris) {
    json doc = {{"asset", {{"version", "2.0"}}},
                {"buffers", {{{"uri", uri}, {"byteLength", 12}}}},
                {"bufferViews", {{{"buffer", 0}, {"byteLength", 12}}}},
                {"accessors",
                 {{{"bufferView", 0}, {"componentType", 5126}, {"count", 1}, {"type", "VEC3"}}}},
                {"meshes", {{{"primitives", {{{"attributes", {{"POSITION", 0}}}}}}}}},
                {"nodes", {{{"mesh", 0}}}}};
    const std::string text = doc.dump();
    Scene s;
    // Even a part of the upload under that very name may not be used: the name is refused.
    FileMap files;
    files[uri] = std::vector<std::uint8_t>(12, 0);
    for (const FileMap& fm : {FileMap{}, files}) {
      const GltfResult r = load_gltf(reinterpret_cast<const std::uint8_t*>(text.data()),
                                     text.size(), fm, "hostile.gltf", s);
      expect_refused(r, uri);
    }
    // Also from a .glb, whose buffers may name URIs too.
    const auto glb = GltfBuilder::make_glb(text, {});
    const GltfResult r = load_gltf(glb.data(), glb.size(), {}, "hostile.glb", s);
    expect_refused(r, uri);
  }
}

TEST(GltfSecurity, ImageUriOutsideTheUploadIsRefused) {
  for (const char* uri : kHostileUris) {
    GltfBuilder b;
    b.push("images", {{"uri", uri}});
    b.push("textures", {{"source", 0}});
    b.push("materials", {{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}});
    b.add_node({{"mesh", b.add_quad_mesh(0)}});
    b.set_scene({0});
    Scene s;
    const auto gltf = b.gltf();
    expect_refused(load_gltf(gltf.data(), gltf.size(), {}, "img.gltf", s), uri);
    const auto glb = b.glb();
    expect_refused(load_gltf(glb.data(), glb.size(), {}, "img.glb", s), uri);
  }
}

TEST(GltfSecurity, FileLoaderReadsNothingOutsideTheFolder) {
  namespace fs = std::filesystem;
  const fs::path root =
      fs::temp_directory_path() / ("arealight_gltf_" + std::to_string(::getpid()));
  fs::create_directories(root / "scene");
  {
    std::ofstream secret(root / "secret.bin", std::ios::binary);
    secret << std::string(12, '\0');
  }
  std::error_code ec;
  fs::create_symlink(root / "secret.bin", root / "scene" / "link.bin", ec);
  for (const std::string& uri :
       {std::string("../secret.bin"), (root / "secret.bin").string(), std::string("link.bin")}) {
    if (uri == "link.bin" && ec) continue;  // no symlinks here
    json doc = {{"asset", {{"version", "2.0"}}}, {"buffers", {{{"uri", uri}, {"byteLength", 12}}}}};
    {
      std::ofstream f(root / "scene" / "a.gltf");
      f << doc.dump();
    }
    Scene s;
    const GltfResult r = load_gltf_file((root / "scene" / "a.gltf").string(), s);
    EXPECT_FALSE(r.ok) << uri;
    EXPECT_NE(r.error.find(uri), std::string::npos) << r.error;
  }
  fs::remove_all(root);
}

}  // namespace
}  // namespace arealight
