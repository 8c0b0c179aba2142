// What the web viewer needs from the daemon, over real HTTP: stream parts complete as soon as they
// are sent, importer warnings, GET of paths and sessions, 405 with Allow, CORS-exposed frame
// headers, progressive quality in live sessions, and the viewer's static files.
#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <cmath>
#include <mutex>
#include <thread>

#include "support.h"

namespace arealight::test {
namespace {

const std::string kDelim = "\r\n--arealightframe\r\n";

json post_json(httplib::Client& c, const std::string& path, const std::string& body, int status) {
  auto r = c.Post(path.c_str(), body, "application/json");
  EXPECT_TRUE(r);
  if (!r) return {};
  EXPECT_EQ(r->status, status) << r->body;
  return json::parse(r->body, nullptr, false);
}

// Reads a stream on its own thread and keeps what arrived so far.
struct StreamReader {
  std::mutex mu;
  std::string bytes;
  std::atomic<bool> done{false};
  std::thread thread;
  StreamReader(const DaemonProcess& d, const std::string& url) {
    thread = std::thread([this, &d, url] {
      auto c = d.client();
      c->Get(url.c_str(), [this](const char* data, std::size_t n) {
        std::lock_guard lock(mu);
        bytes.append(data, n);
        return !done.load();
      });
      done = true;
    });
  }
  ~StreamReader() {
    done = true;
    if (thread.joinable()) thread.join();
  }
  std::string get() {
    std::lock_guard lock(mu);
    return bytes;
  }
  // Waits (bounded) until `n` complete parts have arrived.
  std::vector<Part> wait_parts(std::size_t n, int seconds = 60) {
    std::vector<Part> parts;
    for (int i = 0; i < seconds * 20; ++i) {
      parts = parse_multipart(get(), "arealightframe");
      if (parts.size() >= n || done) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return parts;
  }
};

TEST(HttpWeb, PathStreamBytesCloseEachPartRightAfterItsJpeg) {
  DaemonProcess& d = shared_daemon();
  ASSERT_TRUE(d.ok()) << d.log_path();
  auto c = d.client();
  const json path = post_json(*c, "/v1/scenes/demo/paths",
                              R"({"keyframes":[{"time":0,"eye":[0,1,3],"target":[0,0.9,0]},
                                  {"time":1,"eye":[0.5,1,3],"target":[0,0.9,0]}]})",
                              201);
  auto r = c->Get((path["stream"].get<std::string>() + "?fps=2&size=32x32&vpls=8").c_str());
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200);
  const std::string& b = r->body;
  // --b CRLF, then per part: headers CRLF CRLF, JPEG, and at once the delimiter (the last: close).
  ASSERT_EQ(b.rfind("--arealightframe\r\n", 0), 0u) << b.substr(0, 40);
  std::size_t pos = std::string("--arealightframe\r\n").size();
  for (int i = 0; i < 3; ++i) {
    const auto head_end = b.find("\r\n\r\n", pos);
    ASSERT_NE(head_end, std::string::npos);
    const std::string head = b.substr(pos, head_end - pos);
    EXPECT_NE(head.find("X-Frame-Index: " + std::to_string(i)), std::string::npos) << head;
    EXPECT_NE(head.find("X-Quality-Step: 1/1"), std::string::npos) << head;
    const auto cl = head.find("Content-Length: ");
    ASSERT_NE(cl, std::string::npos);
    const std::size_t len = std::stoul(head.substr(cl + 16));
    const std::size_t body = head_end + 4;
    EXPECT_EQ(b.compare(body, 2, "\xff\xd8"), 0) << "a JPEG starts the body";
    EXPECT_EQ(b.compare(body + len - 2, 2, "\xff\xd9"), 0) << "the JPEG ends at Content-Length";
    const std::string after = i < 2 ? kDelim : "\r\n--arealightframe--\r\n";
    EXPECT_EQ(b.compare(body + len, after.size(), after), 0) << "part " << i;
    pos = body + len + after.size();
  }
  EXPECT_EQ(pos, b.size()) << "nothing follows the close delimiter";
}

