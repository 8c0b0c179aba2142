// The daemon's command line: where it listens and the limits it enforces on every client.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "renderer/log.h"

namespace arealight::daemon {

struct Options {
  std::string host = "127.0.0.1";
  int port = 8080;  // 0: pick a free port and print it
  int gpu = -1;     // EGL device index, -1: the first hardware device, else software
  std::size_t max_upload_mb = 256;
  long long max_pixels = 4096LL * 4096LL;  // width x height of one frame
  int max_vpls = 4096;  // also bounds the lights of a scene: each takes at least one VPL
  // width x height x VPLs x march samples of one frame (2^37: 1024^2 x 4096 x 32 passes)
  long long max_frame_cost = 1LL << 37;
  int max_paths = 64;       // camera paths per scene
  int max_sessions = 64;    // live sessions per scene
  int max_streams = 0;      // open streams in all; 0: threads / 2
  int max_client_streams = 4;  // open streams per client address
  int request_timeout = 30;    // seconds to receive a whole request (headers and body)
  int max_header_kb = 16;      // request line plus headers
  std::vector<std::string> hosts;  // Host header values accepted; empty: the listen address,
                                   // localhost and 127.0.0.1 (with the port)
  std::vector<std::string> tokens;  // --tokens FILE: each token owns the scenes it creates
  bool insecure = false;       // allow no token on a non-loopback address
  std::size_t max_scenes_mb = 2048;  // scenes plus their GPU copies, LRU evicted beyond it
  // One frame's working memory on the backend that renders it (renderer/frame_bytes.h), checked
  // before it is queued; the render thread keeps it (each backend its own) beside the scenes'.
  std::size_t frame_memory_mb = 2048;
  int queue = 16;                    // render jobs waiting; more answer 429
  int threads = 64;   // HTTP workers: open streams plus idle keep-alive connections hold one each
  std::string token;  // bearer token; empty: no authentication (--token, --token-file or
                      // AREALIGHT_TOKEN)
  std::vector<std::string> cors;  // allowed origins ("*" for any); empty: CORS off
  bool quiet = false;             // no per-request log lines
  LogFormat log_format = LogFormat::text;  // --log-format json: one JSON object per line
  std::string web_dir;            // the viewer's static files; empty: the source tree's web/
  std::string store;              // --store DIR: scenes kept on disk; empty: in memory only
  std::size_t max_store_mb = 0;   // the most --store may hold; 0: the file system's room
  std::string replica;            // named in X-Arealight-Replica; empty: the host name
  // Not an option: set by the daemon from its GL context before it serves (software GL: `auto`
  // sends every frame to the CPU backend), so the frame memory check sizes the frame on the
  // backend resolve_backend picks.
  bool software_gl = true;
};

// Parses the environment (AREALIGHT_PORT=8080 for --port 8080, AREALIGHT_MAX_UPLOAD_MB for
// --max-upload-mb, lists split on blanks or commas, a switch set by 1/true/yes), then argv, whose
// options win. Returns false with `error` set on a bad option; sets `help` for --help.
bool parse_options(int argc, char** argv, Options& out, std::string& error, bool& help);
// The environment variable of an option: "--max-upload-mb" -> "AREALIGHT_MAX_UPLOAD_MB".
std::string env_name(const std::string& option);
std::string usage();
bool is_loopback(const std::string& host);

}  // namespace arealight::daemon
