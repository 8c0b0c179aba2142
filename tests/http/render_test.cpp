// POST /render over real HTTP: images, formats, Server-Timing, JSON timings, light textures,
// concurrency.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <set>
#include <thread>

#include "support.h"

namespace arealight::test {
namespace {

const char* kSmall = R"({"width":64,"height":64,"settings":{"vpls":16}})";

TEST(HttpRender, DemoImageHasTheSizeAskedAndEveryStageInServerTiming) {
  DaemonProcess& d = shared_daemon();
  ASSERT_TRUE(d.ok()) << d.log_path();
  auto c = d.client();
  auto r = c->Post("/v1/scenes/demo/render", R"({"width":96,"height":64,"settings":{"vpls":32}})",
                   "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  const Image im = decode(r->body);
  EXPECT_EQ(im.width, 96);
  EXPECT_EQ(im.height, 64);
  const auto m = mean_rgb(im);
  EXPECT_GT(m[0] + m[1] + m[2], 12.0);

  // The same frame as JSON lists the pipeline's stages; the header carries each of them.
  auto j = c->Post("/v1/scenes/demo/render?timings=json",
                   R"({"width":96,"height":64,"settings":{"vpls":32}})", "application/json");
  ASSERT_EQ(j->status, 200) << j->body;
  const json body = json::parse(j->body);
  std::vector<std::string> errors;
  EXPECT_TRUE(matches_contract("POST", "/v1/scenes/{id}/render", 200, body, errors))
      << testing::PrintToString(errors);
  std::set<std::string> stages;
  for (const auto& t : body["timings"]) stages.insert(t["name"].get<std::string>());
  EXPECT_TRUE(stages.count("gbuffer"));
  EXPECT_TRUE(stages.count("gather"));
  for (const auto* res : {&r.value(), &j.value()}) {
    const auto timing = parse_server_timing(res->get_header_value("Server-Timing"));
    std::set<std::string> named;
    for (const auto& [name, ms] : timing) {
      named.insert(name);
      EXPECT_GE(ms, 0.0) << name << " has a duration";
    }
    for (const auto& s : stages) EXPECT_TRUE(named.count(s)) << "Server-Timing lacks " << s;
  }
  const Image from_json = decode([&] {
    std::string out;
    const std::string in = body["image"];
    static const std::string k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::uint32_t acc = 0;
    int bits = 0;
    for (char ch : in) {
      if (ch == '=') break;
      acc = (acc << 6) | std::uint32_t(k.find(ch));
      bits += 6;
      if (bits >= 8) {
        bits -= 8;
        out += char((acc >> bits) & 0xff);
      }
    }
    return out;
  }());
  EXPECT_EQ(from_json.width, 96);
}

TEST(HttpRender, HealthAndEveryFrameNameTheBackend) {
  DaemonProcess& d = shared_daemon();
  ASSERT_TRUE(d.ok()) << d.log_path();
  auto c = d.client();
  auto h = c->Get("/v1/health");
  ASSERT_TRUE(h);
  ASSERT_EQ(h->status, 200) << h->body;
  const json health = json::parse(h->body);
  std::vector<std::string> errors;
  EXPECT_TRUE(matches_contract("GET", "/v1/health", 200, health, errors)) << testing::PrintToString(errors);
  // auto's choice: the CPU pipeline where GL is software (llvmpipe here), else GL.
  const std::string expected = health["gl"]["software"].get<bool>() ? "cpu" : "gl";
  EXPECT_EQ(health["backend"], expected);
  auto backend_in_header = [](const httplib::Result& r) {
    const std::string t = r->get_header_value("Server-Timing");
    const auto at = t.find("backend;");
    if (at == std::string::npos) return std::string();
    const auto q = t.find("desc=\"", at);
    return q == std::string::npos ? std::string() : t.substr(q + 6, t.find('"', q + 6) - q - 6);
  };
  for (const std::string backend : {"auto", "gl", "cpu"}) {
    SCOPED_TRACE(backend);
    auto r = c->Post("/v1/scenes/demo/render?timings=json",
                     R"({"width":64,"height":64,"settings":{"vpls":16,"backend":")" + backend + R"("}})",
                     "application/json");
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 200) << r->body;
    const json body = json::parse(r->body);
    EXPECT_TRUE(matches_contract("POST", "/v1/scenes/{id}/render", 200, body, errors))
        << testing::PrintToString(errors);
    const std::string ran = backend == "auto" ? expected : backend;
    EXPECT_EQ(body["backend"], ran);
    EXPECT_EQ(body["settings"]["backend"], backend);
    EXPECT_EQ(backend_in_header(r), ran);
  }
  auto bad = c->Post("/v1/scenes/demo/render", R"({"settings":{"backend":"vulkan"}})", "application/json");
  ASSERT_TRUE(bad);
  EXPECT_EQ(bad->status, 400);
  EXPECT_EQ(json::parse(bad->body)["error"]["field"], "settings.backend");
  // The CPU backend anti-aliases as GL does.
  auto aa = c->Post("/v1/scenes/demo/render?timings=json",
                    R"({"width":32,"height":32,"settings":{"vpls":16,"backend":"cpu","samples":4}})",
                    "application/json");
  ASSERT_TRUE(aa);
  ASSERT_EQ(aa->status, 200) << aa->body;
  EXPECT_EQ(json::parse(aa->body)["backend"], "cpu");
  EXPECT_EQ(json::parse(aa->body)["settings"]["samples"], 4);
}

// Temporal reuse through the daemon: the second of two equal frames on the CPU backend takes its
// lighting from the first, and says so in its stats; with temporal off nothing is reused.
TEST(HttpRender, TemporalReuseIsReportedInTheFrameStats) {
  DaemonProcess& d = shared_daemon();
  ASSERT_TRUE(d.ok()) << d.log_path();
  auto c = d.client();
  std::vector<std::string> errors;
  auto render = [&](const char* temporal) {
    auto r = c->Post("/v1/scenes/demo/render?timings=json",
                     std::string(R"({"width":64,"height":64,"settings":{"vpls":16,"backend":"cpu","temporal":")") +
                         temporal + R"("}})",
                     "application/json");
    EXPECT_TRUE(r);
    if (!r) return json();
    EXPECT_EQ(r->status, 200) << r->body;
    const json body = json::parse(r->body);
    EXPECT_TRUE(matches_contract("POST", "/v1/scenes/{id}/render", 200, body, errors))
        << testing::PrintToString(errors);
    return body;
  };
  render("on");
  const json again = render("on");
  EXPECT_GT(again["stats"]["texels_reused"].get<std::uint64_t>(), 0u) << again["stats"];
  EXPECT_EQ(again["settings"]["temporal"], "on");
  const json off = render("off");
  EXPECT_EQ(off["stats"]["texels_reused"].get<std::uint64_t>(), 0u);
}

