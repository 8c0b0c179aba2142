// Camera path and live session streams over real HTTP; clients that drop streams; SIGTERM.
#include <gtest/gtest.h>

#include <thread>

#include "support.h"

namespace arealight::test {
namespace {

const char* kOrbit = R"({"keyframes":[
  {"time":0,"eye":[-0.6,1.0,3.3],"target":[0,0.9,0]},
  {"time":0.5,"eye":[0.0,1.2,3.0],"target":[0,0.9,0],"fov":40},
  {"time":1,"eye":[0.6,1.0,3.3],"target":[0,0.9,0]}]})";

std::string make_path(httplib::Client& c, const std::string& scene, const std::string& body) {
  auto r = c.Post(("/v1/scenes/" + scene + "/paths").c_str(), body, "application/json");
  if (!r || r->status != 201) return {};
  std::vector<std::string> errors;
  const json j = json::parse(r->body);
  EXPECT_TRUE(matches_contract("POST", "/v1/scenes/{id}/paths", 201, j, errors))
      << testing::PrintToString(errors);
  return j["stream"];
}

TEST(HttpStream, TenFramesOfACameraPathAreDistinctJpegsWithTimings) {
  DaemonProcess& d = shared_daemon();
  ASSERT_TRUE(d.ok()) << d.log_path();
  auto c = d.client();
  const std::string stream = make_path(*c, "demo", kOrbit);
  ASSERT_FALSE(stream.empty());
  // 1 s at 9 fps: frames at 0, 1/9, ..., 1 = ten frames.
  auto r = c->Get((stream + "?fps=9&size=64x48&vpls=16").c_str());
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200);
  EXPECT_EQ(r->get_header_value("Content-Type"),
            "multipart/x-mixed-replace; boundary=arealightframe");
  const auto parts = parse_multipart(r->body, "arealightframe");
  ASSERT_EQ(parts.size(), 10u);
  std::vector<Image> frames;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    const Part& p = parts[i];
    EXPECT_EQ(p.headers.at("content-type"), "image/jpeg");
    EXPECT_EQ(p.headers.at("x-frame-index"), std::to_string(i));
    EXPECT_NEAR(std::stod(p.headers.at("x-scene-time")), double(i) / 9.0, 1e-4);
    bool has_gbuffer = false;
    for (const auto& [name, ms] : parse_server_timing(p.headers.at("server-timing")))
      has_gbuffer |= name == "gbuffer";
    EXPECT_TRUE(has_gbuffer) << p.headers.at("server-timing");
    frames.push_back(decode(p.body));
    ASSERT_EQ(frames.back().width, 64);
    ASSERT_EQ(frames.back().height, 48);
    if (i > 0) {
      EXPECT_GT(mean_abs_diff(frames[i - 1], frames[i]), 0.2) << "frame " << i << " moved";
    }
  }
}

TEST(HttpStream, NdjsonLinesCarryTimingsAndOptionallyFrames) {
  DaemonProcess& d = shared_daemon();
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  const std::string stream = make_path(*c, "demo", kOrbit);
  auto r = c->Get((stream + "?fps=4&size=32x32&vpls=16&format=ndjson&images=1").c_str());
  ASSERT_EQ(r->status, 200);
  EXPECT_EQ(r->get_header_value("Content-Type"), "application/x-ndjson");
  std::stringstream lines(r->body);
  std::string line;
  int n = 0;
  SchemaValidator v(AREALIGHT_SOURCE_DIR "/proto");
  while (std::getline(lines, line)) {
    const json j = json::parse(line);
    std::vector<std::string> errors;
    EXPECT_TRUE(v.validate("schemas/stream_frame.json", j, errors))
        << testing::PrintToString(errors);
    EXPECT_EQ(j["frame"], n);
    EXPECT_FALSE(j["timings"].empty());
    EXPECT_TRUE(j.contains("image"));
    ++n;
  }
  EXPECT_EQ(n, 5);
}

