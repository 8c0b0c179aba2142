// --store DIR over real HTTP: scenes, their lights and light textures survive a restart and load
// lazily; two daemons share one store; ETag / If-Match refuse a lost update (412) with and without
// a store; what an interrupted write leaves is no scene; options come from AREALIGHT_* variables.
#include <gtest/gtest.h>
#include <stdlib.h>

#include <filesystem>
#include <fstream>
#include <regex>

#include "server/daemon/options.h"
#include "support.h"

namespace arealight::test {
namespace {

namespace fs = std::filesystem;

const char* kFrame = R"({"width":64,"height":64,"settings":{"vpls":32}})";

std::string cornell() {
  return read_file(AREALIGHT_SHARED_SCENES "/cornell-box-original/CornellBox-Original.glb");
}

// A fresh directory under the build tree, removed at the end of the test.
struct TempDir {
  fs::path path;
  TempDir() {
    std::string t = std::string(AREALIGHT_BINARY_DIR) + "/tests/store-XXXXXX";
    path = mkdtemp(t.data());
  }
  ~TempDir() { fs::remove_all(path); }
};

std::string render(httplib::Client& c, const std::string& id) {
  auto r = c.Post(("/v1/scenes/" + id + "/render").c_str(), kFrame, "application/json");
  if (!r) return "no answer";
  EXPECT_EQ(r->status, 200) << r->body;
  return r->body;
}

std::vector<std::string> listed_ids(httplib::Client& c) {
  auto r = c.Get("/v1/scenes");
  std::vector<std::string> ids;
  if (!r || r->status != 200) return ids;
  const json body = json::parse(r->body);
  for (const json& s : body["scenes"]) ids.push_back(s["id"]);
  return ids;
}

bool contains(const std::vector<std::string>& v, const std::string& s) {
  return std::find(v.begin(), v.end(), s) != v.end();
}

std::vector<std::string> store_args(const TempDir& dir) { return {"--store", dir.path.string()}; }

TEST(HttpStore, ScenesLightsAndTexturesSurviveARestartAndLoadLazily) {
  TempDir dir;
  std::string before, posted_id;
  std::size_t lights = 0;
  json path;
  {
    DaemonProcess d(store_args(dir));
    ASSERT_TRUE(d.ok()) << "see " << d.log_path();
    auto c = d.client();
    auto r = c->Put("/v1/scenes/room", cornell(), "model/gltf-binary");
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 201) << r->body;
    r = c->Post("/v1/scenes/room/lights",
                R"({"name":"panel","position":[0,1.5,0],"normal":[0,-1,0],"size":[0.4,0.4],)"
                R"("color":[0.2,0.4,1],"strength":6})",
                "application/json");
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 201) << r->body;
    r = c->Put("/v1/scenes/room/lights/panel/texture", solid_png(8, 8, 255, 40, 0), "image/png");
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 200) << r->body;
    r = c->Post("/v1/scenes", cornell(), "model/gltf-binary");
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 201);
    posted_id = json::parse(r->body)["id"];
    lights = json::parse(c->Get("/v1/scenes/room/lights")->body)["lights"].size();
    r = c->Post("/v1/scenes/room/paths",
                R"({"keyframes":[{"time":0,"eye":[0,1,3],"target":[0,1,0]},)"
                R"({"time":2,"eye":[1,1,3],"target":[0,1,0]}]})",
                "application/json");
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 201) << r->body;
    path = json::parse(r->body);
    before = render(*c, "room");
    EXPECT_EQ(d.terminate(), 0);
  }
  ASSERT_EQ(lights, 2u);
  DaemonProcess d(store_args(dir));
  ASSERT_TRUE(d.ok()) << "see " << d.log_path();
  auto c = d.client();
  // Listed from the store before any use loads them.
  auto r = c->Get("/v1/scenes");
  ASSERT_TRUE(r);
  const json list = json::parse(r->body)["scenes"];
  json room;
  for (const json& s : list)
    if (s["id"] == "room") room = s;
  ASSERT_TRUE(room.is_object()) << r->body;
  EXPECT_EQ(room["lights"].size(), 2u) << "the summary holds the light added after the upload";
  EXPECT_TRUE(contains(listed_ids(*c), posted_id));
  std::vector<std::string> errors;
  EXPECT_TRUE(matches_contract("GET", "/v1/scenes", 200, json::parse(r->body), errors))
      << testing::PrintToString(errors);
  const std::string metrics_before = c->Get("/metrics")->body;
  EXPECT_NE(metrics_before.find("arealight_scenes 1\n"), std::string::npos)
      << "only the demo is in memory before a stored scene is used";
  const json panel = json::parse(c->Get("/v1/scenes/room/lights")->body)["lights"][1];
  EXPECT_EQ(panel["name"], "panel");
  ASSERT_TRUE(panel["texture"].is_object()) << "the light texture was kept";
  EXPECT_EQ(panel["texture"]["width"], 8);
  EXPECT_EQ(render(*c, "room"), before) << "the reloaded scene renders the same image";
  // The camera path is kept too, under its id.
  r = c->Get(("/v1/scenes/room/paths/" + path["id"].get<std::string>()).c_str());
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  EXPECT_EQ(json::parse(r->body), path);
  // Deleting removes it from the store too.
  r = c->Delete(("/v1/scenes/" + posted_id).c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 204);
  EXPECT_FALSE(fs::exists(dir.path / "scenes" / posted_id));
}

