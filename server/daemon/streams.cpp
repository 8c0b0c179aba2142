// Camera paths and live sessions, streamed as multipart/x-mixed-replace JPEG frames (a plain
// <img> plays them) or as JSON lines. One HTTP worker per open stream.
#include <httplib.h>

#include <cmath>
#include <cstdio>

#include "renderer/scene/pose.h"
#include "server/daemon/api.h"
#include "server/daemon/connection.h"
#include "server/daemon/daemon.h"
#include "server/daemon/frame_request.h"

namespace arealight::daemon {

using Clock = std::chrono::steady_clock;

namespace {

constexpr const char* kBoundary = "arealightframe";
// Each part is followed at once by the delimiter that ends it (the last known part by the close
// delimiter), so a reader that goes by boundaries has the whole part as soon as it is sent.
const std::string kOpen = std::string("--") + kBoundary + "\r\n";
const std::string kNext = std::string("\r\n--") + kBoundary + "\r\n";
const std::string kClose = std::string("\r\n--") + kBoundary + "--\r\n";

// What ends a stream whose last part was not known to be last.
std::string close_after(int parts_sent) {
  return parts_sent == 0 ? std::string("--") + kBoundary + "--\r\n" : kClose;
}

// Chromium's <img> shows a part only once it has parsed the next part's headers, and a live
// session may send nothing more for a long time. So each session frame is followed at once by
// a repeat of itself, marked X-Frame-Repeat (clients skip it): its headers make the browser show
// the frame now, and whenever it is itself shown (when the next frame's headers arrive) it
// shows the same picture.
std::string repeat_part(const std::vector<std::uint8_t>& jpeg, int index) {
  std::string out = kNext;
  out += "Content-Type: image/jpeg\r\nContent-Length: " + std::to_string(jpeg.size()) +
         "\r\nX-Frame-Repeat: " + std::to_string(index) + "\r\n\r\n";
  out.append(reinterpret_cast<const char*>(jpeg.data()), jpeg.size());
  return out;
}


double query_number(const httplib::Request& req, const char* key, double def, double lo,
                    double hi) {
  if (!req.has_param(key)) return def;
  const std::string s = req.get_param_value(key);
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || *end != '\0' || !(v >= lo && v <= hi)) {
    char range[96];
    std::snprintf(range, sizeof range, " must be a number in [%g, %g]", lo, hi);
    bad_request(key, std::string(key) + range);
  }
  return v;
}

std::shared_ptr<Session> find_session(SceneEntry& e, const std::string& id) {
  std::shared_lock lock(e.mu);
  auto it = e.sessions.find(id);
  if (it == e.sessions.end())
    throw ApiError(404, "not_found", "no session '" + id + "'", "session");
  return it->second;
}

// A quality step of a live session: step 1 is the interactive frame, `steps` the full settings.
struct Quality {
  int step = 1, steps = 1;
};

// Headers of one part, after its opening delimiter.
std::string part_header(std::size_t bytes, int index, double time, const std::string& timing,
                        Quality q) {
  char head[256];
  std::snprintf(head, sizeof head,
                "Content-Type: image/jpeg\r\nContent-Length: %zu\r\nX-Frame-Index: %d\r\n"
                "X-Scene-Time: %.6f\r\nX-Quality-Step: %d/%d\r\n",
                bytes, index, time, q.step, q.steps);
  return std::string(head) + "Server-Timing: " + timing + "\r\n\r\n";
}

// VPL counts of a session's quality steps: from the interactive count, four times more per step,
// ending at the full count. One step when the interactive count is off or not lower.
std::vector<int> vpl_ladder(int full, int interactive) {
  std::vector<int> out;
  for (long long v = interactive; interactive > 0 && v < full; v *= 4) out.push_back(int(v));
  out.push_back(full);
  return out;
}

double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

// Changes whenever any light video of the scene reaches its next frame at scene time `t`.
std::uint64_t video_tick(SceneEntry& e, double t) {
  std::shared_lock lock(e.mu);
  std::uint64_t tick = 0;
  for (const auto& [texture, video] : e.videos) {
    if (video.frames() <= 0) continue;
    tick = tick * 1000003u + std::uint64_t(video.frame_at(t));
  }
  return tick;
}

// The most frames a second a live session renders for animations alone.
constexpr double kAnimationFps = 30.0;

// Changes whenever an animation of the scene moves geometry on by a frame at scene time `t`
// (never for a scene whose animations move no primitive or light: it holds still).
std::uint64_t animation_tick(SceneEntry& e, double t) {
  std::shared_lock lock(e.mu);
  if (!animates_geometry(*e.scene)) return 0;
  return std::uint64_t(std::floor(std::max(0.0, t) * kAnimationFps)) + 1;
}

struct Encoded {
  std::vector<std::uint8_t> jpeg;
  double ms = 0.0;
};

Encoded encode_jpeg(const Frame& f, int quality) {
  Encoded e;
  const auto t0 = Clock::now();
  std::string error;
  if (!encode_image(f.image, ImageFormat::jpeg, e.jpeg, error, quality)) {
    throw ApiError(500, "encode_failed", "cannot encode the frame: " + error);
  }
  e.ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  return e;
}

// Reads and removes the session-only field from a session body; the rest is a frame request.
int take_interactive_vpls(json& body, int current, const Options& limits) {
  if (!body.contains("interactive_vpls")) return current;
  const long long v = opt_integer(body, "interactive_vpls", "interactive_vpls").value_or(0);
  if (v < 0 || v > limits.max_vpls)
    bad_request("interactive_vpls", "interactive_vpls must be in [0, " +
                                        std::to_string(limits.max_vpls) + "] (0: off)");
  body.erase("interactive_vpls");
  return int(v);
}

// Reads and removes the session-only "animate" field: false holds node animations at `time`.
bool take_animate(json& body, bool current) {
  if (!body.contains("animate")) return current;
  const json& v = body.at("animate");
  if (!v.is_boolean()) bad_request("animate", "animate must be true or false");
  const bool animate = v.get<bool>();
  body.erase("animate");
  return animate;
}

// A path's summary; call with the scene's lock held.
json path_json(const SceneEntry& e, const PathEntry& path) {
  return {
      {"id", path.id},
      {"scene", e.id},
      {"start", path.start},
      {"duration", path.duration},
      {"keyframes", path.keys ? json(path.keys->keys().size()) : json(nullptr)},
      {"animation", path.animation >= 0 ? json(e.scene->animations[std::size_t(path.animation)].name)
                                        : json(nullptr)},
      {"stream", "/v1/scenes/" + e.id + "/paths/" + path.id + "/stream"}};
}

// One frame as a stream part (multipart) or a JSON line (ndjson, with the JPEG when `images`).
std::string format_frame(const Frame& f, const std::vector<std::uint8_t>& jpeg, bool ndjson,
                         bool images, int index, double t, double queue_ms, double encode_ms,
                         Quality q) {
  if (ndjson) {
    json line = {{"frame", index},
                 {"time", t},
                 {"timings", timings_json(f)},
                 {"backend", to_string(f.backend)},
                 {"total_ms", f.total_ms()},
                 {"queue_ms", queue_ms},
                 {"encode_ms", encode_ms},
                 {"width", f.image.width},
                 {"height", f.image.height},
                 {"quality", {{"step", q.step}, {"steps", q.steps}}}};
    if (images) line["image"] = base64_encode(jpeg.data(), jpeg.size());
    return line.dump() + "\n";
  }
  std::string out = part_header(jpeg.size(), index, t, server_timing(f, queue_ms, encode_ms), q);
  out.append(reinterpret_cast<const char*>(jpeg.data()), jpeg.size());
  return out;
}

json session_json(const SceneEntry& e, Session& s, const Camera& cam) {
  return {{"id", s.id},
          {"scene", e.id},
          {"stream", "/v1/scenes/" + e.id + "/sessions/" + s.id + "/stream"},
          {"camera", camera_json(cam)},
          {"width", s.request.settings.width},
          {"height", s.request.settings.height},
          {"view", to_string(s.request.settings.view)},
          {"settings", settings_json(s.request.settings)},
          {"interactive_vpls", s.interactive_vpls},
          {"animate", s.animate},
          {"quality_steps", vpl_ladder(s.request.settings.vpls, s.interactive_vpls).size()}};
}

}  // namespace

