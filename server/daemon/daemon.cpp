#include "server/daemon/daemon.h"

#include <httplib.h>
#include <openssl/evp.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <regex>

#include "renderer/log.h"
#include "renderer/scene/demo.h"
#include "server/daemon/api.h"
#include "server/daemon/connection.h"
#include "server/daemon/frame_request.h"
#include "server/daemon/guarded_server.h"

namespace arealight::daemon {

using Clock = std::chrono::steady_clock;

namespace {

// Per-request state for the logger, which cpp-httplib calls on the worker thread that served it.
thread_local Clock::time_point tl_start{};
thread_local const char* tl_route = nullptr;

// "/v1/scenes/{id}/render" -> "/v1/scenes/([^/]+)/render" and the parameter names in order.
std::string route_regex(const std::string& path, std::vector<std::string>& names) {
  std::string out;
  for (std::size_t i = 0; i < path.size(); ++i) {
    if (path[i] == '{') {
      const std::size_t end = path.find('}', i);
      names.push_back(path.substr(i + 1, end - i - 1));
      out += "([^/]+)";
      i = end;
    } else if (std::string("().[]*+?^$\\|").find(path[i]) != std::string::npos) {
      out += '\\';
      out += path[i];
    } else {
      out += path[i];
    }
  }
  return out;
}

bool equal_constant_time(const std::string& a, const std::string& b) {
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  for (std::size_t i = 0; i < a.size(); ++i)
    diff |= std::uint8_t(a[i] ^ b[i % (b.size() ? b.size() : 1)]);
  return diff == 0;
}

// SHA-256 of a --tokens token, in hex: who owns a scene, in memory and on disk.
std::string token_id(const std::string& token) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int n = 0;
  EVP_Digest(token.data(), token.size(), digest, &n, EVP_sha256(), nullptr);
  static const char* kHex = "0123456789abcdef";
  std::string out;
  for (unsigned int i = 0; i < n; ++i) {
    out += kHex[digest[i] >> 4];
    out += kHex[digest[i] & 15];
  }
  return out;
}

// Percent-decoding a path segment (ids may be any of [A-Za-z0-9._-] but clients may escape).
std::string decode_segment(const std::string& s) {
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '%' && i + 2 < s.size() && std::isxdigit((unsigned char)s[i + 1]) &&
        std::isxdigit((unsigned char)s[i + 2])) {
      out += char(std::stoi(s.substr(i + 1, 2), nullptr, 16));
      i += 2;
    } else {
      out += s[i];
    }
  }
  return out;
}

// The health check, the viewer's static files and the public schemas need no token: a browser
// loads a page before anyone can type one.
bool public_path(const std::string& path) {
  return path == "/v1/health" || path == "/" || path.rfind("/web/", 0) == 0 ||
         path.rfind("/v1/schemas/", 0) == 0;
}

ConnectionLimits connection_limits(const Options& o) {
  ConnectionLimits l;
  l.max_header_bytes = std::size_t(o.max_header_kb) << 10;
  // Content-Length bodies are held to --max-upload-mb by cpp-httplib; this bounds any framing.
  l.max_body_bytes = (o.max_upload_mb << 20) + (64 << 10);
  l.request_timeout_s = o.request_timeout;
  l.threads = o.threads;
  l.reserve = std::max(2, o.threads / 8);
  return l;
}

std::string lower(std::string s) {
  for (char& c : s) c = char(std::tolower((unsigned char)c));
  return s;
}

// "example.com:8080" -> "example.com"; "[::1]:80" -> "[::1]".
std::string host_name(const std::string& host) {
  if (!host.empty() && host[0] == '[') return lower(host.substr(0, host.find(']') + 1));
  return lower(host.substr(0, host.find(':')));
}

// A client's X-Request-Id is kept when it is 1-128 of A-Z a-z 0-9 and . _ ~ : / + = @ -: nothing
// that could break a log line or a header. Else (or without one) a fresh id.
std::string request_id(const httplib::Request& req) {
  constexpr std::size_t kMaxRequestId = 128;
  const std::string given = req.get_header_value("X-Request-Id");
  const bool sane = !given.empty() && given.size() <= kMaxRequestId &&
                    std::all_of(given.begin(), given.end(), [](unsigned char c) {
                      return std::isalnum(c) || std::strchr("._~:/+=@-", c) != nullptr;
                    });
  return sane ? given : random_id();
}