// The memory budget evicts from memory only: an evicted stored scene is loaded again when used.
TEST(HttpStore, EvictionLeavesTheStoreAlone) {
  TempDir dir;
  DaemonProcess d({"--store", dir.path.string(), "--max-scenes-mb", "1"});
  ASSERT_TRUE(d.ok()) << "see " << d.log_path();
  auto c = d.client();
  // Each scene holds a 400x512 RGBA8 light texture (800 KB): two do not fit in 1 MB.
  for (const char* id : {"first", "second"}) {
    ASSERT_EQ(
        c->Put((std::string("/v1/scenes/") + id).c_str(), cornell(), "model/gltf-binary")->status,
        201);
    auto r = c->Put((std::string("/v1/scenes/") + id + "/lights/0/texture").c_str(),
                    solid_png(400, 512, 200, 100, 50), "image/png");
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 200) << r->body;
  }
  const std::string m = c->Get("/metrics")->body;
  std::smatch ev;
  ASSERT_TRUE(std::regex_search(m, ev, std::regex(R"(arealight_scene_evictions_total (\d+))")));
  EXPECT_GE(std::stoi(ev[1]), 1) << "the first scene left memory";
  auto r = c->Get("/v1/scenes/first/lights");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << "loaded again from the store, not 404 evicted: " << r->body;
  EXPECT_EQ(json::parse(r->body)["lights"][0]["texture"]["width"], 400);
  EXPECT_EQ(c->Get("/v1/scenes/second")->status, 200);
  EXPECT_TRUE(fs::exists(dir.path / "scenes" / "first" / "meta.json"));
  EXPECT_TRUE(fs::exists(dir.path / "scenes" / "second" / "meta.json"));
}

