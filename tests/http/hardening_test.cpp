// Issue 9's attacks, each over loopback against a real daemon: none may crash it, read its files,
// or take memory or workers past its limits.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>
#include <thread>

#include "support.h"

namespace arealight::test {
namespace {

// A raw TCP connection, for what httplib's client will not send.
class Raw {
 public:
  explicit Raw(int port) {
    fd_ = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(std::uint16_t(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
      close(fd_);
      fd_ = -1;
    }
    timeval tv{20, 0};
    setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  }
  ~Raw() {
    if (fd_ >= 0) close(fd_);
  }
  bool ok() const { return fd_ >= 0; }
  bool send_all(const std::string& s) {
    for (std::size_t at = 0; at < s.size();) {
      const ssize_t n = ::send(fd_, s.data() + at, s.size() - at, MSG_NOSIGNAL);
      if (n <= 0) return false;
      at += std::size_t(n);
    }
    return true;
  }
  // Everything until the peer closes (or 20 s of silence).
  std::string read_all() {
    std::string out;
    char buf[4096];
    for (;;) {
      const ssize_t n = recv(fd_, buf, sizeof buf, 0);
      if (n <= 0) return out;
      out.append(buf, std::size_t(n));
    }
  }
  int fd() const { return fd_; }
  int status() {
    const std::string r = read_all();
    return r.size() > 12 && r.rfind("HTTP/1.1 ", 0) == 0 ? std::atoi(r.c_str() + 9) : -1;
  }

 private:
  int fd_ = -1;
};

std::string request(const std::string& head, const std::string& body = {}) {
  return head + "\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n" + body;
}

std::string error_field(const httplib::Result& r) {
  const json j = json::parse(r->body, nullptr, false);
  if (!j.is_object() || !j["error"]["field"].is_string()) return "";
  return j["error"]["field"].get<std::string>();
}

std::string nested(int depth) { return std::string(std::size_t(depth), '[') + std::string(std::size_t(depth), ']'); }

TEST(HttpHardening, DeeplyNestedJsonIs400AndTheDaemonLives) {
  DaemonProcess d({"--quiet"});
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  const std::string gltf =
      R"({"asset":{"version":"2.0","extras":)" + nested(200000) + "}}";
  auto r = c->Post("/v1/scenes", gltf, "model/gltf+json");
  ASSERT_TRUE(r) << "the daemon died";
  EXPECT_EQ(r->status, 400) << r->body;
  EXPECT_NE(r->body.find("nesting"), std::string::npos) << r->body;
  auto body = c->Post("/v1/scenes/demo/render", R"({"camera":{"name":)" + nested(100000) + "}}",
                      "application/json");
  ASSERT_TRUE(body);
  EXPECT_EQ(body->status, 400);
  EXPECT_EQ(c->Get("/v1/health")->status, 200);
}

TEST(HttpHardening, OnlyMp4MovWebmVideosOpenAndNothingNamedInThem) {
  // A real MP4 on the server's disk, which a DASH manifest or an ffconcat list would name.
  const std::string mp4 = std::string(AREALIGHT_BINARY_DIR) + "/tests/secret_green.mp4";
  const std::string cmd = "ffmpeg -loglevel error -y -f lavfi -i color=c=green:size=32x32:rate=4:"
                          "duration=1 -pix_fmt yuv420p -c:v libx264 '" + mp4 + "' 2>/dev/null";
  if (std::system(cmd.c_str()) != 0) GTEST_SKIP() << "no ffmpeg with libx264";
  DaemonProcess d({"--quiet"});
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  const std::string mpd =
      R"(<?xml version="1.0"?><MPD xmlns="urn:mpeg:dash:schema:mpd:2011" type="static" )"
      R"(mediaPresentationDuration="PT1S" profiles="urn:mpeg:dash:profile:isoff-on-demand:2011">)"
      R"(<Period><AdaptationSet mimeType="video/mp4"><Representation id="0" bandwidth="1000">)"
      R"(<BaseURL>file:)" + mp4 + R"(</BaseURL></Representation></AdaptationSet></Period></MPD>)";
  const std::string concat = "ffconcat version 1.0\nfile '" + mp4 + "'\n";
  for (const std::string& body : {mpd, concat}) {
    auto r = c->Put("/v1/scenes/demo/lights/screen/texture", body, "video/mp4");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 400) << r->body;
    EXPECT_EQ(error_field(r), "body");
  }
  // The file itself, uploaded, is a video.
  auto ok = c->Put("/v1/scenes/demo/lights/screen/texture", read_file(mp4), "video/mp4");
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->status, 200) << ok->body;
}

// Decoded from memory by libavcodec: MOV and WebM open, and B-frames keep every frame.
TEST(HttpHardening, MovWithBFramesAndWebmDecodeEveryFrame) {
  const std::string dir = std::string(AREALIGHT_BINARY_DIR) + "/tests/";
  const std::string mov = dir + "bframes.mov", webm = dir + "clip.webm";
  const std::string src = "-f lavfi -i color=c=red:size=32x32:rate=8:duration=1 ";
  if (std::system(("ffmpeg -loglevel error -y " + src + "-c:v libx264 -bf 2 '" + mov +
                   "' 2>/dev/null && ffmpeg -loglevel error -y " + src + "-c:v libvpx '" + webm +
                   "' 2>/dev/null")
                      .c_str()) != 0)
    GTEST_SKIP() << "no ffmpeg with libx264 and libvpx";
  DaemonProcess d({"--quiet"});
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  for (const auto& [file, type] : {std::pair{mov, "video/quicktime"}, std::pair{webm, "video/webm"}}) {
    auto r = c->Put("/v1/scenes/demo/lights/screen/texture", read_file(file), type);
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 200) << type << ": " << r->body;
    EXPECT_EQ(json::parse(r->body)["texture"]["video"]["frames"], 8) << type;
  }
}

