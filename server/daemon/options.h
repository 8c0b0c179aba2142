// The daemon's command line: where it listens and the limits it enforces on every client.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace arealight::daemon {

struct Options {
  std::string host = "127.0.0.1";
  int port = 8080;  // 0: pick a free port and print it
  int gpu = -1;     // EGL device index, -1: the first hardware device, else software
  std::size_t max_upload_mb = 256;
  long long max_pixels = 4096LL * 4096LL;  // width x height of one frame
  int max_vpls = 4096;
  std::size_t max_scenes_mb = 2048;  // scenes plus their GPU copies, LRU evicted beyond it
  int queue = 16;                    // render jobs waiting; more answer 429
  int threads = 64;   // HTTP workers: open streams plus idle keep-alive connections hold one each
  std::string token;  // bearer token; empty: no authentication
  std::vector<std::string> cors;  // allowed origins ("*" for any); empty: CORS off
  bool quiet = false;             // no per-request log lines
  std::string web_dir;            // the viewer's static files; empty: the source tree's web/
};

// Parses argv. Returns false with `error` set on a bad option; sets `help` for --help.
bool parse_options(int argc, char** argv, Options& out, std::string& error, bool& help);
std::string usage();

}  // namespace arealight::daemon
