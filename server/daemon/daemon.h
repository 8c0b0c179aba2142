// arealightd: the HTTP face of the renderer. Routes parse and validate, the render queue renders,
// HTTP threads encode and stream.
#pragma once

#include <atomic>
#include <chrono>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "server/daemon/api.h"
#include "server/daemon/disk_store.h"
#include "server/daemon/frame_request.h"
#include "server/daemon/metrics.h"
#include "server/daemon/options.h"
#include "server/daemon/render_queue.h"
#include "server/daemon/scene_store.h"

namespace httplib {
class DataSink;
class Server;
struct Request;
struct Response;
}  // namespace httplib

namespace arealight::daemon {

class GuardedServer;

// Path parameters by the names the route's pattern gives them ("{id}" -> "id").
using PathParams = std::map<std::string, std::string>;

class Daemon;
struct Route {
  const char* method;  // GET, POST, PUT, PATCH, DELETE
  const char* path;    // as the OpenAPI document spells it: /v1/scenes/{id}
  void (Daemon::*handler)(const httplib::Request&, httplib::Response&, const PathParams&);
};

// The API's table of contents: every route the daemon registers, and nothing else.
const std::vector<Route>& route_table();

class Daemon {
 public:
  explicit Daemon(Options options);
  ~Daemon();
  Daemon(const Daemon&) = delete;
  Daemon& operator=(const Daemon&) = delete;

  // Starts the render thread and binds; returns the port (the picked one for port 0) or -1.
  int start(std::string& error);
  // How long, after stop(), serve() waits for a frame still running on the render thread.
  static constexpr std::chrono::milliseconds kShutdownGrace{5000};

  // Serves until stop(); returns when the listener closed, the HTTP workers ended and the render
  // thread stopped: true, or false when a frame still ran after kShutdownGrace (the caller
  // exits without it: a GL draw cannot be interrupted).
  bool serve();
  // Stops accepting, ends streams after their current frame, cancels waiting jobs. Thread-safe.
  void stop();

  // Handlers (public so the route table can name them).
  void health(const httplib::Request&, httplib::Response&, const PathParams&);
  void metrics(const httplib::Request&, httplib::Response&, const PathParams&);
  void list_scenes(const httplib::Request&, httplib::Response&, const PathParams&);
  void create_scene(const httplib::Request&, httplib::Response&, const PathParams&);
  void put_scene(const httplib::Request&, httplib::Response&, const PathParams&);
  void get_scene(const httplib::Request&, httplib::Response&, const PathParams&);
  void delete_scene(const httplib::Request&, httplib::Response&, const PathParams&);
  void list_lights(const httplib::Request&, httplib::Response&, const PathParams&);
  void add_light(const httplib::Request&, httplib::Response&, const PathParams&);
  void put_light_texture(const httplib::Request&, httplib::Response&, const PathParams&);
  void list_nodes(const httplib::Request&, httplib::Response&, const PathParams&);
  void patch_node(const httplib::Request&, httplib::Response&, const PathParams&);
  void render(const httplib::Request&, httplib::Response&, const PathParams&);
  void list_paths(const httplib::Request&, httplib::Response&, const PathParams&);
  void create_path(const httplib::Request&, httplib::Response&, const PathParams&);
  void get_path(const httplib::Request&, httplib::Response&, const PathParams&);
  void stream_path(const httplib::Request&, httplib::Response&, const PathParams&);
  void create_session(const httplib::Request&, httplib::Response&, const PathParams&);
  void get_session(const httplib::Request&, httplib::Response&, const PathParams&);
  void put_session_camera(const httplib::Request&, httplib::Response&, const PathParams&);
  void stream_session(const httplib::Request&, httplib::Response&, const PathParams&);
  void delete_session(const httplib::Request&, httplib::Response&, const PathParams&);
  // The web viewer's static files and the JSON Schemas it builds its controls from.
  void web_index(const httplib::Request&, httplib::Response&, const PathParams&);
  void web_file(const httplib::Request&, httplib::Response&, const PathParams&);
  void schema_file(const httplib::Request&, httplib::Response&, const PathParams&);

