#include "server/daemon/options.h"

#include <algorithm>
#include <charconv>
#include <cstdlib>
#include <cstring>
#include <fstream>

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
         "  --max-frame-cost N    largest width x height x VPLs x march samples of a frame\n"
         "                        (default 137438953472)\n"
         "  --max-paths N         camera paths per scene (default 64)\n"
         "  --max-sessions N      live sessions per scene (default 64)\n"
         "  --max-streams N       open streams in all (default: threads / 2)\n"
         "  --max-client-streams N  open streams per client address (default 4)\n"
         "  --request-timeout S   seconds to receive a whole request (default 30)\n"
         "  --max-header-kb N     request line plus headers (default 16)\n"
         "  --allow-host H...     Host header values accepted (default: localhost, 127.0.0.1,\n"
         "                        [::1] and the --host address, any port)\n"
         "  --token T             bearer token required on every route but /v1/health\n"
         "                        (visible in ps: prefer --token-file or AREALIGHT_TOKEN)\n"
         "  --token-file PATH     read the token from a file (its first line)\n"
         "  --tokens PATH         several tokens, one a line: each reads, renders and deletes\n"
         "                        only the scenes it created (and the built-in demo)\n"
         "  --insecure            allow no token on a non-loopback --host\n"
         "  --cors ORIGIN...      allow these browser origins (\"*\" for any)\n"
         "  --quiet               no per-request log lines\n"
         "  --web DIR             the viewer's static files, served at / (default: web/ of the "
         "source tree)\n"
         "  --store DIR           keep every scene, light texture and video on disk (atomic\n"
         "                        writes), loaded on first use; replicas may share DIR\n"
         "  --max-store-mb N      the most the store may hold; more answers 507 (default 0: the\n"
         "                        file system's room)\n"
         "  --replica NAME        named in the X-Arealight-Replica header (default: host name)\n"
         "Every option may come from the environment instead: AREALIGHT_ and its name in capitals\n"
         "with _ for - (AREALIGHT_PORT=8080, AREALIGHT_STORE=/var/lib/arealight/store,\n"
         "AREALIGHT_QUIET=1; lists split on blanks or commas). A flag wins over its variable.\n";
}

namespace {

// Options that take a value, a list, or nothing: the environment variables read for them.
const char* const kValueOptions[] = {"--host",
                                     "--port",
                                     "--gpu",
                                     "--max-upload-mb",
                                     "--max-pixels",
                                     "--max-vpls",
                                     "--max-scenes-mb",
                                     "--queue",
                                     "--threads",
                                     "--max-frame-cost",
                                     "--max-paths",
                                     "--max-sessions",
                                     "--max-streams",
                                     "--max-client-streams",
                                     "--request-timeout",
                                     "--max-header-kb",
                                     "--token",
                                     "--token-file",
                                     "--tokens",
                                     "--web",
                                     "--store",
                                     "--max-store-mb",
                                     "--replica"};
const char* const kListOptions[] = {"--allow-host", "--cors"};
const char* const kSwitches[] = {"--insecure", "--quiet"};

bool parse_args(const std::vector<std::string>& args, const std::vector<std::string>& names,
                Options& out, std::string& error, bool& help);

}  // namespace

std::string env_name(const std::string& option) {
  std::string name = "AREALIGHT_";
  for (char c : option.substr(2)) name += c == '-' ? '_' : char(std::toupper((unsigned char)c));
  return name;
}

bool parse_options(int argc, char** argv, Options& out, std::string& error, bool& help) {
  // The environment first, as if its options came before argv's; each named by its variable.
  std::vector<std::string> args, names;
  auto env = [](const char* option) -> const char* {
    const char* v = std::getenv(env_name(option).c_str());
    return v && *v ? v : nullptr;
  };
  for (const char* o : kValueOptions) {
    if (const char* v = env(o)) {
      args.insert(args.end(), {o, v});
      names.insert(names.end(), {env_name(o), env_name(o)});
    }
  }
  for (const char* o : kListOptions) {
    if (const char* v = env(o)) {
      args.emplace_back(o);
      names.push_back(env_name(o));
      std::string item;
      for (const char* c = v;; ++c) {
        if (*c == '\0' || *c == ',' || *c == ' ' || *c == '\t') {
          if (!item.empty()) {
            args.push_back(item);
            names.push_back(env_name(o));
          }
          item.clear();
          if (*c == '\0') break;
        } else {
          item += *c;
        }
      }
    }
  }
  for (const char* o : kSwitches) {
    if (const char* v = env(o)) {
      const std::string s = v;
      if (s == "1" || s == "true" || s == "yes") {
        args.emplace_back(o);
        names.push_back(env_name(o));
      } else if (!(s == "0" || s == "false" || s == "no")) {
        error = env_name(o) + ": '" + s + "' is not 1/true/yes or 0/false/no";
        return false;
      }
    }
  }
  for (int i = 1; i < argc; ++i) {
    args.emplace_back(argv[i]);
    names.emplace_back(argv[i]);
  }
  return parse_args(args, names, out, error, help);
}