// A video is kept as uploaded and decoded a frame at a time at render time: 40 frames of 512^2
// (40 MiB decoded) fit a 24 MiB budget, counted as the upload plus the decoder's working frames;
// a video whose decoder alone needs more than the budget (2048^2 frames) is 413.
TEST(HttpHardening, VideosAreDecodedAFrameAtATimeAndCountedInTheBudget) {
  const std::string dir = std::string(AREALIGHT_BINARY_DIR) + "/tests/";
  const std::string mp4 = dir + "big_frames.mp4", huge = dir + "huge_frames.mp4";
  const std::string enc = "-pix_fmt yuv420p -c:v libx264 ";
  if (std::system(("ffmpeg -loglevel error -y -f lavfi -i color=c=red:size=512x512:rate=40:"
                   "duration=1 " + enc + "'" + mp4 + "' 2>/dev/null && ffmpeg -loglevel error -y "
                   "-f lavfi -i color=c=red:size=2048x2048:rate=2:duration=1 " + enc + "'" + huge +
                   "' 2>/dev/null").c_str()) != 0)
    GTEST_SKIP() << "no ffmpeg with libx264";
  DaemonProcess d({"--quiet", "--max-scenes-mb", "24"});
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  const auto bytes = [&] { return json::parse(c->Get("/v1/scenes/demo")->body)["bytes"].get<double>(); };
  const double before = bytes();
  auto r = c->Put("/v1/scenes/demo/lights/screen/texture", read_file(mp4), "video/mp4");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  EXPECT_EQ(json::parse(r->body)["texture"]["video"]["frames"], 40);
  const double grown = bytes() - before;
  // One frame on the texture (1 MiB) and the decoder's 512^2 x 32 bytes: far below 40 frames.
  EXPECT_GE(grown, double(1 << 20));
  EXPECT_LT(grown, double(16 << 20)) << "every frame was decoded and held";
  for (double t : {0.5, 0.9, 0.1}) {  // forward, then back to an earlier frame
    auto f = c->Post("/v1/scenes/demo/render",
                     json{{"width", 32}, {"height", 32}, {"settings", {{"vpls", 8}}}, {"time", t}}.dump(),
                     "application/json");
    ASSERT_TRUE(f);
    EXPECT_EQ(f->status, 200) << t;
  }
  auto big = c->Put("/v1/scenes/demo/lights/screen/texture", read_file(huge), "video/mp4");
  ASSERT_TRUE(big);
  EXPECT_EQ(big->status, 413) << big->body;
  EXPECT_EQ(c->Get("/v1/scenes/demo")->status, 200) << "the scene itself stays";
}

