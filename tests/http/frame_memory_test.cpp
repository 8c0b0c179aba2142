// --frame-memory-mb over real HTTP: a frame whose working memory (renderer/frame_bytes.h) is over
// the limit is refused before it is queued, naming the setting and the bytes, on every route that
// takes frame settings; the daemon goes on serving and a frame under the limit renders.
#include <gtest/gtest.h>

#include <string>

#include "renderer/frame_bytes.h"
#include "support.h"

namespace arealight::test {
namespace {

constexpr std::size_t kLimitMb = 4;
constexpr std::size_t kLimit = kLimitMb << 20;

RenderSettings frame(int w, int h) {
  RenderSettings s;
  s.width = w;
  s.height = h;
  s.vpls = 16;
  return s;
}

std::string body(int w, int h, const std::string& settings = {}) {
  return R"({"width":)" + std::to_string(w) + R"(,"height":)" + std::to_string(h) +
         R"(,"settings":{"vpls":16)" + (settings.empty() ? "" : "," + settings) + "}}";
}

TEST(HttpFrameMemory, AFrameOverTheLimitIsRefusedNamingTheFieldAndTheNextOneRenders) {
  DaemonProcess d({"--frame-memory-mb", std::to_string(kLimitMb), "--quiet"});
  ASSERT_TRUE(d.ok()) << d.log_path();
  auto c = d.client();
  auto health = c->Get("/v1/health");
  ASSERT_EQ(health->status, 200);
  const bool software = json::parse(health->body)["gl"]["software"].get<bool>();

  // The narrowest frame 64 rows high that needs more than the limit, on the backend auto picks.
  int w = 64;
  while (frame_bytes(frame(w, 64), software) <= kLimit) ++w;
  const std::size_t need = frame_bytes(frame(w, 64), software);
  auto over = c->Post("/v1/scenes/demo/render", body(w, 64), "application/json");
  ASSERT_TRUE(over);
  ASSERT_EQ(over->status, 400) << over->body;
  const json err = json::parse(over->body);
  std::vector<std::string> errors;
  EXPECT_TRUE(matches_contract("POST", "/v1/scenes/{id}/render", 400, err, errors))
      << testing::PrintToString(errors);
  EXPECT_EQ(err["error"]["field"], "width");
  const std::string message = err["error"]["message"];
  EXPECT_NE(message.find(std::to_string(need) + " bytes"), std::string::npos) << message;
  EXPECT_NE(message.find("--frame-memory-mb " + std::to_string(kLimitMb)), std::string::npos)
      << message;
  EXPECT_NE(message.find(std::to_string(kLimit) + " bytes"), std::string::npos) << message;

  // One column less fits, and renders.
  auto under = c->Post("/v1/scenes/demo/render", body(w - 1, 64), "application/json");
  ASSERT_TRUE(under);
  ASSERT_EQ(under->status, 200) << under->body;
  const Image im = decode(under->body);
  EXPECT_EQ(im.width, w - 1);
  EXPECT_EQ(im.height, 64);

  // What makes the frame too large is named when the frame would fit without it: temporal reuse
  // (the CPU backend's history), the voxel grid's resolution (the GL backend's grid).
  RenderSettings temporal = frame(w - 1, 64);
  temporal.temporal = true;
  temporal.backend = Backend::cpu;
  ASSERT_GT(frame_bytes(temporal, software), kLimit);
  auto t = c->Post("/v1/scenes/demo/render", body(w - 1, 64, R"("backend":"cpu","temporal":"on")"),
                   "application/json");
  EXPECT_EQ(t->status, 400);
  EXPECT_EQ(json::parse(t->body)["error"]["field"], "settings.temporal") << t->body;
  EXPECT_NE(t->body.find("working memory"), std::string::npos) << t->body;
  RenderSettings voxels = frame(64, 64);
  voxels.backend = Backend::gl;
  voxels.voxel_res = 512;
  ASSERT_GT(frame_bytes(voxels, software), kLimit);
  auto v = c->Post("/v1/scenes/demo/render", body(64, 64, R"("backend":"gl","voxel_res":512)"),
                   "application/json");
  EXPECT_EQ(v->status, 400);
  EXPECT_EQ(json::parse(v->body)["error"]["field"], "settings.voxel_res") << v->body;
  EXPECT_NE(v->body.find("working memory on the gl backend"), std::string::npos) << v->body;

  // Sessions and path streams check the same.
  auto session = c->Post("/v1/scenes/demo/sessions", body(w, 64), "application/json");
  EXPECT_EQ(session->status, 400) << session->body;
  EXPECT_EQ(json::parse(session->body)["error"]["field"], "width");
  EXPECT_NE(session->body.find("--frame-memory-mb"), std::string::npos) << session->body;
  auto ok_session = c->Post("/v1/scenes/demo/sessions", body(w - 1, 64), "application/json");
  ASSERT_EQ(ok_session->status, 201) << ok_session->body;
  const std::string sid = json::parse(ok_session->body)["id"];
  auto moved = c->Put(("/v1/scenes/demo/sessions/" + sid + "/camera").c_str(),
                      R"({"width":)" + std::to_string(w) + "}", "application/json");
  EXPECT_EQ(moved->status, 400) << moved->body;
  EXPECT_NE(moved->body.find("--frame-memory-mb"), std::string::npos) << moved->body;
  auto path = c->Post("/v1/scenes/demo/paths",
                      R"({"keyframes":[{"time":0,"eye":[0,1,3],"target":[0,0.9,0]},)"
                      R"({"time":1,"eye":[0.5,1,3],"target":[0,0.9,0]}]})",
                      "application/json");
  ASSERT_EQ(path->status, 201) << path->body;
  const std::string stream = json::parse(path->body)["stream"];
  auto s = c->Get((stream + "?frames=2&vpls=16&size=" + std::to_string(w) + "x64").c_str());
  ASSERT_TRUE(s);
  EXPECT_EQ(s->status, 400) << s->body;
  EXPECT_EQ(json::parse(s->body)["error"]["field"], "width");
  EXPECT_NE(s->body.find("--frame-memory-mb"), std::string::npos) << s->body;

  // Nothing was lost: the daemon still answers and renders.
  EXPECT_EQ(c->Get("/v1/health")->status, 200);
  EXPECT_EQ(c->Post("/v1/scenes/demo/render", body(64, 64), "application/json")->status, 200);
}

TEST(HttpFrameMemory, TheDefaultLimitRefusesTheLargestFramesWithTemporalReuse) {
  DaemonProcess& d = shared_daemon();
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  // 4096^2 on the CPU backend with temporal reuse needs over 6 GiB: past the 2 GiB default, and
  // refused before anything is allocated.
  auto r = c->Post("/v1/scenes/demo/render",
                   R"({"width":4096,"height":4096,"settings":{"backend":"cpu","temporal":"on"}})",
                   "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400) << r->body;
  EXPECT_NE(
      json::parse(r->body)["error"]["message"].get<std::string>().find("--frame-memory-mb 2048"),
      std::string::npos);
  EXPECT_EQ(c->Post("/v1/scenes/demo/render", body(64, 64), "application/json")->status, 200);
}

// The value of a gauge line `name` (with its labels) in /metrics; -1 when absent.
double gauge(httplib::Client& c, const std::string& name) {
  auto r = c.Get("/metrics");
  if (!r || r->status != 200) return -1.0;
  const std::size_t at = r->body.find("\n" + name + " ");
  if (at == std::string::npos) return -1.0;
  return std::stod(r->body.substr(at + name.size() + 2));
}

// The render thread's frames hold their working memory on their backend: the CPU backend's stays
// at its largest frame, the GL pipeline's follows its last frame.
TEST(HttpFrameMemory, TheRenderThreadsFrameMemoryIsCountedByBackend) {
  DaemonProcess d({"--quiet"});
  ASSERT_TRUE(d.ok()) << d.log_path();
  auto c = d.client();
  const std::string cpu_gauge = "arealight_frame_bytes{backend=\"cpu\"}";
  const std::string gl_gauge = "arealight_frame_bytes{backend=\"gl\"}";
  EXPECT_EQ(gauge(*c, "arealight_frame_memory_limit_bytes"), double(std::size_t(2048) << 20));

  RenderSettings big = frame(96, 64), small = frame(32, 32);
  big.backend = small.backend = Backend::cpu;
  ASSERT_EQ(
      c->Post("/v1/scenes/demo/render", body(96, 64, R"("backend":"cpu")"), "application/json")
          ->status,
      200);
  EXPECT_EQ(gauge(*c, cpu_gauge), double(cpu_frame_bytes(big)));
  ASSERT_EQ(
      c->Post("/v1/scenes/demo/render", body(32, 32, R"("backend":"cpu")"), "application/json")
          ->status,
      200);
  EXPECT_EQ(gauge(*c, cpu_gauge), double(cpu_frame_bytes(big))) << "the planes keep their size";

  RenderSettings gl_big = frame(96, 64), gl_small = frame(32, 32);
  gl_big.backend = gl_small.backend = Backend::gl;
  ASSERT_EQ(c->Post("/v1/scenes/demo/render", body(96, 64, R"("backend":"gl")"), "application/json")
                ->status,
            200);
  EXPECT_EQ(gauge(*c, gl_gauge), double(gl_frame_bytes(gl_big)));
  ASSERT_EQ(c->Post("/v1/scenes/demo/render", body(32, 32, R"("backend":"gl")"), "application/json")
                ->status,
            200);
  EXPECT_EQ(gauge(*c, gl_gauge), double(gl_frame_bytes(gl_small)))
      << "the targets follow the frame";
  EXPECT_EQ(gauge(*c, cpu_gauge), double(cpu_frame_bytes(big)));
}

// /v1/health's memory: the budget and the scenes' parts move when a scene is uploaded, drawn and
// deleted; the frames' limit and working memory, and the resident size, are there.
TEST(HttpFrameMemory, HealthReportsMemoryThatMovesWithTheScenes) {
  DaemonProcess d({"--quiet", "--max-scenes-mb", "512", "--frame-memory-mb", "300"});
  ASSERT_TRUE(d.ok()) << d.log_path();
  auto c = d.client();
  auto memory = [&] {
    auto r = c->Get("/v1/health");
    EXPECT_EQ(r->status, 200);
    const json j = json::parse(r->body);
    std::vector<std::string> errors;
    EXPECT_TRUE(matches_contract("GET", "/v1/health", 200, j, errors))
        << testing::PrintToString(errors);
    return j["memory"];
  };
  auto n = [](const json& j) { return j.get<std::size_t>(); };
  const json before = memory();
  EXPECT_EQ(n(before["budget"]), std::size_t(512) << 20);
  EXPECT_EQ(n(before["frame_limit"]), std::size_t(300) << 20);
  EXPECT_EQ(n(before["frame_reserved"]), std::size_t(600) << 20);
  EXPECT_GT(n(before["resident"]), std::size_t(1) << 20);
  const json& s0 = before["scenes"];
  EXPECT_EQ(n(before["held"]), n(s0["scene"]) + n(s0["gpu"]) + n(s0["posed"]) +
                                   n(s0["cpu_backend"]) + n(s0["frame_copies"]));

  const std::string glb =
      read_file(AREALIGHT_SHARED_SCENES "/cornell-box-original/CornellBox-Original.glb");
  auto up = c->Put("/v1/scenes/box", glb, "model/gltf-binary");
  ASSERT_EQ(up->status, 201) << up->body;
  const std::size_t bytes = json::parse(up->body)["bytes"].get<std::size_t>();
  ASSERT_GT(bytes, 0u);
  const json uploaded = memory();
  EXPECT_EQ(n(uploaded["scenes"]["scene"]), n(s0["scene"]) + bytes);
  EXPECT_EQ(n(uploaded["held"]), n(before["held"]) + bytes);

  // Drawn on both backends: its GPU copy and the CPU backend's copy join it, and the frames'.
  ASSERT_EQ(c->Post("/v1/scenes/box/render", body(48, 48, R"("backend":"gl")"), "application/json")
                ->status,
            200);
  ASSERT_EQ(c->Post("/v1/scenes/box/render", body(48, 48, R"("backend":"cpu")"), "application/json")
                ->status,
            200);
  const json drawn = memory();
  const json info = json::parse(c->Get("/v1/scenes/box")->body);
  EXPECT_EQ(n(drawn["scenes"]["gpu"]) + n(drawn["scenes"]["posed"]),
            n(s0["gpu"]) + n(s0["posed"]) + info["gpu_bytes"].get<std::size_t>());
  EXPECT_EQ(n(drawn["scenes"]["cpu_backend"]),
            n(s0["cpu_backend"]) + info["cpu_backend_bytes"].get<std::size_t>());
  EXPECT_GT(n(drawn["scenes"]["cpu_backend"]), n(s0["cpu_backend"]));
  EXPECT_GE(n(drawn["frames"]["cpu"]), cpu_frame_bytes(frame(48, 48)));
  RenderSettings gl = frame(48, 48);
  gl.backend = Backend::gl;
  EXPECT_EQ(n(drawn["frames"]["gl"]), gl_frame_bytes(gl));

  // Deleted: the scene and its copies leave the budget.
  ASSERT_EQ(c->Delete("/v1/scenes/box")->status, 204);
  const json deleted = memory();
  EXPECT_EQ(n(deleted["scenes"]["scene"]), n(s0["scene"]));
  EXPECT_EQ(n(deleted["scenes"]["cpu_backend"]), n(s0["cpu_backend"]));
  EXPECT_EQ(n(deleted["held"]), n(before["held"]));
}

}  // namespace
}  // namespace arealight::test