void Daemon::open_stream(const std::string& client) {
  check_workers();
  std::lock_guard lock(streams_mu_);
  if (open_streams_ >= options_.max_streams) {
    throw ApiError(429, "too_many_streams",
                   "the daemon has " + std::to_string(open_streams_.load()) +
                       " open streams, its --max-streams",
                   "");
  }
  int& mine = client_streams_[client];
  if (mine >= options_.max_client_streams) {
    throw ApiError(429, "too_many_streams",
                   "this client has " + std::to_string(mine) +
                       " open streams, the daemon's --max-client-streams",
                   "");
  }
  ++mine;
  ++open_streams_;
}

void Daemon::close_stream(const std::string& client) {
  std::lock_guard lock(streams_mu_);
  auto it = client_streams_.find(client);
  if (it != client_streams_.end() && --it->second <= 0) client_streams_.erase(it);
  --open_streams_;
}

void Daemon::create_path(const httplib::Request& req, httplib::Response& res, const PathParams& p) {
  auto e = store_.get(p.at("id"));
  const json body = parse_json_body(req);
  json out;
  {
    std::lock_guard lock(e->mu);  // paths are the entry's, not the scene's: no copy
    if (int(e->paths.size()) >= options_.max_paths) {
      throw ApiError(429, "too_many_paths",
                     "the scene has " + std::to_string(e->paths.size()) +
                         " camera paths, this daemon's --max-paths",
                     "");
    }
    PathEntry path = parse_path(body, *e->scene);
    path.id = random_id();
    out = path_json(*e, path);
    const std::string id = path.id;
    e->paths[id] = std::move(path);
    e->recount_locked();
    persist_op(e, {"path", -1, "", "", id}, body.dump(), std::nullopt);  // --store keeps it
  }
  store_.enforce_budget(e->id);
  res.set_header("Location", out["stream"].get<std::string>());
  send_json(res, out, 201);
}

