// Broken and hostile glTF files: every one must give an error or a valid scene, never a crash.
// Run under -DAREALIGHT_SANITIZE=ON to check for undefined behaviour as well.
#include <gtest/gtest.h>

#include <functional>
#include <random>

#include "renderer/image/image.h"
#include "renderer/scene/gltf.h"
#include "unit/gltf_builder.h"

namespace arealight {
namespace {

using gltftest::GltfBuilder;
using nlohmann::json;

// A small scene that uses most of what the importer reads: indexed mesh, flat-normal mesh,
// a PNG in a bufferView, materials, a camera, a hierarchy and an animation.
GltfBuilder rich_scene() {
  GltfBuilder b;
  Image im = Image::make_u8(4, 4);
  for (std::size_t i = 0; i < im.rgba8.size(); ++i) im.rgba8[i] = std::uint8_t(i * 9);
  std::vector<std::uint8_t> png;
  std::string err;
  EXPECT_TRUE(encode_image(im, ImageFormat::png, png, err)) << err;
  const int img = b.push(
      "images", {{"bufferView", b.add_view(png.data(), png.size())}, {"mimeType", "image/png"}});
  b.push("textures", {{"source", img}});
  b.push("materials",
         {{"name", "lamp"},
          {"emissiveFactor", {1, 0.5, 0.25}},
          {"emissiveTexture", {{"index", 0}}},
          {"extensions", {{"KHR_materials_emissive_strength", {{"emissiveStrength", 3}}}}}});
  b.push("materials",
         {{"name", "wall"}, {"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}});
  const int quad = b.add_quad_mesh(0);
  const int pos = b.add_floats({0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1}, "VEC3", 3);
  const int flat = b.add_mesh({{"POSITION", pos}}, -1, 1);
  b.push("cameras", {{"type", "perspective"}, {"perspective", {{"yfov", 0.7}, {"znear", 0.05}}}});
  const int c0 = b.add_node({{"mesh", flat}, {"scale", {1, 2, 1}}});
  const int cam = b.add_node({{"camera", 0}, {"translation", {0, 0, 4}}});
  b.add_node({{"mesh", quad}, {"children", {c0, cam}}, {"rotation", {0, 0, 0, 1}}});
  const int t = b.add_floats({0, 1}, "SCALAR", 1);
  const int v = b.add_floats({0, 0, 0, 0, 1, 0}, "VEC3", 3);
  b.push("animations",
         {{"samplers", {{{"input", t}, {"output", v}}}},
          {"channels", {{{"sampler", 0}, {"target", {{"node", 2}, {"path", "translation"}}}}}}});
  b.set_scene({2});
  return b;
}

// The invariants a renderer relies on, for any scene a load accepted.
void expect_valid(const Scene& s) {
  ASSERT_EQ(s.indices.size() % 3, 0u);
  for (std::uint32_t i : s.indices) ASSERT_LT(i, s.vertices.size());
  for (const Primitive& p : s.primitives) {
    ASSERT_EQ(p.index_count % 3, 0u);
    ASSERT_LE(std::size_t(p.first_index) + p.index_count, s.indices.size());
    ASSERT_LT(p.material, int(s.materials.size()));
  }
  for (const Material& m : s.materials) {
    ASSERT_LT(m.base_color_texture, int(s.textures.size()));
    ASSERT_LT(m.emissive_texture, int(s.textures.size()));
    ASSERT_LT(m.metallic_roughness_texture, int(s.textures.size()));
  }
  for (const Texture& t : s.textures) {
    ASSERT_FALSE(t.image.empty());
    ASSERT_EQ(t.image.rgba8.size() + t.image.rgba32f.size(), t.image.pixel_count() * 4);
  }
  for (const Vertex& v : s.vertices) {
    ASSERT_TRUE(std::isfinite(v.position.x) && std::isfinite(v.position.y) &&
                std::isfinite(v.position.z));
    ASSERT_NEAR(glm::length(v.normal), 1.0f, 1e-3f);
  }
  for (const AreaLight& l : s.lights) ASSERT_LT(l.primitive, int(s.primitives.size()));
}

GltfResult load_bytes(const std::vector<std::uint8_t>& bytes, Scene& s) {
  return load_gltf(bytes.data(), bytes.size(), {}, "fuzz", s);
}

void expect_error_or_valid(const std::vector<std::uint8_t>& bytes, const std::string& label) {
  Scene s;
  const GltfResult r = load_bytes(bytes, s);
  if (r.ok) {
    expect_valid(s);
  } else {
    EXPECT_FALSE(r.error.empty()) << label;
    EXPECT_TRUE(s.vertices.empty()) << label;
  }
}

void set_u32(std::vector<std::uint8_t>& d, std::size_t at, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) d[at + std::size_t(i)] = std::uint8_t(v >> (8 * i));
}

TEST(GltfFuzz, RichSceneLoads) {
  const GltfBuilder b = rich_scene();
  for (const auto& bytes : {b.glb(), b.gltf()}) {
    Scene s;
    const GltfResult r = load_bytes(bytes, s);
    ASSERT_TRUE(r.ok) << r.error;
    expect_valid(s);
    EXPECT_EQ(s.triangle_count(), 4u);
    EXPECT_EQ(s.lights.size(), 1u);
    EXPECT_EQ(s.cameras.size(), 1u);
    EXPECT_EQ(s.animations.size(), 1u);
    EXPECT_EQ(s.textures.size(), 1u);
  }
}

TEST(GltfFuzz, TruncatedGlbFailsAtEveryOffset) {
  const auto glb = rich_scene().glb();
  for (std::size_t cut = 0; cut < glb.size(); ++cut) {
    std::vector<std::uint8_t> part(glb.begin(), glb.begin() + std::ptrdiff_t(cut));
    Scene s;
    const GltfResult r = load_bytes(part, s);
    EXPECT_FALSE(r.ok) << "cut at " << cut;
    EXPECT_FALSE(r.error.empty());
    // The same, with the header lengths patched to agree: the parser itself meets the cut.
    if (cut >= 28) {
      set_u32(part, 8, std::uint32_t(cut));
      const std::size_t json_len = glb[12] | std::size_t(glb[13]) << 8;
      if (cut > 20 + json_len + 8) set_u32(part, 20 + json_len, std::uint32_t(cut - 28 - json_len));
      expect_error_or_valid(part, "patched cut " + std::to_string(cut));
    }
  }
}

TEST(GltfFuzz, TruncatedGltfTextFails) {
  const auto gltf = rich_scene().gltf();
  for (std::size_t cut = 0; cut < gltf.size(); cut += 7) {
    std::vector<std::uint8_t> part(gltf.begin(), gltf.begin() + std::ptrdiff_t(cut));
    Scene s;
    EXPECT_FALSE(load_bytes(part, s).ok) << cut;
  }
}

TEST(GltfFuzz, BrokenContainers) {
  const auto glb = rich_scene().glb();
  struct Case {
    const char* name;
    std::function<void(std::vector<std::uint8_t>&)> spoil;
  };
  const Case cases[] = {
      {"bad magic", [](auto& d) { d[0] = 'x'; }},
      {"version 1", [](auto& d) { set_u32(d, 4, 1); }},
      {"length too big", [](auto& d) { set_u32(d, 8, std::uint32_t(d.size() + 4)); }},
      {"length tiny", [](auto& d) { set_u32(d, 8, 12); }},
      {"json chunk too long", [](auto& d) { set_u32(d, 12, std::uint32_t(d.size())); }},
      {"json chunk huge", [](auto& d) { set_u32(d, 12, 0xFFFFFFF0u); }},
      {"json chunk zero", [](auto& d) { set_u32(d, 12, 0); }},
      {"json chunk short", [](auto& d) { set_u32(d, 12, 8); }},
      {"json chunk type", [](auto& d) { set_u32(d, 16, 0x12345678); }},
      {"bin chunk too long",
       [](auto& d) {
         const std::size_t j = d[12] | std::size_t(d[13]) << 8;
         set_u32(d, 20 + j, std::uint32_t(d.size()));
       }},
      {"bin chunk overruns by 8",
       [](auto& d) {
         const std::size_t j = d[12] | std::size_t(d[13]) << 8;
         set_u32(d, 20 + j, std::uint32_t(d.size() - 20 - j));
       }},
      {"bin chunk type",
       [](auto& d) {
         const std::size_t j = d[12] | std::size_t(d[13]) << 8;
         set_u32(d, 24 + j, 0x11111111u);
       }},
      {"bin chunk empty",
       [](auto& d) {
         const std::size_t j = d[12] | std::size_t(d[13]) << 8;
         set_u32(d, 20 + j, 0);
       }},
  };
  for (const Case& c : cases) {
    auto d = glb;
    c.spoil(d);
    Scene s;
    const GltfResult r = load_bytes(d, s);
    EXPECT_FALSE(r.ok) << c.name;
    EXPECT_FALSE(r.error.empty()) << c.name;
  }
  const std::string junk[] = {"",
                              "{",
                              "[]",
                              "null",
                              "{\"asset\":",
                              "{\"asset\":{\"version\":\"2.0\"},}",
                              "\x01\x02\x03",
                              std::string(64, '['),
                              "{\"asset\":{\"version\":2}}"};
  std::vector<std::string> all(std::begin(junk), std::end(junk));
  all.push_back(std::string(200000, '['));  // deep nesting must not exhaust the stack
  all.push_back("{\"asset\":{\"version\":\"2.0\"},\"extras\":" + std::string(100000, '[') + "]}");
  for (const std::string& j : all) {
    Scene s;
    const GltfResult r =
        load_gltf(reinterpret_cast<const std::uint8_t*>(j.data()), j.size(), {}, "junk", s);
    EXPECT_FALSE(r.ok) << j;
  }
}

// JSON-level mutations of a valid document, each with the words its error must contain.
TEST(GltfFuzz, BrokenDocumentsGiveErrorsThatSayWhere) {
  struct Case {
    const char* name;
    std::function<void(json&)> spoil;
    std::vector<std::string> words;
  };
  const Case cases[] = {
      {"indices accessor out of range",
       [](json& d) { d["meshes"][0]["primitives"][0]["indices"] = 99; },
       {"indices"}},
      {"position accessor out of range",
       [](json& d) { d["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = 1000; },
       {"accessor"}},
      {"negative accessor",
       [](json& d) { d["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = -5; },
       {}},
      {"bufferView out of range",
       [](json& d) { d["accessors"][0]["bufferView"] = 42; },
       {"bufferView 42"}},
      {"count beyond bufferView",
       [](json& d) { d["accessors"][1]["count"] = 100; },
       {"accessor 1", "exceeds bufferView"}},
      {"byteOffset beyond bufferView",
       [](json& d) { d["accessors"][1]["byteOffset"] = 1u << 30; },
       {"accessor 1"}},
      {"negative count", [](json& d) { d["accessors"][1]["count"] = -1; }, {}},
      {"huge count", [](json& d) { d["accessors"][1]["count"] = 1e15; }, {}},
      {"count as string", [](json& d) { d["accessors"][1]["count"] = "three"; }, {}},
      {"bufferView beyond buffer",
       [](json& d) { d["bufferViews"][1]["byteLength"] = 1u << 20; },
       {"bufferView 1", "exceeds buffer"}},
      {"bufferView offset beyond buffer",
       [](json& d) { d["bufferViews"][0]["byteOffset"] = 1u << 24; },
       {"bufferView 0"}},
      {"image bufferView beyond buffer",
       [](json& d) { d["bufferViews"][0]["byteLength"] = 1u << 20; },
       {"bufferView 0"}},
      {"image bufferView offset wraps the address space",
       [](json& d) { d["bufferViews"][0]["byteOffset"] = 10000000000000000000ull; },
       {"image 0", "bufferView 0"}},
      {"bufferView names no buffer",
       [](json& d) { d["bufferViews"][1]["buffer"] = 7; },
       {"buffer 7"}},
      {"buffer bigger than BIN", [](json& d) { d["buffers"][0]["byteLength"] = 1u << 30; }, {}},
      {"missing buffers", [](json& d) { d.erase("buffers"); }, {}},
      {"missing bufferViews", [](json& d) { d.erase("bufferViews"); }, {}},
      {"wrong accessor type",
       [](json& d) { d["accessors"][0]["type"] = "VEC2"; },
       {"accessor 0", "components"}},
      {"unknown accessor type", [](json& d) { d["accessors"][1]["type"] = "VEC7"; }, {}},
      {"unknown component type", [](json& d) { d["accessors"][1]["componentType"] = 1234; }, {}},
      {"double component type", [](json& d) { d["accessors"][1]["componentType"] = 5130; }, {}},
      {"float indices", [](json& d) { d["accessors"][3]["componentType"] = 5126; }, {}},
      {"stride too small", [](json& d) { d["bufferViews"][1]["byteStride"] = 4; }, {"byteStride"}},
      {"material out of range",
       [](json& d) { d["meshes"][0]["primitives"][0]["material"] = 9; },
       {"material 9"}},
      {"texture out of range",
       [](json& d) { d["materials"][0]["emissiveTexture"]["index"] = 5; },
       {"texture 5"}},
      {"image out of range", [](json& d) { d["textures"][0]["source"] = 3; }, {}},
      {"mesh out of range", [](json& d) { d["nodes"][0]["mesh"] = 77; }, {"mesh 77"}},
      {"camera out of range", [](json& d) { d["nodes"][1]["camera"] = 4; }, {"camera 4"}},
      {"child out of range",
       [](json& d) {
         d["nodes"][2]["children"] = {0, 50};
       },
       {"child 50"}},
      {"node cycle", [](json& d) { d["nodes"][0]["children"] = {2}; }, {"node"}},
      {"self child", [](json& d) { d["nodes"][0]["children"] = {0}; }, {"node 0"}},
      {"two parents", [](json& d) { d["nodes"][1]["children"] = {0}; }, {"more than one parent"}},
      {"scene node out of range", [](json& d) { d["scenes"][0]["nodes"] = {9}; }, {}},
      {"default scene out of range", [](json& d) { d["scene"] = 3; }, {}},
      {"bad matrix",
       [](json& d) {
         d["nodes"][0]["matrix"] = {1, 2, 3};
       },
       {"node 0", "matrix"}},
      {"bad translation", [](json& d) { d["nodes"][0]["translation"] = {1}; }, {"translation"}},
      {"zero rotation",
       [](json& d) {
         d["nodes"][0]["rotation"] = {0, 0, 0, 0};
       },
       {"rotation"}},
      {"huge scale",
       [](json& d) {
         d["nodes"][0]["scale"] = {1e300, 1, 1};
       },
       {}},
      {"animation sampler out of range",
       [](json& d) { d["animations"][0]["channels"][0]["sampler"] = 4; },
       {"sampler 4"}},
      {"animation node out of range",
       [](json& d) { d["animations"][0]["channels"][0]["target"]["node"] = 40; },
       {"node 40"}},
      {"animation output count",
       [](json& d) { d["animations"][0]["samplers"][0]["interpolation"] = "CUBICSPLINE"; },
       {"animation 0"}},
      {"animation bad interpolation",
       [](json& d) { d["animations"][0]["samplers"][0]["interpolation"] = "SMOOTH"; },
       {"SMOOTH"}},
      {"animation input accessor",
       [](json& d) { d["animations"][0]["samplers"][0]["input"] = 66; },
       {"accessor 66"}},
      {"unsupported required",
       [](json& d) { d["extensionsRequired"] = {"KHR_texture_basisu"}; },
       {"KHR_texture_basisu"}},
      {"unknown mode", [](json& d) { d["meshes"][0]["primitives"][0]["mode"] = 17; }, {"mode 17"}},
      {"no asset", [](json& d) { d.erase("asset"); }, {}},
      {"image without data", [](json& d) { d["images"][0].erase("bufferView"); }, {}},
      {"data uri garbage",
       [](json& d) {
         d["images"][0] = {{"uri", "data:image/png;base64,AAAA"}};
       },
       {"image 0"}},
      {"data uri empty",
       [](json& d) {
         d["images"][0] = {{"uri", "data:image/png;base64,"}};
       },
       {}},
      {"sparse beyond count",
       [](json& d) {
         d["accessors"][1]["sparse"] = {{"count", 9},
                                        {"indices", {{"bufferView", 1}, {"componentType", 5121}}},
                                        {"values", {{"bufferView", 1}}}};
       },
       {"sparse"}},
  };
  const GltfBuilder base = rich_scene();
  // Which accessor is which in rich_scene(): 0 quad positions, 1 uvs, 2 normals, 3 indices.
  ASSERT_EQ(base.doc["accessors"][3]["componentType"], gltftest::kUShort);
  for (const Case& c : cases) {
    for (bool binary : {true, false}) {
      GltfBuilder b = base;
      json d = b.finished_doc(!binary);
      c.spoil(d);
      const std::string text = d.dump();
      const std::vector<std::uint8_t> bytes =
          binary ? GltfBuilder::make_glb(text, b.bin)
                 : std::vector<std::uint8_t>(text.begin(), text.end());
      Scene s;
      const GltfResult r = load_bytes(bytes, s);
      EXPECT_FALSE(r.ok) << c.name << (binary ? " (glb)" : " (gltf)");
      for (const std::string& w : c.words) {
        EXPECT_NE(r.error.find(w), std::string::npos)
            << c.name << ": '" << w << "' not in: " << r.error;
      }
    }
  }
}

TEST(GltfFuzz, IndicesBeyondVertexCount) {
  GltfBuilder b;
  const int pos = b.add_floats({0, 0, 0, 1, 0, 0, 0, 1, 0}, "VEC3", 3);
  b.add_node({{"mesh", b.add_mesh({{"POSITION", pos}}, b.add_indices_u32({0, 1, 3}))}});
  Scene s;
  const GltfResult r = load_bytes(b.glb(), s);
  ASSERT_FALSE(r.ok);
  EXPECT_NE(r.error.find("index 3"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("vertex count 3"), std::string::npos) << r.error;
}

TEST(GltfFuzz, NonFiniteVertexDataIsRefused) {
  GltfBuilder b;
  const float inf = std::numeric_limits<float>::infinity();
  const int pos = b.add_floats({0, 0, 0, inf, 0, 0, 0, 1, 0}, "VEC3", 3);
  b.add_node({{"mesh", b.add_mesh({{"POSITION", pos}})}});
  Scene s;
  const GltfResult r = load_bytes(b.glb(), s);
  ASSERT_FALSE(r.ok);
  EXPECT_NE(r.error.find("finite"), std::string::npos) << r.error;
}

// Random byte flips with a fixed seed: the corpus is the same on every run.
TEST(GltfFuzz, RandomByteFlipCorpus) {
  const GltfBuilder b = rich_scene();
  std::mt19937 rng(20240611);
  int accepted = 0;
  for (const auto& original : {b.glb(), b.gltf()}) {
    for (int m = 0; m < 200; ++m) {
      auto d = original;
      const int flips = 1 + int(rng() % 8);
      for (int f = 0; f < flips; ++f) {
        const std::size_t at = rng() % d.size();
        switch (rng() % 4) {
          case 0:
            d[at] = std::uint8_t(rng());
            break;
          case 1:
            d[at] ^= std::uint8_t(1u << (rng() % 8));
            break;
          case 2:
            d[at] = std::uint8_t("0123456789-e.,:[]{}\""[rng() % 20]);
            break;
          default:
            d[at] = 0xFF;
            break;
        }
      }
      Scene s;
      const GltfResult r = load_bytes(d, s);
      if (r.ok) {
        ++accepted;
        expect_valid(s);
      } else {
        EXPECT_FALSE(r.error.empty());
      }
    }
  }
  // Flips inside binary payloads are often harmless; both outcomes must occur.
  EXPECT_GT(accepted, 0);
  EXPECT_LT(accepted, 400);
}

}  // namespace
}  // namespace arealight

namespace arealight {
namespace {

GltfResult load_text(const std::string& text) {
  Scene s;
  return load_gltf(reinterpret_cast<const std::uint8_t*>(text.data()), text.size(), {}, "hostile",
                   s);
}

// tinygltf parses extras by recursion: 200,000 levels overflowed an HTTP worker's stack.
TEST(GltfHostile, DeepNestingIsRefusedBeforeParsing) {
  const std::string deep = std::string(200000, '[') + std::string(200000, ']');
  const GltfResult r = load_text(R"({"asset":{"version":"2.0","extras":)" + deep + "}}");
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("nesting"), std::string::npos) << r.error;
  // Brackets inside strings are not nesting.
  const std::string in_string = "\"" + std::string(1000, '[') + "\"";
  const GltfResult ok = load_text(R"({"asset":{"version":"2.0","extras":)" + in_string + "}}");
  EXPECT_EQ(ok.error.find("nesting"), std::string::npos) << ok.error;
}

// An accessor without a bufferView is "count zeros": 218 bytes asked for 153 MiB of vertices.
TEST(GltfHostile, ZerosWithoutABufferViewAreBoundedByTheFileSize) {
  const std::string doc =
      R"({"asset":{"version":"2.0"},"accessors":[{"componentType":5126,"count":10000000,)"
      R"("type":"VEC3"}],"meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],)"
      R"("nodes":[{"mesh":0}],"scenes":[{"nodes":[0]}]})";
  const GltfResult r = load_text(doc);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("without a bufferView"), std::string::npos) << r.error;
}

// Every animation channel copies its sampler's keys: many channels on one sampler multiply them.
TEST(GltfHostile, AnimationKeysAreCountedPerChannel) {
  json d = json::parse(
      R"({"asset":{"version":"2.0"},"buffers":[{"byteLength":8,"uri":"data:application/octet-stream;base64,AAAAAAAAgD8="}],)"
      R"("bufferViews":[{"buffer":0,"byteLength":8}],)"
      R"("accessors":[{"bufferView":0,"componentType":5126,"count":2,"type":"SCALAR","min":[0],"max":[1]},)"
      R"({"componentType":5126,"count":2000000,"type":"VEC4"}],)"
      R"("nodes":[{}],"scenes":[{"nodes":[0]}]})");
  json channels = json::array();
  for (int i = 0; i < 100; ++i)
    channels.push_back({{"sampler", 0}, {"target", {{"node", 0}, {"path", "rotation"}}}});
  d["animations"] = json::array({{{"channels", channels},
                                  {"samplers", json::array({{{"input", 0}, {"output", 1}}})}}});
  const GltfResult r = load_text(d.dump());
  EXPECT_FALSE(r.ok);
  EXPECT_TRUE(r.error.find("without a bufferView") != std::string::npos ||
              r.error.find("keyframes need") != std::string::npos)
      << r.error;
}

// Only buffer 0 of a GLB may use its BIN chunk; tinygltf copied it into each buffer without uri.
TEST(GltfHostile, GlbBuffersMayNotShareTheBinChunk) {
  json d = {{"asset", {{"version", "2.0"}}}, {"buffers", json::array()}};
  for (int i = 0; i < 64; ++i) d["buffers"].push_back({{"byteLength", 4}});
  std::string js = d.dump();
  while (js.size() % 4) js += ' ';
  const std::string bin(4, '\0');
  auto u32 = [](std::uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); };
  const std::string glb = "glTF" + u32(2) + u32(std::uint32_t(12 + 8 + js.size() + 8 + bin.size())) +
                          u32(std::uint32_t(js.size())) + "JSON" + js + u32(4) + "BIN" +
                          std::string(1, '\0') + bin;
  const GltfResult r = load_text(glb);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("BIN chunk"), std::string::npos) << r.error;
}

}  // namespace
}  // namespace arealight