TEST(HttpRender, FormatsViewsAndCameras) {
  DaemonProcess& d = shared_daemon();
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  auto jpeg = c->Post("/v1/scenes/demo/render",
                      R"({"width":64,"height":64,"settings":{"vpls":16},"format":"jpeg"})",
                      "application/json");
  ASSERT_EQ(jpeg->status, 200);
  EXPECT_EQ(jpeg->get_header_value("Content-Type"), "image/jpeg");
  EXPECT_EQ(decode(jpeg->body).width, 64);
  auto exr = c->Post("/v1/scenes/demo/render",
                     R"({"width":64,"height":64,"settings":{"vpls":16},"format":"exr"})",
                     "application/json");
  ASSERT_EQ(exr->status, 200);
  const Image hdr = decode(exr->body);
  EXPECT_EQ(hdr.width, 64);
  EXPECT_TRUE(hdr.is_float());

  auto final_view = decode(c->Post("/v1/scenes/demo/render", kSmall, "application/json")->body);
  auto normals = c->Post("/v1/scenes/demo/render",
                         R"({"width":64,"height":64,"settings":{"vpls":16},"view":"normal"})",
                         "application/json");
  ASSERT_EQ(normals->status, 200) << normals->body;
  EXPECT_GT(mean_abs_diff(final_view, decode(normals->body)), 1.0)
      << "a debug view differs from the final image";

  auto named = c->Post("/v1/scenes/demo/render",
                       R"({"camera":"default","width":64,"height":64,"settings":{"vpls":16}})",
                       "application/json");
  ASSERT_EQ(named->status, 200) << named->body;
  EXPECT_LT(mean_abs_diff(final_view, decode(named->body)), 1.0)
      << "the first camera is the default";
  auto moved = c->Post(
      "/v1/scenes/demo/render",
      R"({"eye":[0.9,1.5,2.5],"target":[0,0.5,0],"fov":50,"width":64,"height":64,"settings":{"vpls":16}})",
      "application/json");
  ASSERT_EQ(moved->status, 200) << moved->body;
  EXPECT_GT(mean_abs_diff(final_view, decode(moved->body)), 1.0);
}