bool is_stream_get(const httplib::Request& req) {
  const std::string suffix = "/stream";
  return req.method == "GET" && req.path.size() > suffix.size() &&
         req.path.compare(req.path.size() - suffix.size(), suffix.size(), suffix) == 0;
}

}  // namespace

const std::vector<Route>& route_table() {
  static const std::vector<Route> routes = {
      {"GET", "/v1/health", &Daemon::health},
      {"GET", "/metrics", &Daemon::metrics},
      {"GET", "/v1/scenes", &Daemon::list_scenes},
      {"POST", "/v1/scenes", &Daemon::create_scene},
      {"PUT", "/v1/scenes/{id}", &Daemon::put_scene},
      {"GET", "/v1/scenes/{id}", &Daemon::get_scene},
      {"DELETE", "/v1/scenes/{id}", &Daemon::delete_scene},
      {"GET", "/v1/scenes/{id}/lights", &Daemon::list_lights},
      {"POST", "/v1/scenes/{id}/lights", &Daemon::add_light},
      {"PUT", "/v1/scenes/{id}/lights/{light}/texture", &Daemon::put_light_texture},
      {"GET", "/v1/scenes/{id}/nodes", &Daemon::list_nodes},
      {"PATCH", "/v1/scenes/{id}/nodes/{node}", &Daemon::patch_node},
      {"POST", "/v1/scenes/{id}/render", &Daemon::render},
      {"GET", "/v1/scenes/{id}/paths", &Daemon::list_paths},
      {"POST", "/v1/scenes/{id}/paths", &Daemon::create_path},
      {"GET", "/v1/scenes/{id}/paths/{path}", &Daemon::get_path},
      {"GET", "/v1/scenes/{id}/paths/{path}/stream", &Daemon::stream_path},
      {"POST", "/v1/scenes/{id}/sessions", &Daemon::create_session},
      {"GET", "/v1/scenes/{id}/sessions/{session}", &Daemon::get_session},
      {"PUT", "/v1/scenes/{id}/sessions/{session}/camera", &Daemon::put_session_camera},
      {"GET", "/v1/scenes/{id}/sessions/{session}/stream", &Daemon::stream_session},
      {"DELETE", "/v1/scenes/{id}/sessions/{session}", &Daemon::delete_session},
      {"GET", "/", &Daemon::web_index},
      {"GET", "/web/{file}", &Daemon::web_file},
      {"GET", "/v1/schemas/{file}", &Daemon::schema_file},
  };
  return routes;
}

Daemon::Daemon(Options options)
    : options_(std::move(options)),
      server_(std::make_unique<GuardedServer>(connection_limits(options_), stopping_)),
      queue_(options_.queue, options_.gpu),
      store_(options_.max_scenes_mb << 20),
      started_(Clock::now()) {
  queue_.on_upload = [this](SceneEntry& e) { store_.enforce_budget(e.id); };
  for (const std::string& t : options_.tokens) token_ids_.push_back(token_id(t));
}

Daemon::~Daemon() {
  stop();
  queue_.stop();
}

double Daemon::uptime_s() const {
  return std::chrono::duration<double>(Clock::now() - started_).count();
}

int Daemon::start(std::string& error) {
  if (!options_.store.empty()) {
    disk_ = std::make_unique<DiskStore>(options_.store, options_.max_store_mb << 20);
    if (!disk_->open(error)) return -1;
    store_.attach(disk_.get(), [this](const StoredMeta& m) { return load_stored(m); });
  }
  if (options_.replica.empty()) {
    char name[256] = {};
    if (gethostname(name, sizeof name - 1) == 0) options_.replica = name;
  }
  queue_.start();
  // Frames are sized on the backend `auto` picks on this context (a failed one renders nothing).
  options_.software_gl = !queue_.gl().ok || queue_.gl().software;
  bool replaced = false;
  store_.put("demo", make_demo_scene(), replaced);
  install_routes();
  int port = options_.port;
  if (port == 0) {
    port = server_->bind_to_any_port(options_.host);
    if (port < 0) port = -1;
  } else if (!server_->bind_to_port(options_.host, port)) {
    port = -1;
  }
  if (port < 0) error = "cannot listen on " + options_.host + ":" + std::to_string(options_.port);
  return port;
}

bool Daemon::serve() {
  if (!stopping_) server_->listen_after_bind();  // a signal during start-up: do not listen at all
  // Every HTTP worker has ended; the render thread may still be inside a long frame.
  return queue_.stop(kShutdownGrace);
}

void Daemon::stop() {
  if (stopping_.exchange(true)) return;
  server_->stop();
}