TEST(HttpWeb, LiveSessionFrameIsFollowedByTheNextPartsHeadersAtOnce) {
  // A session sends nothing more until something changes (animate: false holds the demo's moving
  // box). Chromium shows a part once it has the next part's headers, so the frame is followed at
  // once by the delimiter and a repeat of it.
  DaemonProcess& d = shared_daemon();
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  const json s = post_json(*c, "/v1/scenes/demo/sessions",
                           R"({"width":32,"height":32,"settings":{"vpls":8},"animate":false})", 201);
  StreamReader reader(d, s["stream"].get<std::string>());
  ASSERT_EQ(reader.wait_parts(1).size(), 1u);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const std::string got = reader.get();
  const auto parts = parse_multipart(got, "arealightframe");
  ASSERT_EQ(parts.size(), 1u) << "the repeat is not a frame";
  const std::string& jpeg = parts[0].body;
  const auto first = got.find(jpeg);
  ASSERT_NE(first, std::string::npos);
  const std::string after = got.substr(first + jpeg.size());
  ASSERT_EQ(after.rfind(kDelim, 0), 0u) << "the delimiter follows the JPEG";
  const auto head_end = after.find("\r\n\r\n", kDelim.size());
  ASSERT_NE(head_end, std::string::npos) << "the next part's headers are complete";
  const std::string head = after.substr(kDelim.size(), head_end - kDelim.size());
  EXPECT_NE(head.find("X-Frame-Repeat: 0"), std::string::npos) << head;
  EXPECT_NE(head.find("Content-Type: image/jpeg"), std::string::npos) << head;
  EXPECT_EQ(after.substr(head_end + 4), jpeg) << "the repeat is the same picture";
  EXPECT_EQ(c->Delete(("/v1/scenes/demo/sessions/" + s["id"].get<std::string>()).c_str())->status,
            204);
}

TEST(HttpWeb, SceneJsonListsPunctualLights) {
  DaemonProcess& d = shared_daemon();
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  Model m =
      load_glb(read_file(AREALIGHT_SHARED_SCENES "/cornell-box-original/CornellBox-Original.glb"));
  m.doc["extensions"]["KHR_lights_punctual"]["lights"] = {
      {{"name", "bulb"}, {"type", "point"}, {"color", {1.0, 0.5, 0.25}}, {"intensity", 20.0}, {"range", 5.0}},
      {{"name", "lamp"}, {"type", "spot"}, {"intensity", 100.0},
       {"spot", {{"innerConeAngle", 0.2}, {"outerConeAngle", 0.5}}}},
      {{"name", "sun"}, {"type", "directional"}, {"intensity", 3.0}}};
  m.doc["extensionsUsed"].push_back("KHR_lights_punctual");
  const double h = std::sqrt(0.5);
  const json nodes[] = {
      {{"translation", {0.0, 1.5, 0.25}}, {"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}},
      // -Z turned a quarter about X to point down.
      {{"translation", {0.5, 1.9, 0.0}}, {"rotation", {-h, 0.0, 0.0, h}},
       {"extensions", {{"KHR_lights_punctual", {{"light", 1}}}}}},
      {{"extensions", {{"KHR_lights_punctual", {{"light", 2}}}}}}};
  for (const json& n : nodes) {
    m.doc["nodes"].push_back(n);
    m.doc["scenes"][m.doc.value("scene", 0)]["nodes"].push_back(m.doc["nodes"].size() - 1);
  }
  auto r = c->Put("/v1/scenes/lamps", to_glb(m), "model/gltf-binary");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 201) << r->body;
  const json scene = json::parse(r->body);
  std::vector<std::string> errors;
  EXPECT_TRUE(matches_contract("PUT", "/v1/scenes/{id}", 201, scene, errors))
      << testing::PrintToString(errors);
  const json& lights = scene["punctual_lights"];
  ASSERT_EQ(lights.size(), 3u) << scene.dump();
  auto near = [](const json& v, std::array<double, 3> want) {
    for (int k = 0; k < 3; ++k)
      if (std::abs(v[k].get<double>() - want[std::size_t(k)]) > 1e-5) return false;
    return true;
  };
  const json& bulb = lights[0];
  EXPECT_EQ(bulb["name"], "bulb");
  EXPECT_EQ(bulb["type"], "point");
  EXPECT_TRUE(near(bulb["color"], {1.0, 0.5, 0.25})) << bulb.dump();
  EXPECT_DOUBLE_EQ(bulb["intensity"].get<double>(), 20.0);
  EXPECT_DOUBLE_EQ(bulb["range"].get<double>(), 5.0);
  EXPECT_TRUE(bulb["inner_cone_angle"].is_null());
  EXPECT_TRUE(near(bulb["position"], {0.0, 1.5, 0.25})) << bulb.dump();
  const json& lamp = lights[1];
  EXPECT_EQ(lamp["type"], "spot");
  EXPECT_TRUE(lamp["range"].is_null()) << "no range is infinite";
  EXPECT_NEAR(lamp["inner_cone_angle"].get<double>(), 0.2, 1e-6);
  EXPECT_NEAR(lamp["outer_cone_angle"].get<double>(), 0.5, 1e-6);
  EXPECT_TRUE(near(lamp["position"], {0.5, 1.9, 0.0})) << lamp.dump();
  EXPECT_TRUE(near(lamp["direction"], {0.0, -1.0, 0.0})) << lamp.dump();
  const json& sun = lights[2];
  EXPECT_EQ(sun["type"], "directional");
  EXPECT_TRUE(near(sun["color"], {1.0, 1.0, 1.0})) << sun.dump();
  EXPECT_TRUE(near(sun["direction"], {0.0, 0.0, -1.0})) << sun.dump();
  EXPECT_EQ(json::parse(c->Get("/v1/scenes/lamps")->body)["punctual_lights"], lights);
  EXPECT_EQ(json::parse(c->Get("/v1/scenes/demo")->body)["punctual_lights"], json::array());
  EXPECT_EQ(c->Delete("/v1/scenes/lamps")->status, 204);
}

TEST(HttpWeb, SceneJsonCarriesImporterWarningsAndIgnoredExtensions) {
  DaemonProcess& d = shared_daemon();
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  Model m =
      load_glb(read_file(AREALIGHT_SHARED_SCENES "/cornell-box-original/CornellBox-Original.glb"));
  m.doc["extensionsUsed"] = {"KHR_materials_clearcoat", "EXT_made_up"};
  auto r = c->Put("/v1/scenes/warned", to_glb(m), "model/gltf-binary");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 201) << r->body;
  const json scene = json::parse(r->body);
  std::vector<std::string> errors;
  EXPECT_TRUE(matches_contract("PUT", "/v1/scenes/{id}", 201, scene, errors))
      << testing::PrintToString(errors);
  EXPECT_EQ(scene["ignored_extensions"], json({"KHR_materials_clearcoat", "EXT_made_up"}));
  bool named = false;
  for (const auto& w : scene["warnings"])
    named |= w.get<std::string>().find("EXT_made_up") != std::string::npos;
  EXPECT_TRUE(named) << scene["warnings"].dump();
  const json again = json::parse(c->Get("/v1/scenes/warned")->body);
  EXPECT_EQ(again["warnings"], scene["warnings"]);
  const json demo = json::parse(c->Get("/v1/scenes/demo")->body);
  EXPECT_EQ(demo["warnings"], json::array());
  EXPECT_EQ(c->Delete("/v1/scenes/warned")->status, 204);
}