void Daemon::list_paths(const httplib::Request&, httplib::Response& res, const PathParams& p) {
  auto e = store_.get(p.at("id"));
  json list = json::array();
  std::shared_lock lock(e->mu);
  for (const auto& [id, path] : e->paths) list.push_back(path_json(*e, path));
  send_json(res, {{"paths", list}});
}

void Daemon::get_path(const httplib::Request&, httplib::Response& res, const PathParams& p) {
  auto e = store_.get(p.at("id"));
  std::shared_lock lock(e->mu);
  auto it = e->paths.find(p.at("path"));
  if (it == e->paths.end())
    throw ApiError(404, "not_found", "no camera path '" + p.at("path") + "'", "path");
  send_json(res, path_json(*e, it->second));
}

void Daemon::stream_path(const httplib::Request& req, httplib::Response& res, const PathParams& p) {
  auto e = store_.get(p.at("id"));
  PathEntry path;
  {
    std::shared_lock lock(e->mu);
    auto it = e->paths.find(p.at("path"));
    if (it == e->paths.end())
      throw ApiError(404, "not_found", "no camera path '" + p.at("path") + "'", "path");
    path = it->second;
  }
  const double fps = query_number(req, "fps", 30.0, 0.001, 240.0);
  // The path's own length at this rate, computed in double so a path ending at 1e30 cannot
  // overflow; it is held to the same cap as frames= itself.
  constexpr double kMaxFrames = 100000;
  const double natural = std::floor(double(path.duration) * fps + 1e-6) + 1.0;
  if (!(natural <= kMaxFrames) && !req.has_param("frames")) {
    bad_request("frames", "the path lasts " + std::to_string(natural) + " frames at this fps, " +
                              "more than 100000: ask for fewer with frames= or a lower fps");
  }
  const int count = int(query_number(req, "frames", std::min(natural, kMaxFrames), 1, kMaxFrames));
  const int quality = int(query_number(req, "quality", 90, 1, 100));
  const std::string format = req.has_param("format") ? req.get_param_value("format") : "mjpeg";
  if (format != "mjpeg" && format != "ndjson")
    bad_request("format", "format must be mjpeg or ndjson");
  const std::string images = req.get_param_value("images");
  const bool ndjson_images = images == "1" || images == "true";
  FrameRequest base;
  base.settings.width = base.settings.height = 256;
  const FrameRequest request = parse_frame_query(req, base, options_);
  check_can_render();
  if (int(queue_.depth()) >= queue_.capacity()) {
    throw ApiError(429, "queue_full", "the render queue is full; retry later");
  }
  struct State {
    std::shared_ptr<SceneEntry> entry;
    PathEntry path;
    RenderSettings settings;
    double fps;
    int count, quality, index = 0, fd;
    bool ndjson, images;
    std::shared_ptr<RenderJob> pending;  // the next frame renders while this one is encoded
  };
  {
    std::shared_lock lock(e->mu);
    check_scene_vpls(request.settings, *e->scene, options_);
  }
  open_stream(req.remote_addr);
  auto st = std::make_shared<State>(State{e, path, request.settings, fps, count, quality, 0,
                                          connection_socket(req), format == "ndjson", ndjson_images,
                                          nullptr});
  auto camera_at = [st](double t) {
    std::shared_lock lock(st->entry->mu);
    if (st->path.keys) return st->path.keys->evaluate(float(t), st->path.up);
    const Scene& s = *st->entry->scene;
    return evaluate_camera_animation(s, s.animations[std::size_t(st->path.animation)],
                                     st->path.camera, float(t));
  };
  auto submit = [this, st, camera_at](int index) {
    const double t = st->path.start + index / st->fps;
    return submit_frame(st->entry, camera_at(t), st->settings, t, st->fd, true);
  };
  res.set_header("Cache-Control", "no-cache, no-store");
  res.set_header("X-Frame-Count", std::to_string(count));
  const std::string type = st->ndjson
                               ? "application/x-ndjson"
                               : std::string("multipart/x-mixed-replace; boundary=") + kBoundary;
  res.set_chunked_content_provider(
      type,
      [this, st, submit](std::size_t, httplib::DataSink& sink) {
        try {
          // A deleted, replaced or evicted scene ends its streams: nothing renders outside the
          // budget.
          if (st->index >= st->count || stopping_ || st->entry->dropped) {
            // After the last frame the close delimiter is already out.
            if (!st->ndjson && st->index < st->count) sink.os << close_after(st->index);
            sink.done();
            return true;
          }
          auto job = st->pending ? st->pending : submit(st->index);
          st->pending.reset();
          if (!job || !await_frame(*job, st->fd)) return false;
          if (st->index + 1 < st->count && !st->entry->dropped)
            st->pending = submit(st->index + 1);
          const double t = st->path.start + st->index / st->fps;
          Encoded enc;
          if (!st->ndjson || st->images) enc = encode_jpeg(job->frame, st->quality);
          record_frame(*job, enc.ms);
          std::string out = st->ndjson || st->index > 0 ? std::string() : kOpen;
          out += format_frame(job->frame, enc.jpeg, st->ndjson, st->images, st->index, t,
                              job->queue_ms, enc.ms, Quality{});
          if (!st->ndjson) out += st->index + 1 < st->count ? kNext : kClose;
          ++st->index;
          return sink.write(out.data(), out.size());
        } catch (const std::exception&) {
          return false;  // headers are gone: all that is left is to end the stream
        }
      },
      [this, st, client = req.remote_addr](bool) {
        if (st->pending) {
          st->pending->cancel = true;
          metrics_.frame_dropped();
        }
        close_stream(client);
      });
}