TEST(HttpHardening, CompressedAndChunkedBodiesAreRefusedUnread) {
  DaemonProcess d({"--quiet", "--max-upload-mb", "1"});
  ASSERT_TRUE(d.ok());
  {
    Raw raw(d.port());
    ASSERT_TRUE(raw.ok());
    // 2 MiB in chunks: over --max-upload-mb, which cpp-httplib applies only to Content-Length.
    std::string chunks;
    for (int i = 0; i < 32; ++i) chunks += "10000\r\n" + std::string(0x10000, 'x') + "\r\n";
    raw.send_all(request("POST /v1/scenes HTTP/1.1\r\nContent-Type: model/gltf-binary\r\n"
                         "Transfer-Encoding: chunked") +
                 chunks + "0\r\n\r\n");
    EXPECT_EQ(raw.status(), 411);
  }
  {
    Raw raw(d.port());
    raw.send_all(request("POST /v1/scenes HTTP/1.1\r\nContent-Type: model/gltf-binary\r\n"
                         "Content-Encoding: gzip\r\nContent-Length: 4",
                         "\x1f\x8b\x08\x00"));
    EXPECT_EQ(raw.status(), 415);
  }
  EXPECT_EQ(d.client()->Get("/v1/health")->status, 200);
}

TEST(HttpHardening, AHeaderLineIsCutOffAtTheHeaderLimit) {
  DaemonProcess d({"--quiet", "--max-header-kb", "16"});
  ASSERT_TRUE(d.ok());
  Raw raw(d.port());
  ASSERT_TRUE(raw.ok());
  ASSERT_TRUE(raw.send_all("GET /v1/health HTTP/1.1\r\nX-Long: "));
  // 64 MiB with no newline: the daemon stops reading and closes long before, so the writes fail.
  const std::string block(1 << 20, 'a');
  bool refused = false;
  for (int i = 0; i < 64 && !refused; ++i) refused = !raw.send_all(block);
  EXPECT_TRUE(refused) << "the daemon read 64 MiB of one header line";
  // Headers that end, but past the limit: 431 naming them, before any route.
  Raw big(d.port());
  big.send_all("GET /v1/scenes HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Big: " +
               std::string(20 << 10, 'b') + "\r\n\r\n");
  const std::string answer = big.read_all();
  EXPECT_EQ(answer.rfind("HTTP/1.1 431", 0), 0u) << answer.substr(0, 80);
  EXPECT_NE(answer.find("\"field\":\"headers\""), std::string::npos) << answer;
  EXPECT_EQ(d.client()->Get("/v1/health")->status, 200);
}

// The 431, answered before any route, is an answer like the others: the JSON error body, a
// request id of its own (the one in the refused headers is not read), its access-log line.
TEST(HttpHardening, TheHeaderRefusalHasARequestIdAJsonBodyAndALogLine) {
  DaemonProcess d({"--max-header-kb", "4"});
  ASSERT_TRUE(d.ok());
  Raw big(d.port());
  ASSERT_TRUE(big.ok());
  big.send_all("GET /v1/scenes?x=1 HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Request-Id: mine-431\r\n"
               "X-Big: " + std::string(5 << 10, 'b') + "\r\n\r\n");
  const std::string answer = big.read_all();
  ASSERT_EQ(answer.rfind("HTTP/1.1 431", 0), 0u) << answer.substr(0, 80);
  const std::size_t head_end = answer.find("\r\n\r\n");
  ASSERT_NE(head_end, std::string::npos) << answer;
  const std::string head = answer.substr(0, head_end + 2);
  const json body = json::parse(answer.substr(head_end + 4));
  EXPECT_EQ(body["error"]["code"], "header_too_large");
  EXPECT_EQ(body["error"]["field"], "headers");
  EXPECT_NE(head.find("Content-Type: application/json\r\n"), std::string::npos) << head;
  const std::size_t at = head.find("X-Request-Id: ");
  ASSERT_NE(at, std::string::npos) << head;
  const std::string id = head.substr(at + 14, head.find("\r\n", at) - at - 14);
  EXPECT_FALSE(id.empty());
  EXPECT_NE(id, "mine-431");
  // The daemon serves the next request, with an id of its own again.
  auto next = d.client()->Get("/v1/health");
  ASSERT_TRUE(next);
  EXPECT_EQ(next->status, 200);
  EXPECT_NE(next->get_header_value("X-Request-Id"), id);
  ASSERT_EQ(d.terminate(), 0);
  std::string line;
  std::istringstream log(read_file(d.log_path()));
  for (std::string l; std::getline(log, l);)
    if (l.find("request_id=" + id) != std::string::npos) line = l;
  EXPECT_NE(line.find("status=431"), std::string::npos) << line;
  EXPECT_NE(line.find("path=/v1/scenes "), std::string::npos) << line;
  EXPECT_NE(line.find("method=GET"), std::string::npos) << line;
  // A method no route has is logged and counted as OTHER: the request metrics stay bounded.
  DaemonProcess quiet({"--quiet", "--max-header-kb", "4"});
  ASSERT_TRUE(quiet.ok());
  for (const char* method : {"BREW1", "BREW2"}) {
    Raw odd(quiet.port());
    odd.send_all(std::string(method) + " / HTTP/1.1\r\nX-Big: " + std::string(5 << 10, 'b') +
                 "\r\n\r\n");
    EXPECT_EQ(odd.status(), 431);
  }
  const std::string metrics = quiet.client()->Get("/metrics")->body;
  EXPECT_EQ(metrics.find("BREW"), std::string::npos);
  EXPECT_NE(metrics.find("method=\"OTHER\""), std::string::npos) << metrics.substr(0, 2000);
}