TEST(HttpRender, RedLightTextureMakesTheNextFrameRedder) {
  DaemonProcess d({"--quiet"});  // its own daemon: the texture change must not leak to other tests
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  const std::string glb =
      read_file(AREALIGHT_SHARED_SCENES "/cornell-box-original/CornellBox-Original.glb");
  ASSERT_EQ(c->Put("/v1/scenes/cb", glb, "model/gltf-binary")->status, 201);
  for (const std::string scene : {"demo", "cb"}) {
    SCOPED_TRACE(scene);
    const std::string render = "/v1/scenes/" + scene + "/render";
    const Image before = decode(c->Post(render.c_str(), kSmall, "application/json")->body);
    auto t = c->Put(("/v1/scenes/" + scene + "/lights/0/texture").c_str(),
                    solid_png(16, 16, 255, 0, 0), "image/png");
    ASSERT_EQ(t->status, 200) << t->body;
    std::vector<std::string> errors;
    EXPECT_TRUE(matches_contract("PUT", "/v1/scenes/{id}/lights/{light}/texture", 200,
                                 json::parse(t->body), errors))
        << testing::PrintToString(errors);
    const Image after = decode(c->Post(render.c_str(), kSmall, "application/json")->body);
    const auto b = mean_rgb(before), a = mean_rgb(after);
    const double ratio_before = (b[0] + 1) / (b[1] + b[2] + 2),
                 ratio_after = (a[0] + 1) / (a[1] + a[2] + 2);
    EXPECT_GT(ratio_after, ratio_before * 1.2)
        << "red/(green+blue) " << ratio_before << " -> " << ratio_after;
  }
}

// An EXR light texture keeps its range: radiance 4 lights the room brighter than a white PNG (1).
TEST(HttpRender, ExrLightTextureKeepsItsHighDynamicRange) {
  DaemonProcess d({"--quiet"});
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  Image hdr = Image::make_f32(8, 8);
  for (std::size_t i = 0; i < hdr.rgba32f.size(); ++i) hdr.rgba32f[i] = i % 4 == 3 ? 1.0f : 4.0f;
  std::vector<std::uint8_t> exr;
  std::string error;
  ASSERT_TRUE(encode_image(hdr, ImageFormat::exr, exr, error)) << error;
  const char* body = R"({"width":64,"height":64,"settings":{"vpls":16},"format":"exr"})";
  ASSERT_EQ(c->Put("/v1/scenes/demo/lights/0/texture", solid_png(8, 8, 255, 255, 255), "image/png")->status, 200);
  const Image white = decode(c->Post("/v1/scenes/demo/render", body, "application/json")->body);
  auto t = c->Put("/v1/scenes/demo/lights/0/texture", std::string(exr.begin(), exr.end()), "image/x-exr");
  ASSERT_EQ(t->status, 200) << t->body;
  const Image bright = decode(c->Post("/v1/scenes/demo/render", body, "application/json")->body);
  ASSERT_TRUE(white.is_float());
  ASSERT_TRUE(bright.is_float());
  // The lit floor (not the screen itself) scales with the screen's radiance: about 4 times.
  double w = 0.0, b = 0.0;
  for (int y = 52; y < 60; ++y) {
    for (int x = 16; x < 40; ++x) {
      const std::size_t i = (std::size_t(y) * 64 + std::size_t(x)) * 4;
      w += white.rgba32f[i + 1];
      b += bright.rgba32f[i + 1];
    }
  }
  EXPECT_GT(w, 0.0);
  EXPECT_NEAR(b / w, 4.0, 0.4);
}

TEST(HttpRender, AddedRectLightBrightensTheScene) {
  DaemonProcess d({"--quiet"});
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  const Image before = decode(c->Post("/v1/scenes/demo/render", kSmall, "application/json")->body);
  auto r = c->Post(
      "/v1/scenes/demo/lights",
      R"({"name":"panel","position":[0,1.95,0],"normal":[0,-1,0],"size":[0.8,0.8],"color":[1,1,1],"strength":20})",
      "application/json");
  ASSERT_EQ(r->status, 201) << r->body;
  std::vector<std::string> errors;
  EXPECT_TRUE(matches_contract("POST", "/v1/scenes/{id}/lights", 201, json::parse(r->body), errors))
      << testing::PrintToString(errors);
  auto lights = c->Get("/v1/scenes/demo/lights");
  ASSERT_EQ(lights->status, 200);
  const json l = json::parse(lights->body);
  EXPECT_TRUE(matches_contract("GET", "/v1/scenes/{id}/lights", 200, l, errors))
      << testing::PrintToString(errors);
  EXPECT_EQ(l["lights"].size(), 2u);
  const Image after = decode(c->Post("/v1/scenes/demo/render", kSmall, "application/json")->body);
  const auto b = mean_rgb(before), a = mean_rgb(after);
  EXPECT_GT(a[0] + a[1] + a[2], b[0] + b[1] + b[2]);
}