TEST(HttpStore, TwoDaemonsShareOneStore) {
  TempDir dir;
  DaemonProcess a(store_args(dir)), b(store_args(dir));
  ASSERT_TRUE(a.ok() && b.ok()) << "see " << a.log_path() << " and " << b.log_path();
  auto ca = a.client(), cb = b.client();
  auto r = ca->Post("/v1/scenes", cornell(), "model/gltf-binary");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 201);
  const std::string id = json::parse(r->body)["id"];
  const std::string on_a = render(*ca, id);
  EXPECT_EQ(render(*cb, id), on_a) << "b loads a's upload from the store";
  // An edit through b is seen by a, whose copy is older: its ETag on disk moved.
  r = cb->Post(("/v1/scenes/" + id + "/lights").c_str(),
               R"({"position":[0,1.2,0],"size":[0.5,0.5],"color":[0,1,0],"strength":10})",
               "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 201) << r->body;
  const std::string etag = r->get_header_value("ETag");
  r = ca->Get(("/v1/scenes/" + id).c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(json::parse(r->body)["lights"].size(), 2u);
  EXPECT_EQ(r->get_header_value("ETag"), etag);
  EXPECT_NE(render(*ca, id), on_a) << "a renders the green light b added";
  // The built-in demo gives way to a stored scene of that id, on every replica.
  const std::size_t demo_triangles = json::parse(ca->Get("/v1/scenes/demo")->body)["triangles"];
  ASSERT_EQ(cb->Put("/v1/scenes/demo", cornell(), "model/gltf-binary")->status, 200);
  const std::size_t stored_triangles = json::parse(ca->Get("/v1/scenes/demo")->body)["triangles"];
  EXPECT_NE(stored_triangles, demo_triangles);
  EXPECT_EQ(stored_triangles, json::parse(cb->Get("/v1/scenes/demo")->body)["triangles"]);
  r = cb->Delete(("/v1/scenes/" + id).c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 204);
  r = ca->Get(("/v1/scenes/" + id).c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 404) << "deleted through b is gone from a";
}

// The same lost-update guard with the scenes in memory and in a store.
TEST(HttpStore, IfMatchRefusesALostUpdate) {
  TempDir dir;
  for (const bool stored : {false, true}) {
    SCOPED_TRACE(stored ? "--store" : "in memory");
    DaemonProcess d(stored ? store_args(dir) : std::vector<std::string>{});
    ASSERT_TRUE(d.ok()) << "see " << d.log_path();
    auto c = d.client();
    auto r = c->Put("/v1/scenes/shared", cornell(), "model/gltf-binary");
    ASSERT_TRUE(r);
    const std::string v1 = r->get_header_value("ETag");
    ASSERT_TRUE(std::regex_match(v1, std::regex(R"("[A-Za-z0-9_-]{22}")"))) << v1;
    EXPECT_EQ(c->Get("/v1/scenes/shared")->get_header_value("ETag"), v1);
    // Two clients read v1; the first one's change wins, the second one's is refused.
    httplib::Headers at_v1 = {{"If-Match", v1}};
    r = c->Put("/v1/scenes/shared", at_v1, cornell(), "model/gltf-binary");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 200) << r->body;
    const std::string v2 = r->get_header_value("ETag");
    EXPECT_NE(v2, v1);
    r = c->Put("/v1/scenes/shared", at_v1, cornell(), "model/gltf-binary");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 412);
    const json e = json::parse(r->body);
    EXPECT_EQ(e["error"]["code"], "precondition_failed");
    EXPECT_EQ(e["error"]["field"], "If-Match");
    std::vector<std::string> errors;
    EXPECT_TRUE(matches_contract("PUT", "/v1/scenes/{id}", 412, e, errors))
        << testing::PrintToString(errors);
    r = c->Post("/v1/scenes/shared/lights", at_v1, R"({"position":[0,1,0],"size":[1,1]})",
                "application/json");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 412);
    r = c->Put("/v1/scenes/shared/lights/0/texture", at_v1, solid_png(4, 4, 9, 9, 9), "image/png");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 412);
    r = c->Delete("/v1/scenes/shared", at_v1);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 412);
    EXPECT_EQ(json::parse(c->Get("/v1/scenes/shared/lights")->body)["lights"].size(), 1u)
        << "nothing a refused request asked for happened";
    // An edit at the current version passes and moves it; "*" matches any existing scene only.
    r = c->Post("/v1/scenes/shared/lights", {{"If-Match", v2}},
                R"({"position":[0,1,0],"size":[1,1]})", "application/json");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 201) << r->body;
    EXPECT_NE(r->get_header_value("ETag"), v2);
    r = c->Put("/v1/scenes/absent", {{"If-Match", "*"}}, cornell(), "model/gltf-binary");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 412);
    r = c->Delete("/v1/scenes/shared", {{"If-Match", "*"}});
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 204);
  }
}

// A page of an allowed origin can read the version and the replica and send If-Match.
TEST(HttpStore, CorsLetsABrowserReadTheVersionAndSendIfMatch) {
  DaemonProcess d({"--quiet", "--cors", "http://viewer.test"});
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  auto r = c->Get("/v1/scenes/demo", {{"Origin", "http://viewer.test"}});
  ASSERT_TRUE(r);
  const std::string exposed = r->get_header_value("Access-Control-Expose-Headers");
  EXPECT_NE(exposed.find("ETag"), std::string::npos) << exposed;
  EXPECT_NE(exposed.find("X-Arealight-Replica"), std::string::npos) << exposed;
  r = c->Options("/v1/scenes/demo", {{"Origin", "http://viewer.test"},
                                     {"Access-Control-Request-Method", "PUT"},
                                     {"Access-Control-Request-Headers", "if-match"}});
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 204);
  EXPECT_NE(r->get_header_value("Access-Control-Allow-Headers").find("If-Match"),
            std::string::npos);
}