bool Daemon::host_allowed(const httplib::Request& req) const {
  // DNS rebinding: a page of another site whose name now points here still says its own Host.
  const std::string host = host_name(req.get_header_value("Host"));
  if (host.empty()) return false;
  if (options_.hosts.empty()) {
    return host == "localhost" || host == "127.0.0.1" || host == "[::1]" ||
           host == lower(options_.host) || host == "[" + lower(options_.host) + "]";
  }
  for (const std::string& h : options_.hosts)
    if (h == "*" || lower(h) == host) return true;
  return false;
}

bool Daemon::authorized(const httplib::Request& req) const {
  SceneStore::set_principal("");
  if (options_.token.empty() && options_.tokens.empty()) return true;
  std::string given;
  const std::string h = req.get_header_value("Authorization");
  const std::string prefix = "Bearer ";
  if (h.size() > prefix.size() && h.compare(0, prefix.size(), prefix) == 0) {
    given = h.substr(prefix.size());
  } else if (is_stream_get(req) && req.has_param("access_token")) {
    // A plain <img> cannot send headers: a stream may carry the token in the query instead (only
    // a stream: elsewhere a URL token leaks into logs and histories for nothing).
    given = req.get_param_value("access_token");
  } else {
    return false;
  }
  if (!options_.token.empty() && equal_constant_time(given, options_.token)) return true;
  for (std::size_t i = 0; i < options_.tokens.size(); ++i) {
    if (equal_constant_time(given, options_.tokens[i])) {
      // This worker serves that client until the next request. Its scenes are owned by the
      // token's digest, so the store on disk names no token.
      SceneStore::set_principal(token_ids_[i]);
      return true;
    }
  }
  return false;
}

void Daemon::add_cors_headers(const httplib::Request& req, httplib::Response& res) const {
  if (options_.cors.empty() || !req.has_header("Origin")) return;
  const std::string origin = req.get_header_value("Origin");
  bool allowed = false;
  for (const std::string& o : options_.cors) allowed = allowed || o == "*" || o == origin;
  if (!allowed) return;
  res.set_header("Access-Control-Allow-Origin", origin);
  res.set_header("Vary", "Origin");
  res.set_header("Access-Control-Expose-Headers",
                 "Server-Timing, Location, Retry-After, X-Frame-Index, X-Frame-Count, "
                 "X-Scene-Time, X-Quality-Step, ETag, X-Arealight-Replica, X-Request-Id");
  res.set_header("Timing-Allow-Origin", origin);
}

void Daemon::install_routes() {
  httplib::Server& svr = *server_;
  // The worker pools are GuardedServer's (its own task queue): options_.threads in the main pool.
  svr.set_payload_max_length(options_.max_upload_mb << 20);
  // Headers and body go out as separate writes: without this, Nagle + delayed ACK add ~40 ms.
  svr.set_tcp_nodelay(true);
  // Keep-alive, read and whole-request timeouts are GuardedServer's (guarded_server.h).
  svr.set_write_timeout(10);
  svr.set_pre_routing_handler(
      [this](const httplib::Request& req, httplib::Response& res) {
        return pre_route(req, res) ? httplib::Server::HandlerResponse::Handled
                                   : httplib::Server::HandlerResponse::Unhandled;
      });
  install_error_handler();
  svr.set_exception_handler(
      [](const httplib::Request&, httplib::Response& res, std::exception_ptr) {
        send_error(res, ApiError(500, "internal", "internal error"));
      });
  svr.set_logger(
      [this](const httplib::Request& req, const httplib::Response& res) { log_request(req, res); });
  // Refused by GuardedServer before any route (431): an id of its own (the client's, in the
  // headers it refused, is not read), the replica, and its access-log line.
  server_->on_refused = [this](const httplib::Request& req, httplib::Response& res) {
    const std::string id = random_id();
    set_log_request_id(id);
    res.set_header("X-Request-Id", id);
    if (!options_.replica.empty()) res.set_header("X-Arealight-Replica", options_.replica);
    log_request(req, res);
  };
  for (const Route& r : route_table()) register_route(r);
}

