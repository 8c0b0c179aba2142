#include "server/daemon/options.h"

#include <algorithm>
#include <charconv>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <variant>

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
         "  --frame-memory-mb N   most working memory one frame may need on its backend\n"
         "                        (G-buffer, lighting, voxel grid...); more is 400 (default 2048)\n"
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
         "  --log-format F        text (default) or json: one JSON object per line on stderr,\n"
         "                        with time, level, message, request_id and the fields of each\n"
         "                        line (docs/logging.md)\n"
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
                                     "--frame-memory-mb",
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
                                     "--replica",
                                     "--log-format"};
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

// The options that take one integer in a range, as one table: flag, field, minimum, maximum.
struct NumberOption {
  const char* flag;
  std::variant<int Options::*, std::size_t Options::*, long long Options::*> field;
  long long lo, hi;
};
const NumberOption kNumberOptions[] = {
    {"--port", &Options::port, 0, 65535},
    {"--gpu", &Options::gpu, -1, 64},
    {"--max-upload-mb", &Options::max_upload_mb, 1, 1 << 16},
    {"--max-pixels", &Options::max_pixels, 1, 8192LL * 8192LL},
    {"--max-vpls", &Options::max_vpls, 1, 1 << 16},
    {"--max-scenes-mb", &Options::max_scenes_mb, 1, 1 << 20},
    {"--frame-memory-mb", &Options::frame_memory_mb, 1, 1 << 20},
    {"--queue", &Options::queue, 1, 1 << 16},
    {"--threads", &Options::threads, 4, 4096},
    {"--max-frame-cost", &Options::max_frame_cost, 1, 1LL << 50},
    {"--max-paths", &Options::max_paths, 1, 1 << 16},
    {"--max-sessions", &Options::max_sessions, 1, 1 << 16},
    {"--max-streams", &Options::max_streams, 1, 1 << 16},
    {"--max-client-streams", &Options::max_client_streams, 1, 1 << 16},
    {"--request-timeout", &Options::request_timeout, 1, 3600},
    {"--max-header-kb", &Options::max_header_kb, 1, 1024},
    {"--max-store-mb", &Options::max_store_mb, 0, 1 << 30},
};

// Walks the arguments; each parse step reads the current one and any values it takes.
struct ArgParser {
  const std::vector<std::string>& args;
  const std::vector<std::string>& names;  // how each argument is shown in errors (flag or variable)
  Options& out;
  std::string& error;
  std::size_t i = 0;
  std::vector<std::string> lists_seen;  // a list given on the command line replaces the env's

  const std::string& arg() const { return args[i]; }
  const std::string& shown() const { return names[i]; }
  bool value(std::string& v) {
    if (i + 1 >= args.size()) {
      error = shown() + " needs a value";
      return false;
    }
    v = args[++i];
    return true;
  }
  // Every following argument that is not an option goes into `list`, which must get one.
  bool rest(std::vector<std::string>& list, const char* what) {
    const std::string source = shown().rfind("--", 0) == 0 ? "argv" : "env";
    const std::string& flag = arg();
    if (std::find(lists_seen.begin(), lists_seen.end(), source + flag) == lists_seen.end()) {
      list.clear();
      lists_seen.push_back(source + flag);
    }
    while (i + 1 < args.size() && args[i + 1].rfind("--", 0) != 0) list.push_back(args[++i]);
    if (list.empty()) error = names[i] + " needs at least one " + what;
    return !list.empty();
  }
  bool number(const NumberOption& o) {
    std::string v;
    if (!value(v)) return false;
    const bool ok = std::visit(
        [&](auto field) {
          using T = std::remove_reference_t<decltype(out.*field)>;
          return parse_number<T>(v, out.*field, T(o.lo), T(o.hi));
        },
        o.field);
    if (!ok) {
      error = names[i - 1] + ": '" + v + "' is not a number in [" + std::to_string(o.lo) + ", " +
              std::to_string(o.hi) + "]";
    }
    return ok;
  }
};

// A token file's line, without the line end or trailing blanks.
void trim_end(std::string& line) {
  while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
}

// The options about tokens; false (with `p.error` set) on a bad one.
bool parse_token_option(ArgParser& p) {
  std::string v;
  if (p.arg() == "--token") {
    if (!p.value(p.out.token)) return false;
    if (p.out.token.empty()) p.error = p.names[p.i - 1] + " must not be empty";
    return !p.out.token.empty();
  }
  if (!p.value(v)) return false;
  const std::string& shown = p.names[p.i - 1];
  std::ifstream in(v);
  if (p.args[p.i - 1] == "--token-file") {
    if (!in || !std::getline(in, p.out.token) || p.out.token.empty()) {
      p.error = shown + ": cannot read a token from '" + v + "'";
      return false;
    }
    trim_end(p.out.token);
    return true;
  }
  std::string line;
  while (in && std::getline(in, line)) {
    trim_end(line);
    if (!line.empty() && line[0] != '#') p.out.tokens.push_back(line);
  }
  if (p.out.tokens.empty()) p.error = shown + ": no token in '" + v + "'";
  return !p.out.tokens.empty();
}

// Every option but the numbers; false (with `p.error` set) on a bad or unknown one.
bool parse_other_option(ArgParser& p) {
  const std::string arg = p.arg();
  Options& out = p.out;
  if (arg == "--host") return p.value(out.host);
  if (arg == "--allow-host") return p.rest(out.hosts, "host");
  if (arg == "--cors") return p.rest(out.cors, "origin");
  if (arg == "--token" || arg == "--token-file" || arg == "--tokens") return parse_token_option(p);
  if (arg == "--web") return p.value(out.web_dir);
  if (arg == "--replica") return p.value(out.replica);
  if (arg == "--insecure" || arg == "--quiet") {
    (arg == "--quiet" ? out.quiet : out.insecure) = true;
    return true;
  }
  if (arg == "--store") {
    if (!p.value(out.store)) return false;
    if (out.store.empty()) p.error = p.names[p.i - 1] + " needs a directory";
    return !out.store.empty();
  }
  if (arg == "--log-format") {
    std::string v;
    if (!p.value(v)) return false;
    if (v != "text" && v != "json") {
      p.error = p.names[p.i - 1] + ": '" + v + "' is not text or json";
      return false;
    }
    out.log_format = v == "json" ? LogFormat::json : LogFormat::text;
    return true;
  }
  p.error = "unknown option " + arg;
  return false;
}

// The rules between options, once all are read.
bool check_options(Options& out, std::string& error) {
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

bool parse_args(const std::vector<std::string>& args, const std::vector<std::string>& names,
                Options& out, std::string& error, bool& help) {
  help = false;
  ArgParser p{args, names, out, error};
  for (; p.i < args.size(); ++p.i) {
    const std::string& arg = p.arg();
    if (arg == "--help" || arg == "-h") {
      help = true;
      return true;
    }
    const NumberOption* number = nullptr;
    for (const NumberOption& o : kNumberOptions)
      if (arg == o.flag) number = &o;
    if (!(number ? p.number(*number) : parse_other_option(p))) return false;
  }
  return check_options(out, error);
}

}  // namespace

bool is_loopback(const std::string& host) {
  return host == "localhost" || host == "::1" || host.rfind("127.", 0) == 0;
}

}  // namespace arealight::daemon