TEST(HttpWeb, PathsAndSessionsCanBeReadBack) {
  DaemonProcess& d = shared_daemon();
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  ASSERT_EQ(
      c->Put("/v1/scenes/readback",
             read_file(AREALIGHT_SHARED_SCENES "/cornell-box-original/CornellBox-Original.glb"),
             "model/gltf-binary")
          ->status,
      201);
  std::vector<std::string> errors;
  auto list = c->Get("/v1/scenes/readback/paths");
  ASSERT_EQ(list->status, 200);
  EXPECT_EQ(json::parse(list->body)["paths"], json::array());
  const json made = post_json(*c, "/v1/scenes/readback/paths",
                              R"({"keyframes":[{"time":0,"eye":[0,1,3],"target":[0,1,0]},
                                  {"time":2,"eye":[1,1,3],"target":[0,1,0]}]})",
                              201);
  auto one = c->Get(("/v1/scenes/readback/paths/" + made["id"].get<std::string>()).c_str());
  ASSERT_EQ(one->status, 200);
  EXPECT_EQ(json::parse(one->body), made);
  EXPECT_TRUE(
      matches_contract("GET", "/v1/scenes/{id}/paths/{path}", 200, json::parse(one->body), errors));
  const json all = json::parse(c->Get("/v1/scenes/readback/paths")->body);
  EXPECT_TRUE(matches_contract("GET", "/v1/scenes/{id}/paths", 200, all, errors));
  ASSERT_EQ(all["paths"].size(), 1u);
  EXPECT_EQ(all["paths"][0]["duration"], 2.0);
  auto missing = c->Get("/v1/scenes/readback/paths/p999");
  EXPECT_EQ(missing->status, 404);
  EXPECT_EQ(json::parse(missing->body)["error"]["field"], "path");

  const json s =
      post_json(*c, "/v1/scenes/readback/sessions",
                R"({"width":48,"height":32,"interactive_vpls":8,"settings":{"vpls":64}})", 201);
  const std::string url = "/v1/scenes/readback/sessions/" + s["id"].get<std::string>();
  ASSERT_EQ(c->Put((url + "/camera").c_str(), R"({"eye":[0.5,1.2,3],"target":[0,1,0]})",
                   "application/json")
                ->status,
            200);
  auto got = c->Get(url.c_str());
  ASSERT_EQ(got->status, 200);
  const json g = json::parse(got->body);
  EXPECT_TRUE(matches_contract("GET", "/v1/scenes/{id}/sessions/{session}", 200, g, errors));
  EXPECT_EQ(g["width"], 48);
  EXPECT_EQ(g["interactive_vpls"], 8);
  EXPECT_EQ(g["quality_steps"], 3);  // 8, 32, 64
  EXPECT_NEAR(g["camera"]["eye"][0].get<double>(), 0.5, 1e-5);
  EXPECT_EQ(c->Get("/v1/scenes/readback/sessions/v999")->status, 404);
  EXPECT_TRUE(errors.empty()) << testing::PrintToString(errors);
  EXPECT_EQ(c->Delete("/v1/scenes/readback")->status, 204);
}