bool Daemon::pre_route(const httplib::Request& req, httplib::Response& res) {
  tl_start = Clock::now();
  tl_route = nullptr;
  SceneStore::set_principal("");
  // Every line logged for this request, and its answer, carry its id.
  const std::string id = request_id(req);
  set_log_request_id(id);
  res.set_header("X-Request-Id", id);
  add_cors_headers(req, res);
  // Which replica answered, behind a balancer (the store makes any of them able to).
  if (!options_.replica.empty()) res.set_header("X-Arealight-Replica", options_.replica);
  if (req.method == "OPTIONS" && !options_.cors.empty()) {
    res.status = 204;
    res.set_header("Access-Control-Allow-Methods", "GET, POST, PUT, PATCH, DELETE, OPTIONS");
    res.set_header("Access-Control-Allow-Headers",
                   "Authorization, Content-Type, Accept, If-Match, X-Request-Id");
    res.set_header("Access-Control-Max-Age", "600");
    return true;
  }
  // Refused before any route: the body, if any, is left unread, so the connection closes.
  auto refuse = [&](const ApiError& e) {
    res.set_header("Connection", "close");
    send_error(res, e);
    return true;
  };
  if (!host_allowed(req)) {
    return refuse(ApiError(421, "misdirected_request",
                           "Host '" + req.get_header_value("Host") +
                               "' is not one this daemon answers to (--allow-host)",
                           "Host"));
  }
  // Inflated bodies escape every size limit the library applies: they are refused unread.
  if (req.has_header("Content-Encoding") &&
      lower(req.get_header_value("Content-Encoding")) != "identity") {
    return refuse(ApiError(415, "unsupported_media_type",
                           "request bodies may not be compressed (Content-Encoding)",
                           "Content-Encoding"));
  }
  // Chunked bodies are not held to --max-upload-mb by cpp-httplib 0.11: a length is required.
  if (req.has_header("Transfer-Encoding")) {
    return refuse(ApiError(411, "length_required",
                           "request bodies need a Content-Length (no Transfer-Encoding)",
                           "Transfer-Encoding"));
  }
  if (!public_path(req.path) && !authorized(req)) {
    res.set_header("WWW-Authenticate", "Bearer");
    return refuse(ApiError(401, "unauthenticated", "a valid bearer token is required"));
  }
  return false;
}

void Daemon::install_error_handler() {
  // A known path asked with a method it does not have: 405 naming the ones it has.
  auto known = std::make_shared<std::vector<std::pair<std::regex, std::string>>>();
  for (const Route& r : route_table()) {
    std::vector<std::string> names;
    known->emplace_back(std::regex(route_regex(r.path, names)), r.method);
  }
  server_->set_error_handler(httplib::Server::HandlerWithResponse(
      [this, known](const httplib::Request& req, httplib::Response& res) {
        if (!res.body.empty() || res.content_provider_)
          return httplib::Server::HandlerResponse::Unhandled;
        std::string allow;
        for (const auto& [re, method] : *known) {
          if (res.status == 404 && std::regex_match(req.path, re) &&
              allow.find(method) == std::string::npos)
            allow += (allow.empty() ? "" : ", ") + method;
        }
        if (!allow.empty()) {
          res.set_header("Allow", allow);
          send_json(res,
                    error_json("method_not_allowed",
                               req.method + " is not allowed on " + req.path + "; use " + allow,
                               "method"),
                    405);
          return httplib::Server::HandlerResponse::Handled;
        }
        std::string message = "error " + std::to_string(res.status);
        if (res.status == 404) message = "no route " + req.method + " " + req.path;
        if (res.status == 400) message = "malformed request";
        if (res.status == 413) {
          message = "the body exceeds this daemon's --max-upload-mb " +
                    std::to_string(options_.max_upload_mb) + " MB";
        }
        send_json(res, error_json(default_error_code(res.status), message, ""), res.status);
        return httplib::Server::HandlerResponse::Handled;
      }));
}

void Daemon::log_request(const httplib::Request& req, const httplib::Response& res) {
  const double seconds = tl_start == Clock::time_point{}
                             ? 0.0
                             : std::chrono::duration<double>(Clock::now() - tl_start).count();
  const char* route = tl_route ? tl_route : "unmatched";
  metrics_.observe_request(req.method, route, res.status, seconds);
  if (!options_.quiet) {
    // Refused by the library before routing (a malformed request): no id was given out.
    if (log_request_id().empty()) set_log_request_id(random_id());
    log(LogLevel::info, "request",
        {{"method", req.method.substr(0, 16)},
         {"path", req.path.substr(0, 200)},
         log_number("status", res.status),
         log_number("bytes", double(res.body.size())),
         log_number("ms", std::round(seconds * 10000.0) / 10.0),
         {"remote", req.remote_addr + ":" + std::to_string(req.remote_port)}});
  }
  set_log_request_id("");
  tl_start = {};
  tl_route = nullptr;
}

