// Load benchmark for arealightd: render requests/s with p50/p99 latency, streaming frames/s, and
// the share of a request's time spent outside the pipeline (HTTP, queue, encode). Prints a table
// and writes JSON (--json PATH). Talks to a running daemon (--port) or starts one (--spawn PATH).
#include <httplib.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

using nlohmann::json;
using Clock = std::chrono::steady_clock;

namespace {

struct Args {
  std::string host = "127.0.0.1";
  int port = 8080;
  std::string spawn;  // arealightd to start on a free port
  std::string scene = "demo";
  int size = 256;
  int vpls = 256;
  int clients = 4;
  int requests = 16;  // per client
  int warmup = 3;
  int stream_frames = 60;
  std::string json_path;
};

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double idx = p * double(v.size() - 1);
  const std::size_t lo = std::size_t(idx), hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (v[hi] - v[lo]) * (idx - double(lo));
}

// Sum of the pipeline's own stages in a Server-Timing header (the daemon's queue and encode
// entries are not pipeline time).
double pipeline_ms(const std::string& header, double& queue_ms, double& encode_ms) {
  double sum = 0.0;
  std::stringstream ss(header);
  std::string item;
  while (std::getline(ss, item, ',')) {
    const auto semi = item.find(';');
    std::string name = item.substr(0, semi);
    name.erase(0, name.find_first_not_of(' '));
    const auto d = item.find("dur=");
    const double ms = d == std::string::npos ? 0.0 : std::atof(item.c_str() + d + 4);
    if (name == "queue")
      queue_ms = ms;
    else if (name == "encode")
      encode_ms = ms;
    else
      sum += ms;
  }
  return sum;
}

struct Sample {
  double latency_ms, pipeline_ms, queue_ms, encode_ms;
};

struct Phase {
  std::string name;
  int clients = 0;
  std::vector<Sample> samples;
  int failures = 0;
  double wall_s = 0.0;
  json to_json() const {
    std::vector<double> lat;
    double total = 0, pipe = 0, queue = 0, encode = 0;
    for (const Sample& s : samples) {
      lat.push_back(s.latency_ms);
      total += s.latency_ms;
      pipe += s.pipeline_ms;
      queue += s.queue_ms;
      encode += s.encode_ms;
    }
    const double n = std::max<double>(1.0, double(samples.size()));
    return {{"name", name},
            {"clients", clients},
            {"requests", samples.size()},
            {"failures", failures},
            {"requests_per_s", wall_s > 0 ? double(samples.size()) / wall_s : 0.0},
            {"p50_ms", percentile(lat, 0.5)},
            {"p99_ms", percentile(lat, 0.99)},
            {"mean_ms", total / n},
            {"mean_pipeline_ms", pipe / n},
            {"mean_queue_ms", queue / n},
            {"mean_encode_ms", encode / n},
            {"outside_pipeline_share", total > 0 ? 1.0 - pipe / total : 0.0}};
  }
};

Phase run_renders(const Args& a, int clients, int requests, const std::string& name) {
  Phase phase;
  phase.name = name;
  phase.clients = clients;
  std::mutex mu;
  const std::string body = json{
      {"width", a.size},
      {"height", a.size},
      {"format", "jpeg"},
      {"settings",
       {{"vpls", a.vpls}}}}.dump();
  const std::string path = "/v1/scenes/" + a.scene + "/render";
  const auto t0 = Clock::now();
  std::vector<std::thread> threads;
  for (int c = 0; c < clients; ++c) {
    threads.emplace_back([&] {
      httplib::Client cli(a.host, a.port);
      cli.set_read_timeout(300, 0);
      cli.set_keep_alive(true);
      cli.set_tcp_nodelay(true);  // else Nagle + delayed ACK add ~40 ms to each request
      for (int i = 0; i < requests; ++i) {
        const auto s = Clock::now();
        auto r = cli.Post(path.c_str(), body, "application/json");
        const double ms = std::chrono::duration<double, std::milli>(Clock::now() - s).count();
        std::lock_guard lock(mu);
        if (!r || r->status != 200) {
          ++phase.failures;
          continue;
        }
        Sample smp{ms, 0, 0, 0};
        smp.pipeline_ms =
            pipeline_ms(r->get_header_value("Server-Timing"), smp.queue_ms, smp.encode_ms);
        phase.samples.push_back(smp);
      }
    });
  }
  for (auto& t : threads) t.join();
  phase.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  return phase;
}

json run_stream(const Args& a) {
  httplib::Client cli(a.host, a.port);
  cli.set_read_timeout(600, 0);
  cli.set_tcp_nodelay(true);
  const json path = {{"keyframes",
                      {{{"time", 0}, {"eye", {-0.6, 1.0, 3.3}}, {"target", {0, 0.9, 0}}},
                       {{"time", 2}, {"eye", {0.6, 1.1, 3.0}}, {"target", {0, 0.9, 0}}}}}};
  auto p = cli.Post(("/v1/scenes/" + a.scene + "/paths").c_str(), path.dump(), "application/json");
  if (!p || p->status != 201) return {{"error", "cannot create a camera path"}};
  const std::string url = json::parse(p->body)["stream"].get<std::string>() +
                          "?fps=30&frames=" + std::to_string(a.stream_frames) +
                          "&size=" + std::to_string(a.size) + "x" + std::to_string(a.size) +
                          "&vpls=" + std::to_string(a.vpls);
  std::size_t bytes = 0, frames = 0;
  std::string tail;
  const auto t0 = Clock::now();
  auto r = cli.Get(url.c_str(), [&](const char* data, std::size_t n) {
    bytes += n;
    tail.append(data, n);
    // Count part boundaries as they pass (the closing one ends in "--").
    std::size_t at = 0;
    while ((at = tail.find("--arealightframe\r\n")) != std::string::npos) {
      ++frames;
      tail.erase(0, at + 18);
    }
    if (tail.size() > 64) tail.erase(0, tail.size() - 64);
    return true;
  });
  const double s = std::chrono::duration<double>(Clock::now() - t0).count();
  return {{"frames", frames},
          {"seconds", s},
          {"frames_per_s", s > 0 ? double(frames) / s : 0.0},
          {"megabytes", double(bytes) / 1e6},
          {"ok", bool(r)}};
}