TEST(HttpStream, AClientDroppingAStreamLeavesTheDaemonServing) {
  DaemonProcess& d = shared_daemon();
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  const std::string stream = make_path(*c, "demo", kOrbit);
  for (int round = 0; round < 3; ++round) {
    std::string got;
    int parts = 0;
    auto r = c->Get((stream + "?fps=30&frames=10000&size=64x64&vpls=16").c_str(),
                    [&](const char* data, std::size_t n) {
                      got.append(data, n);
                      parts = int(parse_multipart(got, "arealightframe").size());
                      return parts < 2;  // hang up after two frames
                    });
    EXPECT_FALSE(r) << "the client cancelled";
    EXPECT_GE(parts, 2);
  }
  auto fresh = d.client();
  EXPECT_EQ(fresh->Get("/v1/health")->status, 200);
  EXPECT_EQ(fresh
                ->Post("/v1/scenes/demo/render",
                       R"({"width":32,"height":32,"settings":{"vpls":16}})", "application/json")
                ->status,
            200);
  // The abandoned streams end: no stream stays open for long.
  bool closed = false;
  for (int i = 0; i < 100 && !closed; ++i) {
    const std::string m = fresh->Get("/metrics")->body;
    closed = m.find("arealight_open_streams 0") != std::string::npos;
    if (!closed) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_TRUE(closed);
}

TEST(HttpStream, LiveSessionRendersAgainWhenTheCameraMoves) {
  DaemonProcess& d = shared_daemon();
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  // "animate": false holds the demo's moving box still, so only the changes below render again.
  auto s = c->Post("/v1/scenes/demo/sessions",
                   R"({"width":64,"height":64,"settings":{"vpls":16},"animate":false})",
                   "application/json");
  ASSERT_EQ(s->status, 201) << s->body;
  const json session = json::parse(s->body);
  std::vector<std::string> errors;
  EXPECT_TRUE(matches_contract("POST", "/v1/scenes/{id}/sessions", 201, session, errors))
      << testing::PrintToString(errors);
  const std::string id = session["id"];
  StreamViewer viewer(d, session["stream"].get<std::string>() + "?max_frames=3");
  EXPECT_TRUE(viewer.wait_for(1));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_EQ(viewer.parts(), 1) << "no change, no new frame";
  auto moved = c->Put(("/v1/scenes/demo/sessions/" + id + "/camera").c_str(),
                      R"({"eye":[0.8,1.4,2.6],"target":[0,0.8,0]})", "application/json");
  ASSERT_EQ(moved->status, 200) << moved->body;
  EXPECT_TRUE(matches_contract("PUT", "/v1/scenes/{id}/sessions/{session}/camera", 200,
                               json::parse(moved->body), errors));
  EXPECT_TRUE(viewer.wait_for(2));
  // A settings change is a change too.
  ASSERT_EQ(c->Put(("/v1/scenes/demo/sessions/" + id + "/camera").c_str(), R"({"view":"albedo"})",
                   "application/json")
                ->status,
            200);
  EXPECT_TRUE(viewer.wait_for(3));
  const auto all = viewer.finish();
  ASSERT_EQ(all.size(), 3u);
  const Image a = decode(all[0].body), b = decode(all[1].body), e = decode(all[2].body);
  EXPECT_EQ(a.width, 64);
  EXPECT_GT(mean_abs_diff(a, b), 1.0);
  EXPECT_GT(mean_abs_diff(b, e), 1.0);
  EXPECT_EQ(c->Delete(("/v1/scenes/demo/sessions/" + id).c_str())->status, 204);
  EXPECT_TRUE(errors.empty()) << testing::PrintToString(errors);
}

TEST(HttpStream, SigtermEndsOpenStreamsAndExitsZero) {
  DaemonProcess d({"--quiet"});
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  auto s = c->Post("/v1/scenes/demo/sessions", R"({"width":32,"height":32,"settings":{"vpls":16}})",
                   "application/json");
  ASSERT_EQ(s->status, 201);
  StreamViewer viewer(d, json::parse(s->body)["stream"].get<std::string>());
  viewer.wait_for(1);
  EXPECT_EQ(d.terminate(30), 0);
  viewer.finish();
}

}  // namespace
}  // namespace arealight::test