void Daemon::register_route(const Route& r) {
  auto names = std::make_shared<std::vector<std::string>>();
  const std::string pattern = route_regex(r.path, *names);
  const char* path = r.path;
  auto handler_fn = r.handler;
  auto handler = [this, names, path, handler_fn](const httplib::Request& req,
                                                 httplib::Response& res) {
    tl_route = path;
    try {
      PathParams params;
      for (std::size_t i = 0; i < names->size() && i + 1 < req.matches.size(); ++i) {
        params[(*names)[i]] = decode_segment(req.matches[i + 1].str());
      }
      (this->*handler_fn)(req, res, params);
    } catch (...) {
      send_failure(res, std::current_exception());
    }
  };
  httplib::Server& svr = *server_;
  const std::string m = r.method;
  if (m == "GET")
    svr.Get(pattern, handler);
  else if (m == "POST")
    svr.Post(pattern, handler);
  else if (m == "PUT")
    svr.Put(pattern, handler);
  else if (m == "PATCH")
    svr.Patch(pattern, handler);
  else if (m == "DELETE")
    svr.Delete(pattern, handler);
}

void Daemon::send_failure(httplib::Response& res, std::exception_ptr failure) {
  // The one place a handler's failure becomes an HTTP answer.
  auto answer = [&](const ApiError& e) {
    if (e.status == 429) {
      res.set_header("Retry-After", "1");
      metrics_.queue_rejected();
    }
    send_error(res, e);
  };
  try {
    std::rethrow_exception(failure);
  } catch (const ApiError& e) {
    answer(e);
  } catch (const StoreError& e) {
    answer(http_error(e));
  } catch (const json::exception& e) {
    send_error(res, ApiError(400, "invalid_argument", std::string("bad JSON value: ") + e.what()));
  } catch (const std::bad_alloc&) {
    send_error(res,
               ApiError(413, "payload_too_large", "the request needs more memory than allowed"));
  } catch (const std::exception& e) {
    log_error(std::string("internal error: ") + e.what());
    send_error(res, ApiError(500, "internal", e.what()));
  }
}

void Daemon::check_workers() const {
  if (server_->nearly_full()) {
    throw ApiError(429, "workers_busy",
                   "every HTTP worker but those kept for health and metrics is busy; retry later");
  }
}

void Daemon::check_can_render() const {
  if (stopping_) shutting_down();
  if (!queue_.gl().ok) throw ApiError(503, "unavailable", "no GL context: " + queue_.gl().error);
}

std::shared_ptr<RenderJob> Daemon::submit_frame(const std::shared_ptr<SceneEntry>& entry,
                                                const Camera& camera,
                                                const RenderSettings& settings, double time, int fd,
                                                bool blocking,
                                                std::optional<double> animation_time) {
  check_can_render();
  auto job = std::make_shared<RenderJob>();
  job->scene = entry;
  job->camera = camera;
  job->settings = settings;
  job->time = time;
  job->animation_time = animation_time;
  if (blocking) {
    if (!queue_.submit_blocking(job, [&] { return !stopping_ && !peer_closed(fd); })) {
      if (stopping_) shutting_down();
      return nullptr;
    }
  } else if (!queue_.submit(job)) {
    throw ApiError(429, "queue_full",
                   "the render queue is full (" + std::to_string(queue_.capacity()) +
                       " waiting); retry later");
  }
  return job;
}

bool Daemon::await_frame(RenderJob& job, int fd) {
  while (!job.wait_for(std::chrono::milliseconds(20))) {
    if (stopping_) {
      job.cancel = true;  // skipped if still queued; a running frame is not waited for
      shutting_down();
    }
    if (peer_closed(fd)) {
      job.cancel = true;  // skipped if still queued; a running frame finishes
      metrics_.job_cancelled();
      return false;
    }
  }
  switch (job.state()) {
    case RenderJob::State::cancelled:
      if (stopping_) shutting_down();
      return false;
    case RenderJob::State::failed:
      throw ApiError(500, "render_failed", "the render failed: " + job.error);
    default:
      return true;
  }
}

void Daemon::record_frame(const RenderJob& job, double encode_ms) {
  for (const StageTiming& s : job.frame.timings) metrics_.observe_stage(s.name, s.ms);
  metrics_.observe_frame(job.queue_ms, encode_ms);
}

}  // namespace arealight::daemon
