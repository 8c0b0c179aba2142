// Bad requests get the right status and a JSON error naming the field; nothing crashes the daemon.
#include <gtest/gtest.h>

#include "support.h"

namespace arealight::test {
namespace {

struct BadRequest {
  const char* method;
  std::string path;
  std::string content_type;
  std::string body;
  int status;
  const char* field;  // nullptr: any (or none)
};

httplib::Result send(httplib::Client& c, const BadRequest& b) {
  const std::string m = b.method;
  if (m == "GET") return c.Get(b.path.c_str());
  if (m == "DELETE") return c.Delete(b.path.c_str());
  if (m == "PUT") return c.Put(b.path.c_str(), b.body, b.content_type.c_str());
  return c.Post(b.path.c_str(), b.body, b.content_type.c_str());
}

TEST(HttpErrors, TableOfBadRequests) {
  DaemonProcess& d = shared_daemon();
  ASSERT_TRUE(d.ok()) << d.log_path();
  auto c = d.client();
  auto created = c->Post("/v1/scenes/demo/paths",
                         R"({"keyframes":[{"time":0,"eye":[0,1,3],"target":[0,1,0]}]})",
                         "application/json");
  ASSERT_EQ(created->status, 201);
  const std::string p1 = json::parse(created->body)["stream"];  // ids are random
  const std::string json_t = "application/json";
  const std::vector<BadRequest> table = {
      {"POST", "/v1/scenes/demo/render", json_t, "{not json", 400, nullptr},
      {"POST", "/v1/scenes/demo/render", json_t, "[1,2]", 400, nullptr},
      {"POST", "/v1/scenes/demo/render", json_t, R"({"width":0})", 400, "width"},
      {"POST", "/v1/scenes/demo/render", json_t, R"({"width":"big"})", 400, "width"},
      {"POST", "/v1/scenes/demo/render", json_t, R"({"width":100000,"height":100000})", 400,
       "width"},
      {"POST", "/v1/scenes/demo/render", json_t, R"({"settings":{"vpls":0}})", 400,
       "settings.vpls"},
      {"POST", "/v1/scenes/demo/render", json_t, R"({"settings":{"vpls":999999}})", 400,
       "settings.vpls"},
      {"POST", "/v1/scenes/demo/render", json_t, R"({"settings":{"mode":"magic"}})", 400,
       "settings.mode"},
      {"POST", "/v1/scenes/demo/render", json_t, R"({"settings":{"levels":99}})", 400,
       "settings.levels"},
      {"POST", "/v1/scenes/demo/render", json_t, R"({"settings":{"vpl":16}})", 400, "settings.vpl"},
      {"POST", "/v1/scenes/demo/render", json_t, R"({"settings":{"interleave":5}})", 400,
       "settings.interleave"},
      {"POST", "/v1/scenes/demo/render", json_t, R"({"view":"xray"})", 400, "view"},
      {"POST", "/v1/scenes/demo/render", json_t, R"({"format":"gif"})", 400, "format"},
      {"POST", "/v1/scenes/demo/render", json_t, R"({"camera":"nope"})", 400, "camera"},
      {"POST", "/v1/scenes/demo/render", json_t, R"({"camera":7})", 400, "camera"},
      {"POST", "/v1/scenes/demo/render", json_t, R"({"eye":[1,2]})", 400, "eye"},
      {"POST", "/v1/scenes/demo/render", json_t, R"({"eye":[1,1,1],"target":[1,1,1]})", 400,
       "target"},
      {"POST", "/v1/scenes/demo/render", json_t, R"({"fov":300})", 400, "fov"},
      {"POST", "/v1/scenes/demo/render", json_t, R"({"surprise":1})", 400, "surprise"},
      {"POST", "/v1/scenes/demo/render", "text/plain", "hello", 415, "Content-Type"},
      {"POST", "/v1/scenes/nope/render", json_t, "{}", 404, "id"},
      {"GET", "/v1/scenes/nope", "", "", 404, "id"},
      {"DELETE", "/v1/scenes/nope", "", "", 404, "id"},
      {"GET", "/v1/nothing-here", "", "", 404, nullptr},
      {"POST", "/v1/scenes", "text/plain", "hello", 415, "Content-Type"},
      {"POST", "/v1/scenes", "model/gltf-binary", "glTF garbage that is not a glb", 400, "body"},
      {"POST", "/v1/scenes", "model/gltf-binary", "", 400, "body"},
      {"POST", "/v1/scenes", "model/gltf+json",
       R"({"asset":{"version":"2.0"},"buffers":[{"uri":"../../../etc/passwd","byteLength":10}]})",
       400, "body"},
      {"PUT", "/v1/scenes/bad%20id!", "model/gltf-binary", "x", 400, "id"},
      {"GET", "/v1/scenes/demo/lights/0", "", "", 404, nullptr},
      {"PUT", "/v1/scenes/demo/lights/9/texture", "image/png", "x", 404, "light"},
      {"PUT", "/v1/scenes/demo/lights/0/texture", "image/png", "not a png", 400, "body"},
      {"PUT", "/v1/scenes/demo/lights/0/texture", "text/plain", "x", 415, "Content-Type"},
      {"POST", "/v1/scenes/demo/lights", json_t, R"({"size":[1,1]})", 400, "position"},
      {"POST", "/v1/scenes/demo/lights", json_t, R"({"position":[0,1,0],"size":[-1,1]})", 400,
       "size"},
      {"POST", "/v1/scenes/demo/lights", json_t,
       R"({"position":[0,1,0],"size":[1,1],"normal":[0,0,0]})", 400, "normal"},
      {"POST", "/v1/scenes/demo/lights", json_t,
       R"({"position":[0,1,0],"size":[1,1],"texture":"!!!"})", 400, "texture"},
      {"POST", "/v1/scenes/demo/paths", json_t, R"({})", 400, "keyframes"},
      {"POST", "/v1/scenes/demo/paths", json_t, R"({"keyframes":[]})", 400, "keyframes"},
      {"POST", "/v1/scenes/demo/paths", json_t,
       R"({"keyframes":[{"eye":[0,0,1],"target":[0,0,0]}]})", 400, "keyframes[0].time"},
      {"POST", "/v1/scenes/demo/paths", json_t,
       R"({"keyframes":[{"time":1,"eye":[0,0,1],"target":[0,0,0]},{"time":0,"eye":[0,0,2],"target":[0,0,0]}]})",
       400, "keyframes[1].time"},
      {"POST", "/v1/scenes/demo/paths", json_t, R"({"keyframes":[{"time":0,"eye":[0,0,1]}]})", 400,
       "keyframes[0]"},
      {"POST", "/v1/scenes/demo/paths", json_t, R"({"animation":"none"})", 400, "animation"},
      {"GET", "/v1/scenes/demo/paths/p999/stream", "", "", 404, "path"},
      {"GET", p1 + "?fps=0", "", "", 400, "fps"},
      {"GET", p1 + "?size=big", "", "", 400, "size"},
      {"GET", p1 + "?size=64x64&vpls=lots", "", "", 400, "settings.vpls"},
      {"GET", p1 + "?format=gif", "", "", 400, "format"},
      {"PUT", "/v1/scenes/demo/sessions/v999/camera", json_t, "{}", 404, "session"},
      {"GET", "/v1/scenes/demo/sessions/v999/stream", "", "", 404, "session"},
      {"POST", "/v1/scenes/demo/sessions", json_t, R"({"height":-4})", 400, "height"},
  };
  for (const BadRequest& b : table) {
    SCOPED_TRACE(std::string(b.method) + " " + b.path + " " + b.body);
    auto r = send(*c, b);
    ASSERT_TRUE(r) << "the daemon answers";
    EXPECT_EQ(r->status, b.status) << r->body;
    EXPECT_EQ(r->get_header_value("Content-Type"), "application/json");
    const json e = json::parse(r->body, nullptr, false);
    ASSERT_FALSE(e.is_discarded()) << r->body;
    SchemaValidator v(AREALIGHT_SOURCE_DIR "/proto");
    std::vector<std::string> errors;
    EXPECT_TRUE(v.validate("schemas/error.json", e, errors)) << testing::PrintToString(errors);
    if (b.field) {
      EXPECT_EQ(e["error"]["field"], b.field) << r->body;
    }
  }
  EXPECT_EQ(c->Get("/v1/health")->status, 200) << "still serving";
}

TEST(HttpErrors, TokenGuardsEveryRouteButHealth) {
  DaemonProcess d({"--token", "s3cret", "--quiet"});
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  EXPECT_EQ(c->Get("/v1/health")->status, 200);
  for (const char* path : {"/v1/scenes", "/metrics", "/v1/scenes/demo"}) {
    auto r = c->Get(path);
    EXPECT_EQ(r->status, 401) << path;
    EXPECT_EQ(json::parse(r->body)["error"]["code"], "unauthenticated");
  }
  EXPECT_EQ(c->Post("/v1/scenes/demo/render", "{}", "application/json")->status, 401);
  c->set_bearer_token_auth("wrong");
  EXPECT_EQ(c->Get("/v1/scenes")->status, 401);
  c->set_bearer_token_auth("s3cret");
  EXPECT_EQ(c->Get("/v1/scenes")->status, 200);
  // A plain <img> cannot send headers: a stream GET may carry the token in its query, nothing else.
  EXPECT_EQ(d.client()->Get("/v1/scenes?access_token=s3cret")->status, 401);
  EXPECT_EQ(d.client()->Get("/v1/scenes/demo/paths/nope/stream?access_token=s3cret")->status, 404)
      << "authorized, then no such path";
  EXPECT_EQ(d.client()->Get("/v1/scenes/demo/paths/nope/stream?access_token=wrong")->status, 401);
}

TEST(HttpErrors, BodyOverTheUploadLimitIs413) {
  DaemonProcess d({"--max-upload-mb", "1", "--quiet"});
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  auto r = c->Post("/v1/scenes", std::string(3 << 20, 'x'), "model/gltf-binary");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 413);
  EXPECT_EQ(json::parse(r->body)["error"]["code"], "payload_too_large");
  EXPECT_EQ(d.client()->Get("/v1/health")->status, 200);
}

TEST(HttpErrors, DaemonLimitsOnPixelsAndVpls) {
  DaemonProcess d({"--max-pixels", "4096", "--max-vpls", "32", "--quiet"});
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  auto big = c->Post("/v1/scenes/demo/render",
                     R"({"width":128,"height":128,"settings":{"vpls":16}})", "application/json");
  EXPECT_EQ(big->status, 400);
  EXPECT_EQ(json::parse(big->body)["error"]["field"], "width");
  auto vpls = c->Post("/v1/scenes/demo/render",
                      R"({"width":64,"height":64,"settings":{"vpls":64}})", "application/json");
  EXPECT_EQ(vpls->status, 400);
  EXPECT_EQ(json::parse(vpls->body)["error"]["field"], "settings.vpls");
  EXPECT_EQ(c->Post("/v1/scenes/demo/render", R"({"width":64,"height":64,"settings":{"vpls":16}})",
                    "application/json")
                ->status,
            200);
}

TEST(HttpErrors, CorsAnswersPreflightAndExposesTimings) {
  DaemonProcess d({"--cors", "http://viewer.example", "--quiet"});
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  httplib::Headers origin = {{"Origin", "http://viewer.example"}};
  auto pre = c->Options("/v1/scenes/demo/render", origin);
  ASSERT_TRUE(pre);
  EXPECT_EQ(pre->status, 204);
  EXPECT_EQ(pre->get_header_value("Access-Control-Allow-Origin"), "http://viewer.example");
  auto r = c->Post("/v1/scenes/demo/render", origin,
                   R"({"width":32,"height":32,"settings":{"vpls":16}})", "application/json");
  ASSERT_EQ(r->status, 200);
  EXPECT_EQ(r->get_header_value("Timing-Allow-Origin"), "http://viewer.example");
  EXPECT_NE(r->get_header_value("Access-Control-Expose-Headers").find("Server-Timing"),
            std::string::npos);
  auto other = c->Get("/v1/health", {{"Origin", "http://evil.example"}});
  EXPECT_TRUE(other->get_header_value("Access-Control-Allow-Origin").empty());
}

TEST(HttpErrors, GarbageBodiesNeverCrashTheDaemon) {
  DaemonProcess& d = shared_daemon();
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  std::string junk;
  std::uint32_t x = 12345;
  for (int i = 0; i < 4096; ++i) {
    x = x * 1103515245u + 12345u;
    junk += char(x >> 24);
  }
  const std::vector<std::pair<std::string, std::string>> targets = {
      {"/v1/scenes", "model/gltf-binary"},
      {"/v1/scenes", "model/gltf+json"},
      {"/v1/scenes", "multipart/form-data; boundary=xyz"},
      {"/v1/scenes/demo/render", "application/json"},
      {"/v1/scenes/demo/lights", "application/json"},
      {"/v1/scenes/demo/paths", "application/json"},
      {"/v1/scenes/demo/sessions", "application/json"}};
  for (const auto& [path, type] : targets) {
    for (const std::string& body : {junk, std::string("glTF") + junk, std::string("{\"") + junk}) {
      auto r = c->Post(path.c_str(), body, type.c_str());
      ASSERT_TRUE(r) << path;
      EXPECT_GE(r->status, 400) << path;
      EXPECT_LT(r->status, 500) << path << " " << r->body;
    }
  }
  auto t = c->Put("/v1/scenes/demo/lights/0/texture", std::string("\x89PNG\r\n\x1a\n") + junk,
                  "image/png");
  EXPECT_EQ(t->status, 400);
  auto v = c->Put("/v1/scenes/demo/lights/0/texture", junk, "video/mp4");
  EXPECT_EQ(v->status, 400);
  EXPECT_EQ(c->Get("/v1/health")->status, 200);
}

}  // namespace
}  // namespace arealight::test