TEST(HttpStore, AnInterruptedWriteLeavesNoScene) {
  TempDir dir;
  {
    DaemonProcess d(store_args(dir));
    ASSERT_TRUE(d.ok());
    ASSERT_EQ(d.client()->Put("/v1/scenes/kept", cornell(), "model/gltf-binary")->status, 201);
  }
  // What a crash mid-upload leaves: a scene folder whose meta.json was never renamed into place,
  // and a half-written temporary file beside a kept scene.
  const fs::path half = dir.path / "scenes" / "half";
  fs::create_directories(half);
  std::ofstream(half / "u-x-0") << cornell().substr(0, 1000);
  std::ofstream(half / "meta.json.tmp") << R"({"id":"half","etag":"x")";
  std::ofstream(dir.path / "scenes" / "kept" / "op-y.tmp") << "{";
  DaemonProcess d(store_args(dir));
  ASSERT_TRUE(d.ok()) << "see " << d.log_path();
  auto c = d.client();
  const auto ids = listed_ids(*c);
  EXPECT_FALSE(contains(ids, "half"));
  EXPECT_TRUE(contains(ids, "kept"));
  EXPECT_EQ(c->Get("/v1/scenes/half")->status, 404);
  EXPECT_FALSE(fs::exists(half)) << "the leftovers are cleared on start";
  EXPECT_FALSE(fs::exists(dir.path / "scenes" / "kept" / "op-y.tmp"));
  EXPECT_EQ(c->Get("/v1/scenes/kept")->status, 200);
}

TEST(HttpStore, AFullStoreAnswers507AndKeepsNothingOfTheUpload) {
  TempDir dir;
  DaemonProcess d({"--store", dir.path.string(), "--max-store-mb", "1"});
  ASSERT_TRUE(d.ok()) << "see " << d.log_path();
  auto c = d.client();
  auto r = c->Put("/v1/scenes/small", cornell(), "model/gltf-binary");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 201) << r->body;
  // The whole upload is kept: a part no URI names counts too.
  httplib::MultipartFormDataItems parts = {
      {"scene", cornell(), "room.glb", "model/gltf-binary"},
      {"padding", std::string(3 << 19, 'x'), "padding.bin", "application/octet-stream"}};
  r = c->Put("/v1/scenes/large", parts);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 507) << r->body;
  const json e = json::parse(r->body);
  EXPECT_EQ(e["error"]["code"], "insufficient_storage");
  EXPECT_NE(e["error"]["message"].get<std::string>().find("--max-store-mb"), std::string::npos);
  EXPECT_EQ(c->Get("/v1/scenes/large")->status, 404);
  EXPECT_FALSE(fs::exists(dir.path / "scenes" / "large"));
  EXPECT_EQ(c->Get("/v1/scenes/small")->status, 200);
}

TEST(HttpStore, OwnersOnDiskAreTokenDigestsNotTokens) {
  TempDir dir;
  const fs::path tokens = dir.path / "tokens";
  std::ofstream(tokens) << "alice-secret-token-0123456789\nbob-secret-token-9876543210\n";
  const fs::path store = dir.path / "store";
  std::vector<std::string> args = {"--store", store.string(), "--tokens", tokens.string()};
  {
    DaemonProcess d(args);
    ASSERT_TRUE(d.ok()) << "see " << d.log_path();
    auto r = d.client()->Put("/v1/scenes/alices",
                             {{"Authorization", "Bearer alice-secret-token-0123456789"}}, cornell(),
                             "model/gltf-binary");
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 201);
  }
  for (const auto& f : fs::recursive_directory_iterator(store)) {
    if (!f.is_regular_file()) continue;
    EXPECT_EQ(read_file(f.path().string()).find("secret-token"), std::string::npos) << f.path();
  }
  DaemonProcess d(args);
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  EXPECT_EQ(c->Get("/v1/scenes/alices", {{"Authorization", "Bearer bob-secret-token-9876543210"}})
                ->status,
            404)
      << "after a restart the stored owner still holds";
  EXPECT_EQ(c->Get("/v1/scenes/alices", {{"Authorization", "Bearer alice-secret-token-0123456789"}})
                ->status,
            200);
}