 private:
  void install_routes();
  // Before any route: the request id, CORS, and the refusals of a bad Host, a compressed or
  // chunked body, a missing token.
  // True when it answered the request itself.
  bool pre_route(const httplib::Request& req, httplib::Response& res);
  // 404 and 405 of paths no route takes, and the library's own refusals, as JSON errors.
  void install_error_handler();
  // After each answer: the metrics and the request's log line.
  void log_request(const httplib::Request& req, const httplib::Response& res);
  void register_route(const Route& route);
  // A handler's exception as its JSON error answer (the status each kind of failure gets).
  void send_failure(httplib::Response& res, std::exception_ptr failure);
  bool authorized(const httplib::Request& req) const;
  bool host_allowed(const httplib::Request& req) const;
  // Counts an open stream of `client`; throws 429 past --max-streams or --max-client-streams.
  void open_stream(const std::string& client);
  void close_stream(const std::string& client);
  // Throws 429 when the workers left are the ones kept for quick requests (health, metrics):
  // a render or a stream would hold one for a long time.
  void check_workers() const;
  void add_cors_headers(const httplib::Request& req, httplib::Response& res) const;
  std::shared_ptr<SceneEntry> store_scene(const std::string& id, const httplib::Request& req,
                                          bool& replaced);
  // A scene from an upload (a request's, or one kept in --store); not yet in the store.
  std::shared_ptr<SceneEntry> import_upload(const std::string& id, const Upload& upload);
  // --store: the upload and its edits replayed in order.
  std::shared_ptr<SceneEntry> load_stored(const StoredMeta& meta);
  // Records an edit made to `e` (from the edit's `then`, its lock held): a new ETag, and with
  // --store the edit on disk.
  void persist_op(const std::shared_ptr<SceneEntry>& e, StoredOp op, const std::string& content,
                  const std::optional<std::string>& if_match);
  // One edit kept in --store, made again on a scene loaded from it.
  void replay_op(SceneEntry& e, const StoredOp& op);
  // A light texture body decoded (an image, or a video opened with its first frame), within the
  // room `e` has left in the budget.
  LightTexture read_light_texture(const SceneEntry& e, const std::string& type,
                                  const std::string& body) const;
  // An open stream of a camera path or a live session (streams.cpp), and its next part written
  // to `sink`: false ends the stream.
  struct PathStream;
  struct SessionStream;
  bool next_path_part(PathStream& st, httplib::DataSink& sink);
  bool next_session_part(SessionStream& st, httplib::DataSink& sink);
  // Waits until a live session has something new to show (a change, or a quality step left).
  enum class StreamStep { show, end, gone };
  StreamStep await_session_change(SessionStream& st);
  // Throws ApiError 503 while stopping or without a GL context: what rendering needs.
  void check_can_render() const;
  // Queues one frame. Throws ApiError 429 (queue full, unless `blocking`: then waits for room),
  // 503 (stopping, no GL). Null when `fd`'s client went away while waiting for room.
  std::shared_ptr<RenderJob> submit_frame(const std::shared_ptr<SceneEntry>& entry,
                                          const Camera& camera, const RenderSettings& settings,
                                          double time, int fd, bool blocking,
                                          std::optional<double> animation_time = std::nullopt);
  // Waits for it, cancelling when `fd`'s client goes away (then false). Throws 500 on failure.
  bool await_frame(RenderJob& job, int fd);
  void record_frame(const RenderJob& job, double encode_ms);
  double uptime_s() const;
  // /v1/health's "memory": the scene budget and what holds it, the frames' limit and what the
  // render thread holds, the process' resident size.
  json memory_json() const;
  std::string web_dir() const;

  Options options_;
  std::unique_ptr<GuardedServer> server_;
  RenderQueue queue_;
  SceneStore store_;
  std::unique_ptr<DiskStore> disk_;     // --store DIR
  std::vector<std::string> token_ids_;  // SHA-256 of each --tokens token: the scene owners
  Metrics metrics_;
  std::atomic<bool> stopping_{false};
  std::atomic<int> open_streams_{0};
  std::mutex streams_mu_;
  std::map<std::string, int> client_streams_;  // open streams by client address
  std::chrono::steady_clock::time_point started_;
};

}  // namespace arealight::daemon
