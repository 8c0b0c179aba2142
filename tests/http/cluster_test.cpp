// Two arealightd replicas on one --store behind Debian's nginx with the repository's own routing
// (docker/nginx/arealight.conf, as compose uses it), all on loopback ports, no Docker: ids are
// unique, a scene sticks to one replica, a replica killed with SIGKILL loses no scene, a restarted
// one lists and renders its scenes identically, and an upload cut off halfway leaves no scene.
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <stdlib.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <thread>

#include "support.h"

namespace arealight::test {
namespace {

namespace fs = std::filesystem;

const char* kNginx = "/usr/sbin/nginx";
const char* kFrame = R"({"width":64,"height":64,"settings":{"vpls":32}})";

struct TempDir {
  fs::path path;
  TempDir() {
    std::string t = std::string(AREALIGHT_BINARY_DIR) + "/tests/cluster-XXXXXX";
    path = mkdtemp(t.data());
  }
  ~TempDir() { fs::remove_all(path); }
};

// The repository's nginx routing with only the two marked lines replaced: the upstream's servers
// (the same parameters, one line per daemon) and the listen address.
std::string routing_for(const std::vector<int>& daemons, int listen, std::string& error) {
  const std::string conf = read_file(AREALIGHT_SOURCE_DIR "/docker/nginx/arealight.conf");
  std::smatch m;
  const std::regex server_line(R"(\n\s*server arealightd:8080([^;]*);\s*# arealight-upstream\n)");
  const std::regex listen_line(R"(\n\s*listen 8080;\s*# arealight-listen\n)");
  if (!std::regex_search(conf, m, server_line)) {
    error = "no '# arealight-upstream' server line in docker/nginx/arealight.conf";
    return "";
  }
  std::string servers = "\n";
  for (int port : daemons)
    servers += "  server 127.0.0.1:" + std::to_string(port) + m[1].str() + ";\n";
  std::string out = std::regex_replace(conf, server_line, servers);
  if (!std::regex_search(out, listen_line)) {
    error = "no '# arealight-listen' line in docker/nginx/arealight.conf";
    return "";
  }
  return std::regex_replace(out, listen_line,
                            "\n  listen 127.0.0.1:" + std::to_string(listen) + ";\n");
}

// Debian's nginx in the foreground, unprivileged where the test is, every path under `dir`.
class Nginx {
 public:
  Nginx(const fs::path& dir, const std::string& routing, int port) : port_(port) {
    fs::create_directories(dir / "temp");
    std::string conf = "daemon off;\nworker_processes 1;\npid " + (dir / "nginx.pid").string() +
                       ";\nerror_log " + (dir / "error.log").string() + " warn;\n";
    // As root nginx would hand its workers to "nobody", who cannot write the temp directory.
    if (geteuid() == 0) conf += "user root;\n";
    conf += "events { worker_connections 256; }\nhttp {\n";
    for (const char* t : {"client_body", "proxy", "fastcgi", "uwsgi", "scgi"})
      conf += std::string("  ") + t + "_temp_path " + (dir / "temp" / t).string() + ";\n";
    conf += "  access_log " + (dir / "access.log").string() + ";\n" + routing + "\n}\n";
    std::ofstream(dir / "nginx.conf") << conf;
    log_ = (dir / "error.log").string();
    pid_ = fork();
    if (pid_ == 0) {
      execl(kNginx, kNginx, "-p", dir.c_str(), "-c", (dir / "nginx.conf").c_str(), "-e",
            log_.c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
    // Ready when it answers (a health check passes through to a daemon).
    httplib::Client c("127.0.0.1", port_);
    c.set_connection_timeout(1, 0);
    for (int i = 0; i < 100 && !ok_; ++i) {
      auto r = c.Get("/v1/health");
      ok_ = r && r->status == 200;
      if (!ok_) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  }
  ~Nginx() {
    if (pid_ <= 0) return;
    kill(pid_, SIGTERM);
    int status = 0;
    waitpid(pid_, &status, 0);
  }
  bool ok() const { return ok_; }
  const std::string& log() const { return log_; }

 private:
  pid_t pid_ = -1;
  int port_;
  bool ok_ = false;
  std::string log_;
};

// Sends a request's headers and the first half of its body, then leaves the connection open: the
// caller decides what happens to the other half (nothing: the socket is closed, or the server
// dies).
int send_half(int port, const std::string& path, const std::string& body) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(std::uint16_t(port));
  if (connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    close(fd);
    return -1;
  }
  const std::string head =
      "POST " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\n" +
      "Content-Type: model/gltf-binary\r\nContent-Length: " + std::to_string(body.size()) +
      "\r\n\r\n" + body.substr(0, body.size() / 2);
  if (send(fd, head.data(), head.size(), MSG_NOSIGNAL) != ssize_t(head.size())) {
    close(fd);
    return -1;
  }
  return fd;
}

struct Rendered {
  std::string replica;
  std::string image;
  int status = 0;
};

Rendered render(httplib::Client& c, const std::string& id) {
  auto r = c.Post(("/v1/scenes/" + id + "/render").c_str(), kFrame, "application/json");
  if (!r) return {};
  return {r->get_header_value("X-Arealight-Replica"), r->body, r->status};
}

std::vector<std::string> stored_scene_ids(httplib::Client& c) {
  std::vector<std::string> ids;
  auto r = c.Get("/v1/scenes");
  if (!r || r->status != 200) return ids;
  const json body = json::parse(r->body);
  for (const json& s : body["scenes"])
    if (s["id"] != "demo") ids.push_back(s["id"]);
  std::sort(ids.begin(), ids.end());
  return ids;
}

TEST(HttpCluster, TwoReplicasOnOneStoreBehindNginx) {
  ASSERT_TRUE(fs::exists(kNginx)) << "nginx is missing: scripts/setup.sh installs it";
  TempDir store, web;
  const int pa = free_port(), pb = free_port(), pn = free_port();
  ASSERT_TRUE(pa > 0 && pb > 0 && pn > 0 && pa != pb && pb != pn && pa != pn);
  // nginx sends the upstream's name as Host.
  auto replica = [&](const std::string& name, int port) {
    return std::make_unique<DaemonProcess>(std::vector<std::string>{
        "--port", std::to_string(port), "--store", store.path.string(), "--replica", name,
        "--allow-host", "arealight", "127.0.0.1", "localhost", "--quiet"});
  };
  auto a = replica("a", pa), b = replica("b", pb);
  ASSERT_TRUE(a->ok() && b->ok()) << "see " << a->log_path() << " and " << b->log_path();
  std::string error;
  const std::string routing = routing_for({pa, pb}, pn, error);
  ASSERT_FALSE(routing.empty()) << error;
  Nginx nginx(web.path, routing, pn);
  ASSERT_TRUE(nginx.ok()) << read_file(nginx.log());
  httplib::Client c("127.0.0.1", pn);
  c.set_read_timeout(120, 0);

  // 8 uploads through nginx (POST: each goes to either replica) get 8 distinct URL-safe ids.
  const std::string glb =
      read_file(AREALIGHT_SHARED_SCENES "/cornell-box-original/CornellBox-Original.glb");
  std::vector<std::string> ids;
  auto upload = [&] {
    auto r = c.Post("/v1/scenes", glb, "model/gltf-binary");
    if (!r || r->status != 201) return false;
    ids.push_back(json::parse(r->body)["id"]);
    return true;
  };
  for (int i = 0; i < 8; ++i) ASSERT_TRUE(upload());
  EXPECT_EQ(std::set<std::string>(ids.begin(), ids.end()).size(), 8u);
  for (const std::string& id : ids)
    EXPECT_TRUE(std::regex_match(id, std::regex("[A-Za-z0-9_-]{22}"))) << id;

  // Every render of a scene comes from one replica; both replicas serve some scenes.
  std::map<std::string, Rendered> first;
  std::set<std::string> serving;
  auto render_three = [&](const std::string& id) {
    const Rendered r0 = render(c, id);
    ASSERT_EQ(r0.status, 200) << id;
    for (int k = 0; k < 2; ++k) {
      const Rendered r = render(c, id);
      ASSERT_EQ(r.status, 200);
      EXPECT_EQ(r.replica, r0.replica) << "scene " << id << " moved between replicas";
      EXPECT_EQ(r.image, r0.image);
    }
    first[id] = r0;
    serving.insert(r0.replica);
  };
  for (const std::string& id : ids) render_three(id);
  // Random ids land on one replica alone with probability 2^-7: then more scenes, until both
  // serve (each further one halves the chance again).
  for (int extra = 0; serving.size() < 2 && extra < 24; ++extra) {
    ASSERT_TRUE(upload());
    render_three(ids.back());
  }
  EXPECT_EQ(serving, (std::set<std::string>{"a", "b"}));

  // A camera path on every scene, made by the replica that serves it.
  std::map<std::string, std::string> paths;
  for (const std::string& id : ids) {
    auto r =
        c.Post(("/v1/scenes/" + id + "/paths").c_str(),
               R"({"keyframes":[{"time":0,"eye":[0,1,3],"target":[0,1,0]}]})", "application/json");
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 201) << r->body;
    paths[id] = json::parse(r->body)["id"];
  }

  // a dies without a word: every scene still renders through nginx, identically, now from b,
  // and its camera path is there.
  a->kill_hard();
  for (const std::string& id : ids) {
    const Rendered r = render(c, id);
    ASSERT_EQ(r.status, 200) << id;
    EXPECT_EQ(r.replica, "b");
    EXPECT_EQ(r.image, first[id].image) << id << " (was on " << first[id].replica << ")";
    auto p = c.Get(("/v1/scenes/" + id + "/paths/" + paths[id]).c_str());
    ASSERT_TRUE(p);
    EXPECT_EQ(p->status, 200) << id << " (was on " << first[id].replica << ")";
  }

  // a restarts on the same port and store: it lists every scene and renders each identically.
  a = replica("a", pa);
  ASSERT_TRUE(a->ok()) << "see " << a->log_path();
  auto ca = a->client();
  std::vector<std::string> sorted = ids;
  std::sort(sorted.begin(), sorted.end());
  EXPECT_EQ(stored_scene_ids(*ca), sorted);
  for (const std::string& id : ids) {
    const Rendered r = render(*ca, id);
    ASSERT_EQ(r.status, 200);
    EXPECT_EQ(r.image, first[id].image) << id;
  }

  // An upload cut off halfway: through nginx the client goes away; straight to b, b is killed
  // while it waits for the rest. Neither leaves a scene, in the listing or in the store.
  const int via_nginx = send_half(pn, "/v1/scenes", glb);
  ASSERT_GE(via_nginx, 0);
  const int direct = send_half(pb, "/v1/scenes", glb);
  ASSERT_GE(direct, 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  close(via_nginx);
  b->kill_hard();
  close(direct);
  b = replica("b", pb);
  ASSERT_TRUE(b->ok()) << "see " << b->log_path();
  EXPECT_EQ(stored_scene_ids(*b->client()), sorted);
  EXPECT_EQ(stored_scene_ids(c), sorted);
  std::size_t folders = 0;
  for (const auto& f : fs::directory_iterator(store.path / "scenes")) folders += f.is_directory();
  EXPECT_EQ(folders, ids.size());
  for (const std::string& id : ids) {
    const Rendered r = render(c, id);
    ASSERT_EQ(r.status, 200);
    EXPECT_EQ(r.image, first[id].image) << id;
  }
}

}  // namespace
}  // namespace arealight::test
