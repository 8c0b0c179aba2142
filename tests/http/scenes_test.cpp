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

}  // namespace
}  // namespace arealight::test