void Daemon::create_session(const httplib::Request& req, httplib::Response& res,
                            const PathParams& p) {
  auto e = store_.get(p.at("id"));
  FrameRequest base;
  base.settings.width = base.settings.height = 256;
  json body = parse_json_body(req);
  const int interactive = take_interactive_vpls(body, 0, options_);
  const bool animate = take_animate(body, true);
  const FrameRequest request = parse_frame_request(body, base, options_, nullptr);
  auto s = std::make_shared<Session>();
  s->request = request;
  s->interactive_vpls = interactive;
  s->animate = animate;
  json out;
  {
    std::lock_guard lock(e->mu);  // sessions are the entry's, not the scene's: no copy
    const Camera cam = resolve_request_camera(
        *e->scene, request.camera, float(request.settings.width) / float(request.settings.height));
    if (int(e->sessions.size()) >= options_.max_sessions) {
      throw ApiError(429, "too_many_sessions",
                     "the scene has " + std::to_string(e->sessions.size()) +
                         " sessions, this daemon's --max-sessions");
    }
    s->id = random_id();
    e->sessions[s->id] = s;
    e->recount_locked();
    out = session_json(*e, *s, cam);
  }
  res.set_header("Location", out["stream"].get<std::string>());
  send_json(res, out, 201);
}