pid_t spawn_daemon(const std::string& exe, int& port) {
  int out[2];
  if (pipe(out) != 0) return -1;
  const pid_t pid = fork();
  if (pid == 0) {
    dup2(out[1], 1);
    close(out[0]);
    execl(exe.c_str(), exe.c_str(), "--port", "0", "--quiet", "--queue", "64",
          static_cast<char*>(nullptr));
    _exit(127);
  }
  close(out[1]);
  std::string line;
  char c;
  while (read(out[0], &c, 1) == 1) {
    if (c == '\n') {
      if (line.find("listening on") != std::string::npos) {
        port = std::atoi(line.c_str() + line.rfind(':') + 1);
        break;
      }
      line.clear();
    } else {
      line += c;
    }
  }
  close(out[0]);
  return pid;
}

}  // namespace

int main(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    auto next = [&]() -> std::string { return i + 1 < argc ? argv[++i] : ""; };
    if (k == "--host")
      a.host = next();
    else if (k == "--port")
      a.port = std::atoi(next().c_str());
    else if (k == "--spawn")
      a.spawn = next();
    else if (k == "--scene")
      a.scene = next();
    else if (k == "--size")
      a.size = std::atoi(next().c_str());
    else if (k == "--vpls")
      a.vpls = std::atoi(next().c_str());
    else if (k == "--clients")
      a.clients = std::atoi(next().c_str());
    else if (k == "--requests")
      a.requests = std::atoi(next().c_str());
    else if (k == "--stream-frames")
      a.stream_frames = std::atoi(next().c_str());
    else if (k == "--json")
      a.json_path = next();
    else {
      std::cerr
          << "usage: load_bench [--port N | --spawn path/to/arealightd] [--host H] [--scene ID]\n"
             "  [--size 256] [--vpls 256] [--clients 4] [--requests 16] [--stream-frames 60] "
             "[--json out.json]\n";
      return 2;
    }
  }
  pid_t child = -1;
  if (!a.spawn.empty()) {
    child = spawn_daemon(a.spawn, a.port);
    if (child < 0 || a.port <= 0) {
      std::cerr << "load_bench: cannot start " << a.spawn << "\n";
      return 1;
    }
  }
  httplib::Client probe(a.host, a.port);
  auto h = probe.Get("/v1/health");
  if (!h || h->status != 200) {
    std::cerr << "load_bench: no healthy daemon at " << a.host << ":" << a.port << "\n";
    return 1;
  }
  const json health = json::parse(h->body);
  run_renders(a, 1, a.warmup, "warmup");  // shader compilation and the scene upload happen here
  const Phase single = run_renders(a, 1, a.requests, "1 client");
  const Phase loaded =
      run_renders(a, a.clients, a.requests, std::to_string(a.clients) + " clients");
  const json stream = run_stream(a);

  std::printf("arealightd load, %dx%d, %d VPLs, scene %s, GL %s\n", a.size, a.size, a.vpls,
              a.scene.c_str(), health["gl"].value("renderer", "?").c_str());
  std::printf(
      "| phase | requests | req/s | p50 ms | p99 ms | pipeline ms | queue ms | encode ms | outside "
      "pipeline |\n");
  std::printf("| --- | --- | --- | --- | --- | --- | --- | --- | --- |\n");
  json phases = json::array();
  for (const Phase* p : {&single, &loaded}) {
    const json j = p->to_json();
    phases.push_back(j);
    std::printf("| %s | %d | %.2f | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f%% |\n", p->name.c_str(),
                j["requests"].get<int>(), j["requests_per_s"].get<double>(),
                j["p50_ms"].get<double>(), j["p99_ms"].get<double>(),
                j["mean_pipeline_ms"].get<double>(), j["mean_queue_ms"].get<double>(),
                j["mean_encode_ms"].get<double>(),
                100.0 * j["outside_pipeline_share"].get<double>());
  }
  std::printf("stream: %d frames in %.2f s = %.2f frames/s\n", stream.value("frames", 0),
              stream.value("seconds", 0.0), stream.value("frames_per_s", 0.0));
  const json out = {
      {"benchmark", "daemon_load"}, {"size", a.size},   {"vpls", a.vpls},  {"scene", a.scene},
      {"gl", health["gl"]},         {"phases", phases}, {"stream", stream}};
  if (!a.json_path.empty()) std::ofstream(a.json_path) << out.dump(2) << "\n";
  if (child > 0) {
    kill(child, SIGTERM);
    int status = 0;
    waitpid(child, &status, 0);
  }
  return single.failures + loaded.failures == 0 ? 0 : 1;
}