namespace {

bool parse_args(const std::vector<std::string>& args, const std::vector<std::string>& names,
                Options& out, std::string& error, bool& help) {
  help = false;
  const int argc = int(args.size());
  // A list given on the command line replaces the environment's.
  std::vector<std::string> lists_seen;
  for (int i = 0; i < argc; ++i) {
    const std::string& arg = args[std::size_t(i)];
    const std::string& shown = names[std::size_t(i)];

    auto value = [&](std::string& v) {
      if (i + 1 >= argc) {
        error = shown + " needs a value";
        return false;
      }
      v = args[std::size_t(++i)];
      return true;
    };
    std::string v;
    // Every following argument that is not an option goes into `list`, which must get one.
    auto rest = [&](std::vector<std::string>& list, const char* what) {
      const std::string source = shown.rfind("--", 0) == 0 ? "argv" : "env";
      if (std::find(lists_seen.begin(), lists_seen.end(), source + arg) == lists_seen.end()) {
        list.clear();
        lists_seen.push_back(source + arg);
      }
      while (i + 1 < argc && args[std::size_t(i + 1)].rfind("--", 0) != 0)
        list.push_back(args[std::size_t(++i)]);
      if (list.empty()) error = shown + " needs at least one " + what;
      return !list.empty();
    };
    // A token file's line, without the line end or trailing blanks.
    auto trim_end = [](std::string& line) {
      while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
    };
    auto number = [&](auto& field, auto lo, auto hi) {
      using T = std::remove_reference_t<decltype(field)>;
      if (!value(v)) return false;
      if (!parse_number<T>(v, field, T(lo), T(hi))) {
        error = shown + ": '" + v + "' is not a number in [" + std::to_string(lo) + ", " +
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
    } else if (arg == "--max-frame-cost") {
      if (!number(out.max_frame_cost, 1LL, 1LL << 50)) return false;
    } else if (arg == "--max-paths") {
      if (!number(out.max_paths, 1, 1 << 16)) return false;
    } else if (arg == "--max-sessions") {
      if (!number(out.max_sessions, 1, 1 << 16)) return false;
    } else if (arg == "--max-streams") {
      if (!number(out.max_streams, 1, 1 << 16)) return false;
    } else if (arg == "--max-client-streams") {
      if (!number(out.max_client_streams, 1, 1 << 16)) return false;
    } else if (arg == "--request-timeout") {
      if (!number(out.request_timeout, 1, 3600)) return false;
    } else if (arg == "--max-header-kb") {
      if (!number(out.max_header_kb, 1, 1024)) return false;
    } else if (arg == "--allow-host") {
      if (!rest(out.hosts, "host")) return false;
    } else if (arg == "--insecure") {
      out.insecure = true;
    } else if (arg == "--token-file") {
      if (!value(v)) return false;
      std::ifstream in(v);
      if (!in || !std::getline(in, out.token) || out.token.empty()) {
        error = shown + ": cannot read a token from '" + v + "'";
        return false;
      }
      trim_end(out.token);
    } else if (arg == "--tokens") {
      if (!value(v)) return false;
      std::ifstream in(v);
      std::string line;
      while (in && std::getline(in, line)) {
        trim_end(line);
        if (!line.empty() && line[0] != '#') out.tokens.push_back(line);
      }
      if (out.tokens.empty()) {
        error = shown + ": no token in '" + v + "'";
        return false;
      }
    } else if (arg == "--token") {
      if (!value(out.token)) return false;
      if (out.token.empty()) {
        error = shown + " must not be empty";
        return false;
      }
    } else if (arg == "--cors") {
      if (!rest(out.cors, "origin")) return false;
    } else if (arg == "--quiet") {
      out.quiet = true;
    } else if (arg == "--web") {
      if (!value(out.web_dir)) return false;
    } else if (arg == "--store") {
      if (!value(out.store)) return false;
      if (out.store.empty()) {
        error = shown + " needs a directory";
        return false;
      }
    } else if (arg == "--max-store-mb") {
      if (!number(out.max_store_mb, 0, 1 << 30)) return false;
    } else if (arg == "--replica") {
      if (!value(out.replica)) return false;
    } else {
      error = "unknown option " + arg;
      return false;
    }
  }
  if (out.max_streams == 0) out.max_streams = std::max(1, out.threads / 2);
  if (out.max_streams >= out.threads) {
    error = "--max-streams must be below --threads, so requests still find a worker";
    return false;
  }
  if (out.token.empty() && out.tokens.empty() && !out.insecure && !is_loopback(out.host)) {
    error = "--host " + out.host +
            " is not a loopback address: give a token (--token-file, AREALIGHT_TOKEN) or "
            "--insecure";
    return false;
  }
  return true;
}

}  // namespace

bool is_loopback(const std::string& host) {
  return host == "localhost" || host == "::1" || host.rfind("127.", 0) == 0;
}

}  // namespace arealight::daemon