TEST(HttpHardening, ManyRangesAreIgnored) {
  auto c = shared_daemon().client();
  std::string ranges = "bytes=0-300";
  // 1000 ranges (6 KB): 4000 would already pass the header limit (400).
  for (int i = 0; i < 1000; ++i) ranges += ",0-300";
  auto r = c->Get("/v1/health", {{"Range", ranges}});
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_LT(r->body.size(), 4096u) << "one copy of the answer, not one per range";
}

TEST(HttpHardening, AnEditedSceneAloneOverTheBudgetIs413) {
  DaemonProcess d({"--quiet", "--max-scenes-mb", "16"});
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  // 2048^2 RGBA8 is 16 MiB decoded, from a PNG of a few KB.
  auto r = c->Put("/v1/scenes/demo/lights/screen/texture", solid_png(2048, 2048, 9, 9, 9),
                  "image/png");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 413) << r->body;
  const json scene = json::parse(c->Get("/v1/scenes/demo")->body);
  EXPECT_LE(scene["bytes"].get<std::size_t>(), std::size_t(16) << 20);
}

TEST(HttpHardening, LightsArePerSceneBoundedByMaxVpls) {
  DaemonProcess d({"--quiet", "--max-vpls", "8"});
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  int added = 0, refused = 0;
  for (int i = 0; i < 20 && !refused; ++i) {
    auto r = c->Post("/v1/scenes/demo/lights",
                     json{{"position", {0, 1.5, 0}}, {"size", {0.1, 0.1}}}.dump(),
                     "application/json");
    if (r->status == 201) ++added;
    if (r->status == 429) ++refused;
  }
  EXPECT_EQ(refused, 1) << "after " << added << " lights";
  const json scene = json::parse(c->Get("/v1/scenes/demo")->body);
  EXPECT_LE(scene["lights"].size(), 8u);
}

TEST(HttpHardening, PathsAndSessionsPerSceneAreBounded) {
  DaemonProcess d({"--quiet", "--max-paths", "3", "--max-sessions", "2"});
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  const std::string path = R"({"keyframes":[{"time":0,"eye":[0,1,3],"target":[0,1,0]},)"
                           R"({"time":1,"eye":[1,1,3],"target":[0,1,0]}]})";
  std::vector<int> statuses;
  for (int i = 0; i < 4; ++i)
    statuses.push_back(c->Post("/v1/scenes/demo/paths", path, "application/json")->status);
  EXPECT_EQ(statuses, (std::vector<int>{201, 201, 201, 429}));
  statuses.clear();
  for (int i = 0; i < 3; ++i)
    statuses.push_back(c->Post("/v1/scenes/demo/sessions", "{}", "application/json")->status);
  EXPECT_EQ(statuses, (std::vector<int>{201, 201, 429}));
}

TEST(HttpHardening, APathOfAHugeDurationIsRefusedNotOverflowed) {
  DaemonProcess d({"--quiet"});
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  for (const char* end : {"1e6", "1e30"}) {
    auto p = c->Post("/v1/scenes/demo/paths",
                     std::string(R"({"keyframes":[{"time":0,"eye":[0,1,3],"target":[0,1,0]},)") +
                         R"({"time":)" + end + R"(,"eye":[1,1,3],"target":[0,1,0]}]})",
                     "application/json");
    ASSERT_EQ(p->status, 201) << p->body;
    const std::string stream = json::parse(p->body)["stream"];
    auto r = c->Get((stream + "?size=16x16&format=ndjson").c_str());
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 400) << end << ": " << r->body.substr(0, 200);
    EXPECT_EQ(error_field(r), "frames");
  }
}