void Daemon::put_session_camera(const httplib::Request& req, httplib::Response& res,
                                const PathParams& p) {
  auto e = store_.get(p.at("id"));
  auto s = find_session(*e, p.at("session"));
  json body = parse_json_body(req);
  FrameRequest current;
  int interactive = 0;
  bool animate = true;
  {
    std::lock_guard lock(s->mu);
    current = s->request;
    interactive = s->interactive_vpls;
    animate = s->animate;
  }
  interactive = take_interactive_vpls(body, interactive, options_);
  animate = take_animate(body, animate);
  const FrameRequest next = parse_frame_request(body, current, options_, nullptr);
  Camera cam;
  {
    std::shared_lock lock(e->mu);
    cam = resolve_request_camera(*e->scene, next.camera,
                                 float(next.settings.width) / float(next.settings.height));
  }
  json out;
  {
    std::lock_guard lock(s->mu);
    s->request = next;
    s->interactive_vpls = interactive;
    s->animate = animate;
    ++s->version;
    out = session_json(*e, *s, cam);
  }
  send_json(res, out);
}

void Daemon::get_session(const httplib::Request&, httplib::Response& res, const PathParams& p) {
  auto e = store_.get(p.at("id"));
  auto s = find_session(*e, p.at("session"));
  FrameRequest request;
  {
    std::lock_guard lock(s->mu);
    request = s->request;
  }
  Camera cam;
  {
    std::shared_lock lock(e->mu);
    cam = resolve_request_camera(*e->scene, request.camera,
                                 float(request.settings.width) / float(request.settings.height));
  }
  std::lock_guard lock(s->mu);
  send_json(res, session_json(*e, *s, cam));
}

void Daemon::delete_session(const httplib::Request&, httplib::Response& res, const PathParams& p) {
  auto e = store_.get(p.at("id"));
  auto s = find_session(*e, p.at("session"));
  s->closed = true;
  std::lock_guard lock(e->mu);
  e->sessions.erase(s->id);
  res.status = 204;
}

