// Scenes over real HTTP: every scene in ../shared/scenes, in every accepted upload form, renders.
#include <gtest/gtest.h>

#include "support.h"

namespace arealight::test {
namespace {

struct Upload {
  std::string form;
  std::string content_type;
  std::string body;                       // for glb / gltf+json
  httplib::MultipartFormDataItems parts;  // for multipart
};

// Each shared scene as the three accepted forms, converted in memory from what is on disk.
std::vector<std::pair<std::string, Model>> shared_models() {
  return {
      {"cornell", load_glb(read_file(AREALIGHT_SHARED_SCENES
                                     "/cornell-box-original/CornellBox-Original.glb"))},
      {"emission",
       load_gltf(AREALIGHT_SHARED_SCENES "/emission-strength/14_emission_strength.gltf")},
  };
}

std::vector<Upload> forms(const std::string& name, const Model& m) {
  return {{"glb", "model/gltf-binary", to_glb(m), {}},
          {"gltf-data-uri", "model/gltf+json", to_embedded_gltf(m), {}},
          {"multipart", "", "", to_multipart(m, name)}};
}

httplib::Result put(httplib::Client& c, const std::string& path, const Upload& u) {
  if (u.content_type.empty()) return c.Put(path.c_str(), u.parts);
  return c.Put(path.c_str(), u.body, u.content_type.c_str());
}

TEST(HttpScenes, EverySharedSceneInEveryFormUploadsAndRenders) {
  DaemonProcess& d = shared_daemon();
  ASSERT_TRUE(d.ok()) << "see " << d.log_path();
  auto c = d.client();
  for (const auto& [name, model] : shared_models()) {
    std::size_t triangles = 0;
    for (const Upload& u : forms(name, model)) {
      SCOPED_TRACE(name + " as " + u.form);
      const std::string id = name + "-" + u.form;
      auto r = put(*c, "/v1/scenes/" + id, u);
      ASSERT_TRUE(r);
      ASSERT_EQ(r->status, 201) << r->body;
      const json s = json::parse(r->body);
      std::vector<std::string> errors;
      EXPECT_TRUE(matches_contract("PUT", "/v1/scenes/{id}", 201, s, errors))
          << testing::PrintToString(errors);
      EXPECT_EQ(s["id"], id);
      EXPECT_GT(s["triangles"].get<std::size_t>(), 0u);
      EXPECT_GE(s["lights"].size(), 1u);
      ASSERT_TRUE(s["bounds"]["min"].is_array());
      if (triangles == 0) triangles = s["triangles"];
      EXPECT_EQ(s["triangles"].get<std::size_t>(), triangles) << "every form gives the same scene";

      auto img = c->Post(("/v1/scenes/" + id + "/render").c_str(),
                         R"({"width":80,"height":64,"settings":{"vpls":16}})", "application/json");
      ASSERT_TRUE(img);
      ASSERT_EQ(img->status, 200) << img->body;
      EXPECT_EQ(img->get_header_value("Content-Type"), "image/png");
      const Image im = decode(img->body);
      ASSERT_EQ(im.width, 80);
      ASSERT_EQ(im.height, 64);
      const auto m = mean_rgb(im);
      EXPECT_GT(m[0] + m[1] + m[2], 3 * 4.0) << "a lit scene is not black";
      EXPECT_LT(m[0] + m[1] + m[2], 3 * 250.0) << "nor white everywhere";
    }
  }
}

TEST(HttpScenes, PostPicksAnIdAndListGetDeleteFollow) {
  DaemonProcess& d = shared_daemon();
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  const std::string glb =
      read_file(AREALIGHT_SHARED_SCENES "/cornell-box-original/CornellBox-Original.glb");
  auto r = c->Post("/v1/scenes", glb, "model/gltf-binary");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 201) << r->body;
  const std::string id = json::parse(r->body)["id"];
  EXPECT_EQ(r->get_header_value("Location"), "/v1/scenes/" + id);

  auto list = c->Get("/v1/scenes");
  ASSERT_EQ(list->status, 200);
  const json l = json::parse(list->body);
  std::vector<std::string> errors;
  EXPECT_TRUE(matches_contract("GET", "/v1/scenes", 200, l, errors))
      << testing::PrintToString(errors);
  bool has_demo = false, has_new = false;
  for (const auto& s : l["scenes"]) {
    has_demo = has_demo || s["id"] == "demo";
    has_new = has_new || s["id"] == id;
  }
  EXPECT_TRUE(has_demo) << "the built-in demo scene is served out of the box";
  EXPECT_TRUE(has_new);

