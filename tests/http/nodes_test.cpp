// Moving geometry over real HTTP: node animations play by scene time in one-shot renders, path
// streams and live sessions; GET .../nodes lists the nodes with their transforms; PATCH
// .../nodes/{node} moves what a node carries in the next frame of a live session, bumps the ETag,
// refuses bad transforms with a 400 naming the field, and is kept by --store across a restart.
#include <gtest/gtest.h>
#include <stdlib.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <thread>

#include "support.h"

namespace arealight::test {
namespace {

namespace fs = std::filesystem;

struct TempDir {
  fs::path path;
  TempDir() {
    std::string t = std::string(AREALIGHT_BINARY_DIR) + "/tests/nodes-XXXXXX";
    path = mkdtemp(t.data());
  }
  ~TempDir() { fs::remove_all(path); }
};

json find_named(const json& nodes, const std::string& name) {
  for (const json& n : nodes)
    if (n["name"] == name) return n;
  return nullptr;
}

std::string patch(httplib::Client& c, const std::string& path, const std::string& body,
                  int& status) {
  auto r = c.Patch(path.c_str(), body, "application/json");
  status = r ? r->status : -1;
  return r ? r->body : "";
}

TEST(HttpNodes, APatchedNodeMovesInTheNextFrameOfALiveSession) {
  DaemonProcess d({"--quiet"});
  ASSERT_TRUE(d.ok()) << "see " << d.log_path();
  auto c = d.client();
  auto r = c->Get("/v1/scenes/demo/nodes");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  const json nodes = json::parse(r->body);
  std::vector<std::string> errors;
  EXPECT_TRUE(matches_contract("GET", "/v1/scenes/{id}/nodes", 200, nodes, errors))
      << testing::PrintToString(errors);
  const json box = find_named(nodes["nodes"], "moving_box");
  ASSERT_TRUE(box.is_object()) << r->body;
  EXPECT_TRUE(box["animated"].get<bool>());
  EXPECT_FALSE(box["placed"].get<bool>());
  EXPECT_EQ(box["primitives"], 1);
  const std::string etag = c->Get("/v1/scenes/demo")->get_header_value("ETag");

  // A still session (animate: false): the only new frame is the one the PATCH causes.
  auto s = c->Post("/v1/scenes/demo/sessions",
                   R"({"width":64,"height":64,"settings":{"vpls":16},"animate":false})",
                   "application/json");
  ASSERT_EQ(s->status, 201) << s->body;
  const json session = json::parse(s->body);
  EXPECT_FALSE(session["animate"].get<bool>());
  StreamViewer viewer(d, session["stream"].get<std::string>() + "?max_frames=2");
  EXPECT_TRUE(viewer.wait_for(1));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_EQ(viewer.parts(), 1) << "a still scene renders no new frame";
  // The box moves to the middle of the floor, in front of the camera.
  int status = 0;
  const std::string placed = patch(*c, "/v1/scenes/demo/nodes/moving_box",
                                   R"({"translation":[0.0,0.0,0.6],"scale":[3,3,3]})", status);
  ASSERT_EQ(status, 200) << placed;
  const json pj = json::parse(placed);
  EXPECT_TRUE(matches_contract("PATCH", "/v1/scenes/{id}/nodes/{node}", 200, pj, errors))
      << testing::PrintToString(errors);
  EXPECT_TRUE(pj["placed"].get<bool>());
  EXPECT_FLOAT_EQ(pj["translation"][2].get<float>(), 0.6f);
  EXPECT_FLOAT_EQ(pj["world"][12].get<float>(), 0.0f);
  EXPECT_NE(c->Get("/v1/scenes/demo")->get_header_value("ETag"), etag) << "an edit: a new version";
  EXPECT_TRUE(viewer.wait_for(2)) << "the PATCH renders the session again";
  const auto all = viewer.finish();
  ASSERT_EQ(all.size(), 2u);
  EXPECT_GT(mean_abs_diff(decode(all[0].body), decode(all[1].body)), 1.0) << "the box moved";

  // By index too, and back to the file's transform with reset.
  EXPECT_EQ(
      json::parse(patch(*c, "/v1/scenes/demo/nodes/" + std::to_string(box["index"].get<int>()),
                        R"({"reset":true})", status))["placed"],
      false);
  EXPECT_EQ(status, 200);
}

TEST(HttpNodes, AnimationsPlayByTimeInRendersPathsAndSessions) {
  DaemonProcess& d = shared_daemon();
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  auto at = [&](double t) {
    auto r = c->Post(
        "/v1/scenes/demo/render",
        R"({"width":64,"height":64,"settings":{"vpls":16},"time":)" + std::to_string(t) + "}",
        "application/json");
    EXPECT_TRUE(r && r->status == 200);
    return r ? r->body : std::string();
  };
  // The demo's box slides for 6 s and back by 12 s, then loops.
  const std::string t0 = at(0.0), t6 = at(6.0), t12 = at(12.0);
  EXPECT_GT(mean_abs_diff(decode(t0), decode(t6)), 0.3) << "the box moved by time 6";
  EXPECT_EQ(t0, t12) << "back at its start, byte for byte";
  // A path with a still camera: only the box moves from frame to frame.
  auto p = c->Post("/v1/scenes/demo/paths",
                   R"({"keyframes":[{"time":0,"eye":[0.35,1.05,3.3],"target":[0,0.9,0]},)"
                   R"({"time":6,"eye":[0.35,1.05,3.3],"target":[0,0.9,0]}]})",
                   "application/json");
  ASSERT_EQ(p->status, 201) << p->body;
  auto r = c->Get(
      (json::parse(p->body)["stream"].get<std::string>() + "?fps=0.5&size=64x64&vpls=16").c_str());
  ASSERT_EQ(r->status, 200);
  const auto frames = parse_multipart(r->body, "arealightframe");
  ASSERT_EQ(frames.size(), 4u);  // t = 0, 2, 4, 6
  EXPECT_GT(mean_abs_diff(decode(frames.front().body), decode(frames.back().body)), 0.3);
  // A live session on an animated scene keeps sending frames with nothing changed by a client.
  auto s = c->Post("/v1/scenes/demo/sessions", R"({"width":32,"height":32,"settings":{"vpls":8}})",
                   "application/json");
  ASSERT_EQ(s->status, 201) << s->body;
  const json session = json::parse(s->body);
  EXPECT_TRUE(session["animate"].get<bool>());
  auto live = c->Get((session["stream"].get<std::string>() + "?max_frames=3").c_str());
  ASSERT_EQ(live->status, 200);
  const auto parts = parse_multipart(live->body, "arealightframe");
  ASSERT_EQ(parts.size(), 3u);
  EXPECT_LT(std::stod(parts[0].headers.at("x-scene-time")),
            std::stod(parts[2].headers.at("x-scene-time")));
  EXPECT_EQ(
      c->Delete(("/v1/scenes/demo/sessions/" + session["id"].get<std::string>()).c_str())->status,
      204);
}

TEST(HttpNodes, BadPlacementsAre400sNamingTheField) {
  DaemonProcess& d = shared_daemon();
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  struct Case {
    const char* body;
    const char* field;
  };
  const Case cases[] = {
      {R"({"translation":[1,2]})", "translation"},
      {R"({"translation":[1,2,1e9]})", "translation"},
      {R"({"scale":[1,"x",1]})", "scale"},
      {R"({"rotation":[0,0,0,0]})", "rotation"},
      {R"({"matrix":[1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0]})", "matrix"},
      {R"({"matrix":[1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,2]})", "matrix"},
      {R"({"matrix":[1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1], "translation":[0,0,0]})", "matrix"},
      {R"({"reset":true,"scale":[1,1,1]})", "reset"},
      {R"({"spin":1})", "spin"},
      {R"({})", "body"},
  };
  for (const Case& k : cases) {
    int status = 0;
    const std::string body = patch(*c, "/v1/scenes/demo/nodes/moving_box", k.body, status);
    EXPECT_EQ(status, 400) << k.body << " -> " << body;
    if (status == 400) {
      EXPECT_EQ(json::parse(body)["error"]["field"], k.field) << k.body;
    }
  }
  int status = 0;
  patch(*c, "/v1/scenes/demo/nodes/no_such_node", R"({"translation":[0,0,0]})", status);
  EXPECT_EQ(status, 404);
  patch(*c, "/v1/scenes/demo/nodes/99999", R"({"translation":[0,0,0]})", status);
  EXPECT_EQ(status, 404);
  // Nothing of the refused edits shows.
  const json box =
      find_named(json::parse(c->Get("/v1/scenes/demo/nodes")->body)["nodes"], "moving_box");
  EXPECT_FALSE(box["placed"].get<bool>());
}

TEST(HttpNodes, APlacementSurvivesARestartWithTheStore) {
  TempDir dir;
  const std::string frame = R"({"width":64,"height":64,"settings":{"vpls":32}})";
  std::string before;
  {
    DaemonProcess d({"--store", dir.path.string()});
    ASSERT_TRUE(d.ok()) << "see " << d.log_path();
    auto c = d.client();
    auto r =
        c->Put("/v1/scenes/room",
               read_file(AREALIGHT_SHARED_SCENES "/cornell-box-original/CornellBox-Original.glb"),
               "model/gltf-binary");
    ASSERT_EQ(r->status, 201) << r->body;
    const std::string unmoved = c->Post("/v1/scenes/room/render", frame, "application/json")->body;
    int status = 0;
    // Two placements of node 0: only the last is kept and replayed.
    patch(*c, "/v1/scenes/room/nodes/0", R"({"translation":[5,0,0]})", status);
    ASSERT_EQ(status, 200);
    patch(*c, "/v1/scenes/room/nodes/0", R"({"translation":[0.3,0.1,0]})", status);
    ASSERT_EQ(status, 200);
    r = c->Post("/v1/scenes/room/render", frame, "application/json");
    ASSERT_EQ(r->status, 200);
    before = r->body;
    EXPECT_NE(before, unmoved) << "the placed box renders elsewhere";
    EXPECT_EQ(d.terminate(), 0);
  }
  DaemonProcess d({"--store", dir.path.string()});
  ASSERT_TRUE(d.ok()) << "see " << d.log_path();
  auto c = d.client();
  auto r = c->Get("/v1/scenes/room/nodes");
  ASSERT_EQ(r->status, 200) << r->body;
  const json node = json::parse(r->body)["nodes"][0];
  EXPECT_TRUE(node["placed"].get<bool>());
  EXPECT_FLOAT_EQ(node["translation"][0].get<float>(), 0.3f);
  EXPECT_FLOAT_EQ(node["translation"][1].get<float>(), 0.1f);
  r = c->Post("/v1/scenes/room/render", frame, "application/json");
  ASSERT_EQ(r->status, 200);
  EXPECT_EQ(r->body, before) << "the reloaded scene renders the placed box";
}

}  // namespace
}  // namespace arealight::test