TEST(HttpWeb, WrongMethodOnAKnownRouteIs405WithAllow) {
  DaemonProcess& d = shared_daemon();
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  auto r = c->Delete("/v1/scenes");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 405);
  EXPECT_EQ(r->get_header_value("Allow"), "GET, POST");
  const json e = json::parse(r->body);
  EXPECT_EQ(e["error"]["code"], "method_not_allowed");
  std::vector<std::string> errors;
  SchemaValidator v(AREALIGHT_SOURCE_DIR "/proto");
  EXPECT_TRUE(v.validate("schemas/error.json", e, errors)) << testing::PrintToString(errors);
  auto put = c->Post("/v1/scenes/demo/sessions/v1", "{}", "application/json");
  EXPECT_EQ(put->status, 405);
  EXPECT_EQ(put->get_header_value("Allow"), "GET, DELETE");
  EXPECT_EQ(c->Post("/v1/health", "", "application/json")->get_header_value("Allow"), "GET");
  // An unknown path stays a 404.
  EXPECT_EQ(c->Delete("/v1/nothing-here")->status, 404);
}

TEST(HttpWeb, CorsExposesTheFrameHeaders) {
  DaemonProcess d({"--quiet", "--cors", "http://viewer.test"});
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  auto r = c->Get("/v1/scenes", {{"Origin", "http://viewer.test"}});
  ASSERT_TRUE(r);
  const std::string exposed = r->get_header_value("Access-Control-Expose-Headers");
  for (const char* h : {"X-Frame-Index", "X-Scene-Time", "X-Quality-Step", "Server-Timing"})
    EXPECT_NE(exposed.find(h), std::string::npos) << h << " in " << exposed;
}

TEST(HttpWeb, StillSessionRefinesToAFrameEqualToAOneShotRender) {
  DaemonProcess& d = shared_daemon();
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  const std::string cam = R"("eye":[0.4,1.1,3.0],"target":[0,0.9,0])";
  const json s = post_json(
      *c, "/v1/scenes/demo/sessions",
      "{\"width\":64,\"height\":48," + cam +
          ",\"interactive_vpls\":4,\"settings\":{\"vpls\":64},\"animate\":false}",
      201);
  EXPECT_EQ(s["quality_steps"], 3);  // 4, 16, 64
  StreamReader reader(d, s["stream"].get<std::string>());
  auto parts = reader.wait_parts(3);
  ASSERT_EQ(parts.size(), 3u);
  for (int i = 0; i < 3; ++i)
    EXPECT_EQ(parts[std::size_t(i)].headers["x-quality-step"], std::to_string(i + 1) + "/3");
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_EQ(parse_multipart(reader.get(), "arealightframe").size(), 3u)
      << "a still view stops at the full settings";
  auto one = c->Post(
      "/v1/scenes/demo/render",
      "{\"width\":64,\"height\":48," + cam + ",\"format\":\"jpeg\",\"settings\":{\"vpls\":64}}",
      "application/json");
  ASSERT_EQ(one->status, 200);
  EXPECT_EQ(parts[2].body, one->body) << "the last step is the one-shot render, byte for byte";
  EXPECT_NE(parts[0].body, one->body);
  EXPECT_GT(mean_abs_diff(decode(parts[0].body), decode(one->body)), 0.05);
  // A camera move starts again at the interactive step.
  ASSERT_EQ(c->Put(("/v1/scenes/demo/sessions/" + s["id"].get<std::string>() + "/camera").c_str(),
                   R"({"eye":[-0.4,1.1,3.0]})", "application/json")
                ->status,
            200);
  parts = reader.wait_parts(4);
  ASSERT_GE(parts.size(), 4u);
  EXPECT_EQ(parts[3].headers["x-quality-step"], "1/3");
  EXPECT_EQ(c->Delete(("/v1/scenes/demo/sessions/" + s["id"].get<std::string>()).c_str())->status,
            204);
}

