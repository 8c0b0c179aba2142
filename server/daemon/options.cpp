#include "server/daemon/options.h"

#include <charconv>
#include <cstring>

namespace arealight::daemon {

namespace {

template <typename T>
bool parse_number(const std::string& s, T& out, T lo, T hi) {
  T v{};
  const char* end = s.data() + s.size();
  auto [p, ec] = std::from_chars(s.data(), end, v);
  if (ec != std::errc() || p != end || v < lo || v > hi) return false;
  out = v;
  return true;
}

}  // namespace

std::string usage() {
  return "usage: arealightd [options]\n"
         "  --host ADDR           listen address (default 127.0.0.1)\n"
         "  --port N              port (default 8080; 0 picks a free one and prints it)\n"
         "  --gpu N               EGL device index (default: first hardware device)\n"
         "  --max-upload-mb N     largest request body (default 256)\n"
         "  --max-pixels N        largest width x height of a frame (default 16777216)\n"
         "  --max-vpls N          most virtual point lights per frame (default 4096)\n"
         "  --max-scenes-mb N     memory for scenes and their GPU copies, LRU beyond (default "
         "2048)\n"
         "  --queue N             render jobs allowed to wait; more answer 429 (default 16)\n"
         "  --threads N           HTTP worker threads (default 64)\n"
         "  --token T             bearer token required on every route but /v1/health\n"
         "  --cors ORIGIN...      allow these browser origins (\"*\" for any)\n"
         "  --quiet               no per-request log lines\n"
         "  --web DIR             the viewer's static files, served at / (default: web/ of the "
         "source tree)\n";
}

bool parse_options(int argc, char** argv, Options& out, std::string& error, bool& help) {
  help = false;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&](std::string& v) {
      if (i + 1 >= argc) {
        error = arg + " needs a value";
        return false;
      }
      v = argv[++i];
      return true;
    };
    std::string v;
    auto number = [&](auto& field, auto lo, auto hi) {
      using T = std::remove_reference_t<decltype(field)>;
      if (!value(v)) return false;
      if (!parse_number<T>(v, field, T(lo), T(hi))) {
        error = arg + ": '" + v + "' is not a number in [" + std::to_string(lo) + ", " +
                std::to_string(hi) + "]";
        return false;
      }
      return true;
    };
    if (arg == "--help" || arg == "-h") {
      help = true;
      return true;
    } else if (arg == "--host") {
      if (!value(out.host)) return false;
    } else if (arg == "--port") {
      if (!number(out.port, 0, 65535)) return false;
    } else if (arg == "--gpu") {
      if (!number(out.gpu, -1, 64)) return false;
    } else if (arg == "--max-upload-mb") {
      if (!number(out.max_upload_mb, 1, 1 << 16)) return false;
    } else if (arg == "--max-pixels") {
      if (!number(out.max_pixels, 1LL, 8192LL * 8192LL)) return false;
    } else if (arg == "--max-vpls") {
      if (!number(out.max_vpls, 1, 1 << 16)) return false;
    } else if (arg == "--max-scenes-mb") {
      if (!number(out.max_scenes_mb, 1, 1 << 20)) return false;
    } else if (arg == "--queue") {
      if (!number(out.queue, 1, 1 << 16)) return false;
    } else if (arg == "--threads") {
      if (!number(out.threads, 4, 4096)) return false;
    } else if (arg == "--token") {
      if (!value(out.token)) return false;
      if (out.token.empty()) {
        error = "--token must not be empty";
        return false;
      }
    } else if (arg == "--cors") {
      // Every following argument that is not an option is an origin.
      while (i + 1 < argc && std::strncmp(argv[i + 1], "--", 2) != 0)
        out.cors.emplace_back(argv[++i]);
      if (out.cors.empty()) {
        error = "--cors needs at least one origin";
        return false;
      }
    } else if (arg == "--quiet") {
      out.quiet = true;
    } else if (arg == "--web") {
      if (!value(out.web_dir)) return false;
    } else {
      error = "unknown option " + arg;
      return false;
    }
  }
  return true;
}

}  // namespace arealight::daemon