TEST(HttpRender, EightClientsFiveRendersEachAllSucceed) {
  DaemonProcess& d = shared_daemon();
  ASSERT_TRUE(d.ok());
  std::atomic<int> ok{0};
  std::vector<std::string> failures(8);
  std::vector<std::thread> clients;
  for (int i = 0; i < 8; ++i) {
    clients.emplace_back([&, i] {
      auto c = d.client();
      for (int k = 0; k < 5; ++k) {
        auto r = c->Post("/v1/scenes/demo/render", kSmall, "application/json");
        if (r && r->status == 200 && decode(r->body).width == 64) {
          ++ok;
        } else {
          failures[std::size_t(i)] =
              r ? std::to_string(r->status) + " " + r->body : httplib::to_string(r.error());
        }
      }
    });
  }
  for (auto& t : clients) t.join();
  EXPECT_EQ(ok.load(), 40) << testing::PrintToString(failures);
}

TEST(HttpRender, AFullQueueAnswers429WithRetryAfter) {
  DaemonProcess d({"--queue", "1", "--quiet"});
  ASSERT_TRUE(d.ok());
  std::atomic<int> ok{0}, busy{0}, other{0};
  std::atomic<bool> retry_after{true};
  std::vector<std::thread> clients;
  for (int i = 0; i < 10; ++i) {
    clients.emplace_back([&] {
      auto c = d.client();
      auto r = c->Post("/v1/scenes/demo/render",
                       R"({"width":128,"height":128,"settings":{"vpls":64}})", "application/json");
      if (r && r->status == 200) {
        ++ok;
      } else if (r && r->status == 429) {
        ++busy;
        if (r->get_header_value("Retry-After").empty()) retry_after = false;
        if (json::parse(r->body)["error"]["code"] != "queue_full") retry_after = false;
      } else {
        ++other;
      }
    });
  }
  for (auto& t : clients) t.join();
  EXPECT_GE(ok.load(), 1);
  EXPECT_GE(busy.load(), 1) << "ten at once cannot all fit a queue of one";
  EXPECT_EQ(other.load(), 0);
  EXPECT_TRUE(retry_after);
}

TEST(HttpRender, HealthAndMetrics) {
  DaemonProcess& d = shared_daemon();
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  auto h = c->Get("/v1/health");
  ASSERT_EQ(h->status, 200);
  const json hj = json::parse(h->body);
  std::vector<std::string> errors;
  EXPECT_TRUE(matches_contract("GET", "/v1/health", 200, hj, errors))
      << testing::PrintToString(errors);
  EXPECT_EQ(hj["status"], "ok");
  EXPECT_FALSE(hj["gl"]["renderer"].get<std::string>().empty());
  EXPECT_FALSE(hj["gl"]["version"].get<std::string>().empty());
  ASSERT_EQ(c->Post("/v1/scenes/demo/render", kSmall, "application/json")->status, 200);
  // A request is counted once its answer is sent, so the count may trail the answer a little.
  auto m = c->Get("/metrics");
  for (int i = 0; i < 50 && m->body.find("route=\"/v1/scenes/{id}/render\",status=\"200\"") ==
                                std::string::npos;
       ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    m = c->Get("/metrics");
  }
  ASSERT_EQ(m->status, 200);
  for (const char* needle :
       {"arealight_requests_total{method=\"POST\",route=\"/v1/scenes/{id}/render\",status=\"200\"}",
        "arealight_request_duration_seconds_bucket",
        "arealight_stage_duration_seconds_bucket{stage=\"gbuffer\"", "arealight_queue_depth",
        "arealight_scenes", "arealight_scene_bytes"}) {
    EXPECT_NE(m->body.find(needle), std::string::npos) << needle;
  }
}

}  // namespace
}  // namespace arealight::test

namespace arealight::test {
namespace {

// Sends a render request on a raw socket and hangs up without reading the answer.
void request_and_hang_up(int port, const std::string& body) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(std::uint16_t(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  const std::string req =
      "POST /v1/scenes/demo/render HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
      "Content-Length: " +
      std::to_string(body.size()) + "\r\n\r\n" + body;
  ASSERT_EQ(send(fd, req.data(), req.size(), 0), ssize_t(req.size()));
  close(fd);
}

TEST(HttpRender, AClientThatHangsUpHasItsQueuedFrameCancelled) {
  DaemonProcess d({"--quiet"});
  ASSERT_TRUE(d.ok());
  const std::string heavy = R"({"width":256,"height":256,"settings":{"vpls":256}})";
  for (int i = 0; i < 4; ++i) request_and_hang_up(d.port(), heavy);
  auto c = d.client();
  // The render thread skips what nobody waits for; the daemon keeps serving.
  bool cancelled = false;
  for (int i = 0; i < 100 && !cancelled; ++i) {
    const std::string m = c->Get("/metrics")->body;
    const std::string key = "\narealight_jobs_cancelled_total ";
    const auto at = m.find(key);
    cancelled = at != std::string::npos && std::atoi(m.c_str() + at + key.size()) >= 1;
    if (!cancelled) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_TRUE(cancelled);
  EXPECT_EQ(c->Post("/v1/scenes/demo/render", kSmall, "application/json")->status, 200);
}

}  // namespace
}  // namespace arealight::test