TEST(HttpWeb, SessionNdjsonLinesSayTheirQualityStep) {
  DaemonProcess& d = shared_daemon();
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  const json s =
      post_json(*c, "/v1/scenes/demo/sessions",
                R"({"width":32,"height":32,"interactive_vpls":4,"settings":{"vpls":16},"animate":false})",
                201);
  auto r = c->Get((s["stream"].get<std::string>() + "?format=ndjson&max_frames=2").c_str());
  ASSERT_EQ(r->status, 200);
  EXPECT_EQ(r->get_header_value("Content-Type"), "application/x-ndjson");
  std::stringstream lines(r->body);
  std::string line;
  SchemaValidator v(AREALIGHT_SOURCE_DIR "/proto");
  int n = 0;
  while (std::getline(lines, line)) {
    const json j = json::parse(line);
    std::vector<std::string> errors;
    EXPECT_TRUE(v.validate("schemas/stream_frame.json", j, errors))
        << testing::PrintToString(errors);
    EXPECT_EQ(j["quality"]["step"], n + 1);
    EXPECT_EQ(j["quality"]["steps"], 2);
    ++n;
  }
  EXPECT_EQ(n, 2);
}

TEST(HttpWeb, BadInteractiveVplsIsA400NamingTheField) {
  DaemonProcess& d = shared_daemon();
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  for (const char* body : {R"({"interactive_vpls":-1})", R"({"interactive_vpls":"few"})",
                           R"({"interactive_vpls":100000})"}) {
    auto r = c->Post("/v1/scenes/demo/sessions", body, "application/json");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 400) << body;
    EXPECT_EQ(json::parse(r->body)["error"]["field"], "interactive_vpls") << body;
  }
}

TEST(HttpWeb, ViewerFilesAndSchemasAreServedWithTheirTypes) {
  DaemonProcess d({"--quiet", "--token", "s3cret"});
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  // No token: a browser loads the page before anyone can type one.
  auto index = c->Get("/");
  ASSERT_EQ(index->status, 200);
  EXPECT_EQ(index->get_header_value("Content-Type"), "text/html; charset=utf-8");
  EXPECT_NE(index->body.find("viewer.js"), std::string::npos);
  for (const auto& [file, type] : std::vector<std::pair<std::string, std::string>>{
           {"arealight.js", "text/javascript; charset=utf-8"},
           {"viewer.js", "text/javascript; charset=utf-8"},
           {"viewer.css", "text/css; charset=utf-8"}}) {
    auto r = c->Get(("/web/" + file).c_str());
    ASSERT_EQ(r->status, 200) << file;
    EXPECT_EQ(r->get_header_value("Content-Type"), type) << file;
    EXPECT_EQ(r->body, read_file(AREALIGHT_SOURCE_DIR "/web/" + file)) << file;
  }
  auto schema = c->Get("/v1/schemas/settings.json");
  ASSERT_EQ(schema->status, 200);
  EXPECT_EQ(schema->get_header_value("Content-Type"), "application/json");
  EXPECT_EQ(json::parse(schema->body),
            json::parse(read_file(AREALIGHT_SOURCE_DIR "/proto/schemas/settings.json")));
  for (const char* bad : {"/web/..%2Fproto%2Fopenapi.json", "/web/.hidden.js", "/web/missing.js",
                          "/web/CMakeLists.txt", "/v1/schemas/..%2Fopenapi.json"}) {
    auto r = c->Get(bad);
    EXPECT_EQ(r->status, 404) << bad;
  }
  // The API itself still wants the token.
  EXPECT_EQ(c->Get("/v1/scenes")->status, 401);
}

}  // namespace
}  // namespace arealight::test