TEST(HttpHardening, APathStreamEndsWhenItsSceneIsDeleted) {
  DaemonProcess d({"--quiet"});
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  ASSERT_EQ(c->Put("/v1/scenes/victim", read_file(std::string(AREALIGHT_SHARED_SCENES) +
                                                  "/cornell-box-original/CornellBox-Original.glb"),
                   "model/gltf-binary")
                ->status,
            201);
  auto p = c->Post("/v1/scenes/victim/paths",
                   R"({"keyframes":[{"time":0,"eye":[0,1,3],"target":[0,1,0]},)"
                   R"({"time":100,"eye":[1,1,3],"target":[0,1,0]}]})",
                   "application/json");
  ASSERT_EQ(p->status, 201) << p->body;
  const std::string stream = json::parse(p->body)["stream"];
  int lines = 0;
  bool deleted = false;
  auto reader = d.client();
  auto r = reader->Get((stream + "?size=8x8&format=ndjson&frames=2000&vpls=4").c_str(),
                       [&](const char* data, std::size_t n) {
                         for (std::size_t i = 0; i < n; ++i) lines += data[i] == '\n';
                         if (lines >= 2 && !deleted) {
                           deleted = true;
                           EXPECT_EQ(d.client()->Delete("/v1/scenes/victim")->status, 204);
                         }
                         return true;
                       });
  ASSERT_TRUE(r);
  EXPECT_TRUE(deleted);
  EXPECT_LT(lines, 2000) << "the stream went on rendering a deleted scene";
}

TEST(HttpHardening, OpenStreamsPerClientAreBounded) {
  DaemonProcess d({"--quiet", "--max-client-streams", "1"});
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  auto s = c->Post("/v1/scenes/demo/sessions", R"({"width":8,"height":8})", "application/json");
  ASSERT_EQ(s->status, 201);
  const std::string stream = json::parse(s->body)["stream"];
  std::atomic<bool> first_open{false}, second_done{false};
  std::thread holder([&] {
    auto h = d.client();
    h->Get(stream.c_str(), [&](const char*, std::size_t) {
      first_open = true;
      while (!second_done) std::this_thread::sleep_for(std::chrono::milliseconds(20));
      return false;  // then drop the stream
    });
    first_open = true;  // (or it failed: do not wait forever)
  });
  while (!first_open) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  // The first stream is still open: a second one from the same address is refused.
  auto second = d.client()->Get(stream.c_str());
  second_done = true;
  holder.join();
  ASSERT_TRUE(second);
  EXPECT_EQ(second->status, 429);
}

TEST(HttpHardening, SlowClientsDoNotStarveHealth) {
  DaemonProcess d({"--quiet", "--threads", "8"});
  ASSERT_TRUE(d.ok());
  std::vector<std::unique_ptr<Raw>> slow;
  for (int i = 0; i < 8; ++i) {
    slow.push_back(std::make_unique<Raw>(d.port()));
    slow.back()->send_all("GET /v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\n");
  }
  // They keep sending a header byte at a time, so no per-recv timeout ever fires.
  std::atomic<bool> done{false};
  std::thread dribble([&] {
    while (!done) {
      for (auto& s : slow) s->send_all("X");
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
    }
  });
  auto r = d.client(60)->Get("/metrics");
  done = true;
  dribble.join();
  ASSERT_TRUE(r) << "no answer while slow clients held the workers";
  EXPECT_EQ(r->status, 200);
}