  auto g = c->Get(("/v1/scenes/" + id).c_str());
  ASSERT_EQ(g->status, 200);
  EXPECT_TRUE(matches_contract("GET", "/v1/scenes/{id}", 200, json::parse(g->body), errors));
  auto del = c->Delete(("/v1/scenes/" + id).c_str());
  ASSERT_EQ(del->status, 204);
  auto gone = c->Get(("/v1/scenes/" + id).c_str());
  ASSERT_EQ(gone->status, 404);
  EXPECT_TRUE(matches_contract("GET", "/v1/scenes/{id}", 404, json::parse(gone->body), errors));
  EXPECT_TRUE(errors.empty()) << testing::PrintToString(errors);
}

TEST(HttpScenes, ReplacingAnIdAnswers200) {
  DaemonProcess& d = shared_daemon();
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  const std::string glb =
      read_file(AREALIGHT_SHARED_SCENES "/cornell-box-original/CornellBox-Original.glb");
  EXPECT_EQ(c->Put("/v1/scenes/again", glb, "model/gltf-binary")->status, 201);
  EXPECT_EQ(c->Put("/v1/scenes/again", glb, "model/gltf-binary")->status, 200);
}

TEST(HttpScenes, OverBudgetTheLeastRecentlyUsedIsEvictedAndSaysSo) {
  // Each copy of the emission scene is about 0.6 MB: a 1 MB budget holds one.
  DaemonProcess d({"--max-scenes-mb", "1", "--quiet"});
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  const Model m = load_gltf(AREALIGHT_SHARED_SCENES "/emission-strength/14_emission_strength.gltf");
  const std::string glb = to_glb(m);
  ASSERT_EQ(c->Put("/v1/scenes/a", glb, "model/gltf-binary")->status, 201);
  ASSERT_EQ(c->Put("/v1/scenes/b", glb, "model/gltf-binary")->status, 201);
  auto a = c->Get("/v1/scenes/a");
  ASSERT_EQ(a->status, 404);
  const json e = json::parse(a->body);
  EXPECT_EQ(e["error"]["code"], "evicted");
  EXPECT_NE(e["error"]["message"].get<std::string>().find("evicted"), std::string::npos);
  EXPECT_EQ(c->Get("/v1/scenes/b")->status, 200);
  // Uploading it again brings it back.
  EXPECT_EQ(c->Put("/v1/scenes/a", glb, "model/gltf-binary")->status, 201);
  EXPECT_EQ(c->Get("/v1/scenes/a")->status, 200);
}

// A floor of n x n quads (2 n^2 triangles, indexed) under an emissive quad: many triangles, so
// the CPU backend's Embree copy is large beside the scene and its GPU copy.
std::string tessellated_floor(int n) {
  std::vector<float> pos, nrm;
  std::vector<std::uint32_t> idx;
  for (int j = 0; j <= n; ++j) {
    for (int i = 0; i <= n; ++i) {
      pos.insert(pos.end(), {-2.0f + 4.0f * float(i) / float(n), 0.0f,
                             -2.0f + 4.0f * float(j) / float(n)});
      nrm.insert(nrm.end(), {0.0f, 1.0f, 0.0f});
    }
  }
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const std::uint32_t a = std::uint32_t(j * (n + 1) + i), b = a + 1,
                          c = a + std::uint32_t(n + 1), d = c + 1;
      idx.insert(idx.end(), {a, c, b, b, c, d});
    }
  }
  const std::vector<float> lamp = {-0.5f, 2.0f, -0.5f, 0.5f, 2.0f, -0.5f, 0.5f, 2.0f, 0.5f,
                                   -0.5f, 2.0f, -0.5f, 0.5f, 2.0f, 0.5f,  -0.5f, 2.0f, 0.5f};
  const std::vector<float> lamp_n = {0, -1, 0, 0, -1, 0, 0, -1, 0, 0, -1, 0, 0, -1, 0, 0, -1, 0};
  Model m;
  auto append = [&](const void* data, std::size_t bytes) {
    const std::size_t off = m.bin.size();
    m.bin.append(static_cast<const char*>(data), bytes);
    return off;
  };
  const std::size_t verts = pos.size() / 3;
  json views = json::array();
  for (auto [data, bytes] : {std::pair<const void*, std::size_t>{pos.data(), pos.size() * 4},
                             {nrm.data(), nrm.size() * 4},
                             {idx.data(), idx.size() * 4},
                             {lamp.data(), lamp.size() * 4},
                             {lamp_n.data(), lamp_n.size() * 4}}) {
    const std::size_t off = append(data, bytes);
    views.push_back({{"buffer", 0}, {"byteOffset", off}, {"byteLength", bytes}});
  }
  auto accessor = [](int view, std::size_t count, const char* type, int component) {
    return json{{"bufferView", view}, {"componentType", component}, {"count", count},
                {"type", type}};
  };
  json floor_pos = accessor(0, verts, "VEC3", 5126);
  floor_pos["min"] = {-2, 0, -2};
  floor_pos["max"] = {2, 0, 2};
  json lamp_pos = accessor(3, 6, "VEC3", 5126);
  lamp_pos["min"] = {-0.5, 2, -0.5};
  lamp_pos["max"] = {0.5, 2, 0.5};
  m.doc = json::parse(R"({
    "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0, 1]}],
    "nodes": [{"mesh": 0, "name": "floor"}, {"mesh": 1, "name": "lamp"}],
    "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1}, "indices": 2, "material": 0}]},
               {"primitives": [{"attributes": {"POSITION": 3, "NORMAL": 4}, "material": 1}]}],
    "materials": [{"name": "white", "pbrMetallicRoughness": {"metallicFactor": 0}},
                  {"name": "glow", "emissiveFactor": [1, 1, 1]}]
  })");
  m.doc["accessors"] = {floor_pos, accessor(1, verts, "VEC3", 5126),
                        accessor(2, idx.size(), "SCALAR", 5125), lamp_pos,
                        accessor(4, 6, "VEC3", 5126)};
  m.doc["bufferViews"] = views;
  m.doc["buffers"] = json::array({{{"byteLength", m.bin.size()}}});
  return to_glb(m);
}