TEST(HttpStore, MetricsNameTheDeviceTheBuildTheStoreAndDroppedFrames) {
  TempDir dir;
  DaemonProcess d({"--store", dir.path.string(), "--replica", "replica-7"});
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  auto r = c->Put("/v1/scenes/m", cornell(), "model/gltf-binary");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->get_header_value("X-Arealight-Replica"), "replica-7");
  render(*c, "m");
  const std::string m = c->Get("/metrics")->body;
  EXPECT_TRUE(std::regex_search(m, std::regex(R"(arealight_build_info\{version="[0-9.]+",)")));
  // llvmpipe here: a software device, gpu="0".
  EXPECT_TRUE(std::regex_search(
      m, std::regex(R"(arealight_device_info\{[^}]*renderer="[^"]*llvmpipe[^"]*",gpu="0"\} 1)")))
      << m.substr(m.find("arealight_device_info"), 300);
  std::smatch bytes;
  ASSERT_TRUE(std::regex_search(m, bytes, std::regex(R"(arealight_store_bytes (\d+))")));
  EXPECT_GT(std::stoull(bytes[1]), cornell().size()) << "the upload is in the store";
  EXPECT_NE(m.find("arealight_store_scenes 1\n"), std::string::npos);
  EXPECT_TRUE(std::regex_search(m, std::regex(R"(arealight_queue_wait_seconds_count [1-9])")));
  EXPECT_NE(m.find("arealight_frames_dropped_total 0\n"), std::string::npos);
  const json health = json::parse(c->Get("/v1/health")->body);
  EXPECT_EQ(health["replica"], "replica-7");
}

// Environment variables, as containers give configuration; a flag wins over its variable.
TEST(HttpStore, OptionsComeFromTheEnvironment) {
  using daemon::Options;
  auto parse = [](std::vector<std::string> args, Options& o, std::string& error) {
    args.insert(args.begin(), "arealightd");
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    bool help = false;
    return daemon::parse_options(int(argv.size()), argv.data(), o, error, help);
  };
  setenv("AREALIGHT_PORT", "9123", 1);
  setenv("AREALIGHT_STORE", "/var/lib/arealight", 1);
  setenv("AREALIGHT_MAX_UPLOAD_MB", "12", 1);
  setenv("AREALIGHT_ALLOW_HOST", "arealight, localhost", 1);
  setenv("AREALIGHT_QUIET", "true", 1);
  setenv("AREALIGHT_TOKEN", "from-env", 1);
  Options o;
  std::string error;
  ASSERT_TRUE(parse({}, o, error)) << error;
  EXPECT_EQ(o.port, 9123);
  EXPECT_EQ(o.store, "/var/lib/arealight");
  EXPECT_EQ(o.max_upload_mb, 12u);
  EXPECT_EQ(o.hosts, (std::vector<std::string>{"arealight", "localhost"}));
  EXPECT_TRUE(o.quiet);
  EXPECT_EQ(o.token, "from-env");
  Options f;
  ASSERT_TRUE(parse({"--port", "9200", "--allow-host", "example.org"}, f, error)) << error;
  EXPECT_EQ(f.port, 9200);
  EXPECT_EQ(f.hosts, (std::vector<std::string>{"example.org"}));
  setenv("AREALIGHT_PORT", "http", 1);
  Options bad;
  EXPECT_FALSE(parse({}, bad, error));
  EXPECT_NE(error.find("AREALIGHT_PORT"), std::string::npos) << error;
  setenv("AREALIGHT_PORT", "9123", 1);
  setenv("AREALIGHT_QUIET", "maybe", 1);
  EXPECT_FALSE(parse({}, bad, error));
  EXPECT_NE(error.find("AREALIGHT_QUIET"), std::string::npos) << error;
  for (const char* v : {"AREALIGHT_PORT", "AREALIGHT_STORE", "AREALIGHT_MAX_UPLOAD_MB",
                        "AREALIGHT_ALLOW_HOST", "AREALIGHT_QUIET", "AREALIGHT_TOKEN"})
    unsetenv(v);
  EXPECT_EQ(daemon::env_name("--max-client-streams"), "AREALIGHT_MAX_CLIENT_STREAMS");
}

}  // namespace
}  // namespace arealight::test