TEST(HttpHardening, SigtermEndsWithASlowUploadOpen) {
  DaemonProcess d({"--quiet"});
  ASSERT_TRUE(d.ok());
  Raw raw(d.port());
  raw.send_all("PUT /v1/scenes/slow HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: "
               "model/gltf-binary\r\nContent-Length: 1000000\r\n\r\nglTF");
  std::atomic<bool> done{false};
  std::thread dribble([&] {
    while (!done) {
      raw.send_all("x");
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const int status = d.terminate(60);
  done = true;
  dribble.join();
  EXPECT_EQ(status, 0) << "killed after 60 s";
}

// The metrics' gauge `name` (its first sample), or -1.
double gauge(httplib::Client& c, const std::string& name) {
  auto m = c.Get("/metrics");
  if (!m) return -1;
  const std::size_t at = m->body.find("\n" + name + " ");
  return at == std::string::npos ? -1 : std::atof(m->body.c_str() + at + name.size() + 2);
}

// True when nothing came back on `fd` yet: no answer, no close.
bool silent(int fd) {
  pollfd p{fd, short(POLLIN | POLLRDHUP), 0};
  return poll(&p, 1, 0) == 0;
}

// Health and metrics have a pool of their own, and no worker waits for a request's headers: both
// answer while slow uploads hold every worker of the main pool (until the 30 s request timeout)
// and 20 more connections trickle their headers. The old daemon queued them behind the uploads.
TEST(HttpHardening, HealthAndMetricsAnswerWithEveryWorkerHeld) {
  DaemonProcess d({"--quiet", "--threads", "8"});
  ASSERT_TRUE(d.ok());
  std::vector<std::unique_ptr<Raw>> uploads, headers;
  for (int i = 0; i < 8; ++i) {
    uploads.push_back(std::make_unique<Raw>(d.port()));
    ASSERT_TRUE(uploads.back()->send_all(
        "PUT /v1/scenes/slow" + std::to_string(i) +
        " HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: model/gltf-binary\r\n"
        "Content-Length: 1000000\r\n\r\nglTF"));
  }
  for (int i = 0; i < 20; ++i) {
    headers.push_back(std::make_unique<Raw>(d.port()));
    headers.back()->send_all("GET /v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\n");
  }
  std::atomic<bool> done{false};
  std::thread dribble([&] {
    while (!done) {
      for (auto& u : uploads) u->send_all("x");
      for (auto& h : headers) h->send_all("X");
      std::this_thread::sleep_for(std::chrono::milliseconds(300));
    }
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  // Well inside the request timeout that would free a worker of the main pool.
  auto c = d.client(10);
  auto health = c->Get("/v1/health");
  auto metrics = c->Get("/metrics");
  bool held = true;
  for (auto& u : uploads) held = held && silent(u->fd());
  done = true;
  dribble.join();
  ASSERT_TRUE(health) << "no health answer while the workers were held";
  EXPECT_EQ(health->status, 200);
  ASSERT_TRUE(metrics) << "no metrics answer while the workers were held";
  EXPECT_EQ(metrics->status, 200);
  EXPECT_NE(metrics->body.find("arealight_queue_depth"), std::string::npos);
  EXPECT_TRUE(held) << "a slow upload was answered or dropped: the workers were not all held";
}

// SIGTERM with a long frame drawing (about 80 s on llvmpipe here), frames queued behind it and a
// slow upload open: the queued frames are cancelled, the upload dropped, and the running frame
// is abandoned after Daemon::kShutdownGrace (5 s). The old daemon waited for every frame.
TEST(HttpHardening, SigtermEndsWithinItsBoundDuringALongFrame) {
  DaemonProcess d({"--quiet"});
  ASSERT_TRUE(d.ok());
  std::vector<std::thread> renders;
  auto render = [&](const std::string& body) {
    renders.emplace_back([&d, body] {
      d.client(600)->Post("/v1/scenes/demo/render", body, "application/json");
    });
  };
  render(R"({"width":1024,"height":1024,"settings":{"mode":"full","vpls":1024,"march_samples":16}})");
  auto c = d.client();
  for (int i = 0; i < 100 && gauge(*c, "arealight_queue_depth") != 0; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  for (int i = 0; i < 2; ++i) render(R"({"width":64,"height":64})");
  // Two waiting: the long frame is the one drawing.
  bool queued = false;
  for (int i = 0; i < 200 && !queued; ++i) {
    queued = gauge(*c, "arealight_queue_depth") == 2;
    if (!queued) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_TRUE(queued) << "the small frames never waited behind the long one";
  Raw upload(d.port());
  upload.send_all("PUT /v1/scenes/slow HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: "
                  "model/gltf-binary\r\nContent-Length: 1000000\r\n\r\nglTF");
  std::atomic<bool> done{false};
  std::thread dribble([&] {
    while (!done) {
      upload.send_all("x");
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  // The bound: the 5 s grace plus the workers' 250 ms slices, with room for a loaded machine.
  const int status = d.terminate(15);
  done = true;
  dribble.join();
  for (auto& t : renders) t.join();
  EXPECT_EQ(status, 0) << "still running 15 s after SIGTERM (killed)";
}

TEST(HttpHardening, FrameCostIsBounded) {
  auto c = shared_daemon().client();
  // The jittered march's cost is its points; the voxel walk's voxel_res / 8; each anti-aliasing
  // sample is another frame.
  for (const char* settings : {R"({"vpls":4096,"march":"jitter","march_samples":64})",
                               R"({"vpls":4096,"voxel_res":512})", R"({"vpls":4096,"samples":2})"}) {
    auto r = c->Post("/v1/scenes/demo/render",
                     std::string(R"({"width":1024,"height":1024,"settings":)") + settings + "}",
                     "application/json");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 400) << settings;
    EXPECT_NE(r->body.find("--max-frame-cost"), std::string::npos) << r->body;
  }
}

TEST(HttpHardening, JsonBodiesMustSayApplicationJson) {
  auto c = shared_daemon().client();
  for (const char* path : {"/v1/scenes/demo/lights", "/v1/scenes/demo/paths"}) {
    auto r = c->Post(path, R"({"position":[0,1,0],"size":[1,1]})", "text/plain");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 415) << path;
    EXPECT_EQ(error_field(r), "Content-Type");
  }
}

TEST(HttpHardening, ForeignHostHeadersAreRefused) {
  Raw raw(shared_daemon().port());
  raw.send_all("GET /v1/scenes HTTP/1.1\r\nHost: attacker.example\r\nConnection: close\r\n\r\n");
  EXPECT_EQ(raw.status(), 421);
  EXPECT_EQ(shared_daemon().client()->Get("/v1/scenes")->status, 200);
}

TEST(HttpHardening, GeneratedIdsAreUnguessable) {
  auto c = shared_daemon().client();
  const std::string glb = read_file(std::string(AREALIGHT_SHARED_SCENES) + "/cornell-box-original/CornellBox-Original.glb");
  std::set<std::string> ids;
  for (int i = 0; i < 2; ++i) {
    auto r = c->Post("/v1/scenes", glb, "model/gltf-binary");
    ASSERT_EQ(r->status, 201);
    const std::string id = json::parse(r->body)["id"];
    EXPECT_EQ(id.size(), 22u) << id;
    ids.insert(id);
    auto p = c->Post(("/v1/scenes/" + id + "/paths").c_str(),
                     R"({"keyframes":[{"time":0,"eye":[0,1,3],"target":[0,1,0]},)"
                     R"({"time":1,"eye":[1,1,3],"target":[0,1,0]}]})",
                     "application/json");
    ASSERT_EQ(p->status, 201);
    ids.insert(json::parse(p->body)["id"].get<std::string>());
    c->Delete(("/v1/scenes/" + id).c_str());
  }
  EXPECT_EQ(ids.size(), 4u);
  for (const std::string& id : ids) EXPECT_GE(id.size(), 22u) << id;
}

// The daemon's own exit status and stderr for a start that must fail.
std::pair<int, std::string> start_fails(const std::string& args) {
  const std::string log = std::string(AREALIGHT_BINARY_DIR) + "/tests/start_fails.log";
  // One that starts after all is stopped after 20 s (timeout's status 124).
  const std::string cmd = "timeout 20 " AREALIGHT_BINARY_DIR "/server/arealightd --port 0 " + args +
                          " >/dev/null 2>'" + log + "' </dev/null";
  const int s = std::system(cmd.c_str());
  return {WIFEXITED(s) ? WEXITSTATUS(s) : -1, read_file(log)};
}

TEST(HttpHardening, NoTokenOnANonLoopbackAddressRefusesToStart) {
  auto [status, log] = start_fails("--host 0.0.0.0 --quiet");
  EXPECT_EQ(status, 2) << log;
  EXPECT_NE(log.find("--insecure"), std::string::npos) << log;
}

TEST(HttpHardening, TheTokenComesFromTheEnvironmentOrAFile) {
  const std::string file = std::string(AREALIGHT_BINARY_DIR) + "/tests/token.txt";
  std::ofstream(file) << "from-a-file\n";
  DaemonProcess d({"--quiet", "--token-file", file});
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  EXPECT_EQ(c->Get("/v1/scenes")->status, 401);
  c->set_bearer_token_auth("from-a-file");
  EXPECT_EQ(c->Get("/v1/scenes")->status, 200);

  setenv("AREALIGHT_TOKEN", "from-the-env", 1);
  DaemonProcess e({"--quiet"});
  unsetenv("AREALIGHT_TOKEN");
  ASSERT_TRUE(e.ok());
  auto ce = e.client();
  EXPECT_EQ(ce->Get("/v1/scenes")->status, 401);
  ce->set_bearer_token_auth("from-the-env");
  EXPECT_EQ(ce->Get("/v1/scenes")->status, 200);
}

// A frame draws from a snapshot of the scene (copy-on-write): metadata requests and edits (a
// light, a light texture, a path, a session and its camera) answer while a long frame of that
// scene runs. Order, not time, is asserted: they are sent once the frame is drawing (a second
// frame waits behind it) and must all come back before it ends. The old daemon made every edit
// wait for the frame.
TEST(HttpHardening, EditsAndMetadataAnswerDuringALongFrame) {
  DaemonProcess d({"--quiet"});
  ASSERT_TRUE(d.ok());
  std::atomic<int> order{0};
  int render_done = 0;
  std::thread render([&] {
    auto r = d.client(600)->Post(
        "/v1/scenes/demo/render",
        R"({"width":512,"height":512,"settings":{"mode":"full","vpls":256,"march_samples":16}})",
        "application/json");
    render_done = ++order;
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 200);
  });
  auto c = d.client();
  for (int i = 0; i < 100 && gauge(*c, "arealight_queue_depth") != 0; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  std::thread next([&] {
    d.client(600)->Post("/v1/scenes/demo/render", R"({"width":16,"height":16})", "application/json");
  });
  bool drawing = false;
  for (int i = 0; i < 200 && !drawing; ++i) {
    drawing = gauge(*c, "arealight_queue_depth") == 1;
    if (!drawing) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_TRUE(drawing) << "the second frame never waited behind the long one";
  const std::size_t lights_before = json::parse(c->Get("/v1/scenes/demo/lights")->body)["lights"].size();
  std::vector<int> statuses;
  statuses.push_back(c->Get("/v1/scenes/demo")->status);
  statuses.push_back(c->Post("/v1/scenes/demo/lights",
                             R"({"position":[0,1.5,0],"size":[0.2,0.2],"strength":2})",
                             "application/json")->status);
  statuses.push_back(c->Put("/v1/scenes/demo/lights/screen/texture", solid_png(8, 8, 200, 0, 0),
                            "image/png")->status);
  statuses.push_back(c->Post("/v1/scenes/demo/paths",
                             R"({"keyframes":[{"time":0,"eye":[0,1,3],"target":[0,1,0]},)"
                             R"({"time":1,"eye":[1,1,3],"target":[0,1,0]}]})",
                             "application/json")->status);
  auto session = c->Post("/v1/scenes/demo/sessions", R"({"width":16,"height":16})", "application/json");
  statuses.push_back(session->status);
  const std::string sid = json::parse(session->body)["id"];
  statuses.push_back(c->Put(("/v1/scenes/demo/sessions/" + sid + "/camera").c_str(),
                            R"({"eye":[0,1,2]})", "application/json")->status);
  auto lights = c->Get("/v1/scenes/demo/lights");
  const int edits_done = ++order;
  render.join();
  next.join();
  EXPECT_EQ(statuses, (std::vector<int>{200, 201, 200, 201, 201, 200}));
  EXPECT_EQ(json::parse(lights->body)["lights"].size(), lights_before + 1);
  EXPECT_LT(edits_done, render_done) << "the edits waited for the frame";
}

TEST(HttpHardening, WithTokensEachClientSeesOnlyItsOwnScenes) {
  const std::string file = std::string(AREALIGHT_BINARY_DIR) + "/tests/tokens.txt";
  std::ofstream(file) << "# one token a line\nalice-token\nbob-token\n";
  DaemonProcess d({"--quiet", "--tokens", file});
  ASSERT_TRUE(d.ok());
  auto alice = d.client(), bob = d.client();
  alice->set_bearer_token_auth("alice-token");
  bob->set_bearer_token_auth("bob-token");
  const std::string glb =
      read_file(std::string(AREALIGHT_SHARED_SCENES) + "/cornell-box-original/CornellBox-Original.glb");
  auto made = alice->Post("/v1/scenes", glb, "model/gltf-binary");
  ASSERT_EQ(made->status, 201);
  const std::string id = json::parse(made->body)["id"];
  const std::string path = "/v1/scenes/" + id;
  EXPECT_EQ(alice->Get(path.c_str())->status, 200);
  EXPECT_EQ(bob->Get(path.c_str())->status, 404);
  EXPECT_EQ(bob->Post((path + "/render").c_str(), "{}", "application/json")->status, 404);
  EXPECT_EQ(bob->Delete(path.c_str())->status, 404);
  EXPECT_EQ(bob->Put(path.c_str(), glb, "model/gltf-binary")->status, 409);
  for (const auto& s : json::parse(bob->Get("/v1/scenes")->body)["scenes"])
    EXPECT_NE(s["id"], id) << "listed to another client";
  EXPECT_EQ(bob->Get("/v1/scenes/demo")->status, 200) << "the built-in scene is everyone's";
  EXPECT_EQ(alice->Delete(path.c_str())->status, 204);
}

}  // namespace
}  // namespace arealight::test