constexpr const char* kGlFrame = R"({"width":32,"height":32,"settings":{"vpls":16,"backend":"gl"}})";
constexpr const char* kCpuFrame =
    R"({"width":32,"height":32,"settings":{"vpls":16,"backend":"cpu"}})";

// The CPU backend's Embree copy counts in the budget: a budget that holds a small scene beside a
// large one and its GPU copy evicts the small one when the large one's first CPU frame builds the
// Embree copy. The budget is picked from what a first daemon reports for the same scene.
TEST(HttpScenes, TheCpuBackendsEmbreeCopyCountsInTheBudget) {
  const std::string floor = tessellated_floor(200);  // 80000 triangles
  const std::string small =
      read_file(AREALIGHT_SHARED_SCENES "/cornell-box-original/CornellBox-Original.glb");
  std::size_t small_bytes = 0, scene = 0, gpu = 0, rays = 0;
  {
    DaemonProcess probe({"--quiet"});
    ASSERT_TRUE(probe.ok());
    auto c = probe.client();
    auto s = c->Put("/v1/scenes/small", small, "model/gltf-binary");
    ASSERT_EQ(s->status, 201) << s->body;
    small_bytes = json::parse(s->body)["bytes"].get<std::size_t>();
    auto up = c->Put("/v1/scenes/floor", floor, "model/gltf-binary");
    ASSERT_EQ(up->status, 201) << up->body;
    const json before = json::parse(up->body);
    EXPECT_EQ(before["cpu_backend_bytes"], 0);
    ASSERT_EQ(c->Post("/v1/scenes/floor/render", kGlFrame, "application/json")->status, 200);
    const json gl = json::parse(c->Get("/v1/scenes/floor")->body);
    EXPECT_EQ(gl["cpu_backend_bytes"], 0) << "a GL frame builds no Embree copy";
    ASSERT_EQ(c->Post("/v1/scenes/floor/render", kCpuFrame, "application/json")->status, 200);
    const json info = json::parse(c->Get("/v1/scenes/floor")->body);
    scene = info["bytes"].get<std::size_t>();
    gpu = info["gpu_bytes"].get<std::size_t>();
    rays = info["cpu_backend_bytes"].get<std::size_t>();
    std::vector<std::string> errors;
    EXPECT_TRUE(matches_contract("GET", "/v1/scenes/{id}", 200, info, errors))
        << testing::PrintToString(errors);
  }
  // At least the BVH's share for each of the 80000 triangles.
  EXPECT_GE(rays, std::size_t(80000) * 64);
  ASSERT_GT(gpu, 0u);
  const std::size_t mb = std::size_t(1) << 20;
  const std::size_t budget_mb = (small_bytes + scene + gpu + rays / 2) / mb;
  ASSERT_LE(small_bytes + scene + gpu, budget_mb * mb) << "both fit without the Embree copy";
  ASSERT_GT(small_bytes + scene + gpu + rays, budget_mb * mb) << "not with it";

  DaemonProcess d({"--quiet", "--max-scenes-mb", std::to_string(budget_mb)});
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  ASSERT_EQ(c->Put("/v1/scenes/small", small, "model/gltf-binary")->status, 201);
  ASSERT_EQ(c->Put("/v1/scenes/floor", floor, "model/gltf-binary")->status, 201);
  ASSERT_EQ(c->Post("/v1/scenes/floor/render", kGlFrame, "application/json")->status, 200);
  EXPECT_EQ(c->Get("/v1/scenes/small")->status, 200) << "with the GPU copy, both fit";
  ASSERT_EQ(c->Post("/v1/scenes/floor/render", kCpuFrame, "application/json")->status, 200);
  auto gone = c->Get("/v1/scenes/small");
  ASSERT_EQ(gone->status, 404) << gone->body;
  EXPECT_EQ(json::parse(gone->body)["error"]["code"], "evicted");
  const json info = json::parse(c->Get("/v1/scenes/floor")->body);
  EXPECT_EQ(info["cpu_backend_bytes"].get<std::size_t>(), rays);
}

}  // namespace
}  // namespace arealight::test