void Daemon::stream_session(const httplib::Request& req, httplib::Response& res,
                            const PathParams& p) {
  auto e = store_.get(p.at("id"));
  auto s = find_session(*e, p.at("session"));
  const int max_frames = int(query_number(req, "max_frames", 0, 0, 1e9));
  const int quality = int(query_number(req, "quality", 90, 1, 100));
  const std::string format = req.has_param("format") ? req.get_param_value("format") : "mjpeg";
  if (format != "mjpeg" && format != "ndjson")
    bad_request("format", "format must be mjpeg or ndjson");
  const std::string images = req.get_param_value("images");
  check_can_render();
  struct State {
    std::shared_ptr<SceneEntry> entry;
    std::shared_ptr<Session> session;
    int fd, max_frames, quality;
    bool ndjson, images;
    int index = 0;
    int steps_shown = 0;  // quality steps sent since the last change
    std::uint64_t shown_session = 0, shown_content = 0, shown_video = 0;
    Clock::time_point opened = Clock::now();
  };
  open_stream(req.remote_addr);
  auto st = std::make_shared<State>(State{e, s, connection_socket(req), max_frames, quality,
                                          format == "ndjson", images == "1" || images == "true"});
  res.set_header("Cache-Control", "no-cache, no-store");
  const std::string type = st->ndjson
                               ? "application/x-ndjson"
                               : std::string("multipart/x-mixed-replace; boundary=") + kBoundary;
  res.set_chunked_content_provider(
      type,
      [this, st](std::size_t, httplib::DataSink& sink) {
        try {
          auto end = [&] {
            if (!st->ndjson && !(st->max_frames > 0 && st->index >= st->max_frames))
              sink.os << close_after(st->index);
            sink.done();
            return true;
          };
          if ((st->max_frames > 0 && st->index >= st->max_frames)) return end();
          // Wait for a change (the session's camera or settings, or the scene's content), or
          // refine a still view by its next quality step.
          FrameRequest request;
          int interactive = 0;
          bool animate = true;
          std::uint64_t sv = 0, cv = 0;
          for (;;) {
            if (stopping_ || st->session->closed || st->entry->dropped) return end();
            {
              std::lock_guard lock(st->session->mu);
              sv = st->session->version;
              request = st->session->request;
              interactive = st->session->interactive_vpls;
              animate = st->session->animate;
            }
            cv = st->entry->content_version;
            // A light video and animations advance by wall time: their next frame is a change.
            const double now = request.time + seconds_since(st->opened);
            const std::uint64_t vt = video_tick(*st->entry, now) * 1000003u +
                                     (animate ? animation_tick(*st->entry, now) : 0);
            if (st->index == 0 || sv != st->shown_session || cv != st->shown_content ||
                vt != st->shown_video) {
              st->shown_video = vt;
              st->steps_shown = 0;
              break;
            }
            if (st->steps_shown < int(vpl_ladder(request.settings.vpls, interactive).size())) break;
            if (peer_closed(st->fd)) return false;
            std::this_thread::sleep_for(std::chrono::milliseconds(10));
          }
          const std::vector<int> ladder = vpl_ladder(request.settings.vpls, interactive);
          const Quality q{st->steps_shown + 1, int(ladder.size())};
          RenderSettings settings = request.settings;
          settings.vpls = ladder[std::size_t(st->steps_shown)];
          // Anti-aliasing only in the last step: the ones before it are quick previews.
          if (q.step < q.steps) settings.samples = 1;
          Camera cam;
          {
            std::shared_lock lock(st->entry->mu);
            check_scene_vpls(request.settings, *st->entry->scene, options_);
            cam = resolve_request_camera(
                *st->entry->scene, request.camera,
                float(request.settings.width) / float(request.settings.height));
          }
          const double t = request.time + seconds_since(st->opened);
          auto job = submit_frame(st->entry, cam, settings, t, st->fd, true,
                                  animate ? std::nullopt : std::optional<double>(request.time));
          if (!job || !await_frame(*job, st->fd)) return false;
          Encoded enc;
          if (!st->ndjson || st->images) enc = encode_jpeg(job->frame, st->quality);
          record_frame(*job, enc.ms);
          std::string out = st->ndjson ? std::string() : st->index == 0 ? kOpen : kNext;
          out += format_frame(job->frame, enc.jpeg, st->ndjson, st->images, st->index, t,
                              job->queue_ms, enc.ms, q);
          if (!st->ndjson) {
            const bool last = st->max_frames > 0 && st->index + 1 >= st->max_frames;
            out += last ? kClose : repeat_part(enc.jpeg, st->index);
          }
          st->shown_session = sv;
          st->shown_content = cv;
          ++st->steps_shown;
          ++st->index;
          return sink.write(out.data(), out.size());
        } catch (const std::exception&) {
          return false;
        }
      },
      [this, client = req.remote_addr](bool) { close_stream(client); });
}

}  // namespace arealight::daemon
