// A camera path from a glTF animation: a small scene made here, with an animated camera node,
// uploaded as .gltf with data: URIs, then streamed.
#include <gtest/gtest.h>

#include <cstring>

#include "support.h"

namespace arealight::test {
namespace {

// A floor, a back wall and an emissive ceiling quad; a camera node that slides along +X.
Model animated_scene() {
  std::vector<float> pos, nrm;
  auto quad = [&](std::array<float, 3> a, std::array<float, 3> b, std::array<float, 3> c,
                  std::array<float, 3> d, std::array<float, 3> n) {
    for (const auto& v : {a, b, c, a, c, d}) {
      pos.insert(pos.end(), v.begin(), v.end());
      nrm.insert(nrm.end(), n.begin(), n.end());
    }
  };
  quad({-2, 0, 2}, {2, 0, 2}, {2, 0, -2}, {-2, 0, -2}, {0, 1, 0});    // floor
  quad({-2, 0, -2}, {2, 0, -2}, {2, 3, -2}, {-2, 3, -2}, {0, 0, 1});  // back wall
  quad({-0.5f, 2.5f, -0.5f}, {-0.5f, 2.5f, 0.5f}, {0.5f, 2.5f, 0.5f}, {0.5f, 2.5f, -0.5f},
       {0, -1, 0});  // light
  const std::vector<float> times = {0.0f, 1.0f};
  const std::vector<float> moves = {-1.0f, 1.2f, 4.0f, 1.0f, 1.2f, 4.0f};
  Model m;
  auto append = [&](const std::vector<float>& v) {
    const std::size_t off = m.bin.size();
    m.bin.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(float));
    return off;
  };
  const std::size_t p_off = append(pos), n_off = append(nrm), t_off = append(times),
                    m_off = append(moves);
  const int verts = int(pos.size() / 3);
  json views = json::array({{{"buffer", 0}, {"byteOffset", p_off}, {"byteLength", pos.size() * 4}},
                            {{"buffer", 0}, {"byteOffset", n_off}, {"byteLength", nrm.size() * 4}},
                            {{"buffer", 0}, {"byteOffset", t_off}, {"byteLength", 8}},
                            {{"buffer", 0}, {"byteOffset", m_off}, {"byteLength", 24}}});
  auto accessor = [](int view, int first, int count, const char* type) {
    return json{{"bufferView", view},
                {"byteOffset", first},
                {"componentType", 5126},
                {"count", count},
                {"type", type}};
  };
  json pos_scene = accessor(0, 0, 12, "VEC3");
  pos_scene["min"] = {-2, 0, -2};
  pos_scene["max"] = {2, 3, 2};
  json pos_light = accessor(0, 12 * 12, 6, "VEC3");
  pos_light["min"] = {-0.5, 2.5, -0.5};
  pos_light["max"] = {0.5, 2.5, 0.5};
  json time_acc = accessor(2, 0, 2, "SCALAR");
  time_acc["min"] = {0.0};
  time_acc["max"] = {1.0};
  (void)verts;
  m.doc = json::parse(R"({
    "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0, 1, 2]}],
    "nodes": [{"mesh": 0, "name": "room"}, {"mesh": 1, "name": "lamp"},
              {"camera": 0, "name": "dolly", "translation": [-1.0, 1.2, 4.0]}],
    "cameras": [{"type": "perspective", "name": "cam",
                 "perspective": {"yfov": 0.8, "znear": 0.05, "zfar": 100, "aspectRatio": 1.0}}],
    "meshes": [{"name": "room", "primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1}, "material": 0}]},
               {"name": "lamp", "primitives": [{"attributes": {"POSITION": 2, "NORMAL": 3}, "material": 1}]}],
    "materials": [{"name": "white", "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.8, 0.8, 1], "metallicFactor": 0}},
                  {"name": "glow", "emissiveFactor": [1, 1, 1],
                   "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 8}}}],
    "extensionsUsed": ["KHR_materials_emissive_strength"],
    "animations": [{"name": "slide", "samplers": [{"input": 4, "output": 5, "interpolation": "LINEAR"}],
                    "channels": [{"sampler": 0, "target": {"node": 2, "path": "translation"}}]}]
  })");
  m.doc["accessors"] = {pos_scene, accessor(1, 0, 12, "VEC3"),
                        pos_light, accessor(1, 12 * 12, 6, "VEC3"),
                        time_acc,  accessor(3, 0, 2, "VEC3")};
  m.doc["bufferViews"] = views;
  m.doc["buffers"] = json::array({{{"byteLength", m.bin.size()}}});
  return m;
}

TEST(HttpAnimation, AGltfCameraAnimationStreamsAsAPath) {
  DaemonProcess& d = shared_daemon();
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  auto up = c->Put("/v1/scenes/animated", to_embedded_gltf(animated_scene()), "model/gltf+json");
  ASSERT_TRUE(up);
  ASSERT_EQ(up->status, 201) << up->body;
  const json s = json::parse(up->body);
  ASSERT_EQ(s["animations"].size(), 1u);
  EXPECT_EQ(s["animations"][0]["name"], "slide");
  EXPECT_EQ(s["animations"][0]["camera"], "cam");
  auto p = c->Post("/v1/scenes/animated/paths", R"({"animation":"slide"})", "application/json");
  ASSERT_EQ(p->status, 201) << p->body;
  const json path = json::parse(p->body);
  EXPECT_NEAR(path["duration"].get<double>(), 1.0, 1e-6);
  auto r = c->Get((path["stream"].get<std::string>() + "?fps=4&size=48x48&vpls=16").c_str());
  ASSERT_EQ(r->status, 200);
  const auto parts = parse_multipart(r->body, "arealightframe");
  ASSERT_EQ(parts.size(), 5u);
  const Image first = decode(parts.front().body), last = decode(parts.back().body);
  ASSERT_EQ(first.width, 48);
  EXPECT_GT(mean_abs_diff(first, last), 1.0) << "the camera slid";
}

}  // namespace
}  // namespace arealight::test
