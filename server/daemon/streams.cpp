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

// How a stream is sent: multipart JPEG parts, or JSON lines (with the JPEG when `images`).
struct StreamFormat {
  bool ndjson = false;
  bool images = false;
  int quality = 90;
  std::string content_type() const {
    return ndjson ? "application/x-ndjson"
                  : std::string("multipart/x-mixed-replace; boundary=") + kBoundary;
  }
};

StreamFormat stream_format(const httplib::Request& req) {
  StreamFormat f;
  f.quality = int(query_number(req, "quality", 90, 1, 100));
  const std::string format = req.has_param("format") ? req.get_param_value("format") : "mjpeg";
  if (format != "mjpeg" && format != "ndjson")
    bad_request("format", "format must be mjpeg or ndjson");
  f.ndjson = format == "ndjson";
  const std::string images = req.get_param_value("images");
  f.images = images == "1" || images == "true";
  return f;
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
std::uint64_t video_tick(const SceneEntry& e, double t) {
  return e.read([t](const SceneEntry& x) {
    std::uint64_t tick = 0;
    for (const auto& [texture, video] : x.videos) {
      if (video.frames() <= 0) continue;
      tick = tick * 1000003u + std::uint64_t(video.frame_at(t));
    }
    return tick;
  });
}

// The most frames a second a live session renders for animations alone.
constexpr double kAnimationFps = 30.0;

// Changes whenever an animation of the scene moves geometry on by a frame at scene time `t`
// (never for a scene whose animations move no primitive or light: it holds still).
std::uint64_t animation_tick(const SceneEntry& e, double t) {
  if (!e.read([](const SceneEntry& x) { return animates_geometry(*x.scene); })) return 0;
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

// The frames of a path's stream: its own length at `fps` unless frames= says, at most 100000.
int path_frame_count(const httplib::Request& req, const PathEntry& path, double fps) {
  // Computed in double so a path ending at 1e30 cannot overflow; held to the cap of frames=.
  constexpr double kMaxFrames = 100000;
  const double natural = std::floor(double(path.duration) * fps + 1e-6) + 1.0;
  if (!(natural <= kMaxFrames) && !req.has_param("frames")) {
    bad_request("frames", "the path lasts " + std::to_string(natural) + " frames at this fps, " +
                              "more than 100000: ask for fewer with frames= or a lower fps");
  }
  return int(query_number(req, "frames", std::min(natural, kMaxFrames), 1, kMaxFrames));
}

// The camera of a path at scene time `t`: its keyframes, or the animation of a scene camera.
Camera path_camera(const SceneEntry& e, const PathEntry& path, double t) {
  if (path.keys) return path.keys->evaluate(float(t), path.up);
  return e.read([&](const SceneEntry& x) {
    const Scene& s = *x.scene;
    return evaluate_camera_animation(s, s.animations[std::size_t(path.animation)], path.camera,
                                     float(t));
  });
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

// One rendered frame as its part or JSON line; `enc` gets the JPEG made for it.
std::string frame_part(const RenderJob& job, const StreamFormat& f, int index, double t, Quality q,
                       Encoded& enc) {
  if (!f.ndjson || f.images) enc = encode_jpeg(job.frame, f.quality);
  return format_frame(job.frame, enc.jpeg, f.ndjson, f.images, index, t, job.queue_ms, enc.ms, q);
}

json session_json(const SceneEntry& e, const std::string& id, const Session::View& v,
                  const Camera& cam) {
  return {{"id", id},
          {"scene", e.id},
          {"stream", "/v1/scenes/" + e.id + "/sessions/" + id + "/stream"},
          {"camera", camera_json(cam)},
          {"width", v.request.settings.width},
          {"height", v.request.settings.height},
          {"view", to_string(v.request.settings.view)},
          {"settings", settings_json(v.request.settings)},
          {"interactive_vpls", v.interactive_vpls},
          {"animate", v.animate},
          {"quality_steps", vpl_ladder(v.request.settings.vpls, v.interactive_vpls).size()}};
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

struct Daemon::PathStream {
  std::shared_ptr<SceneEntry> entry;
  PathEntry path;
  RenderSettings settings;
  StreamFormat format;
  double fps = 30.0;
  int count = 0, index = 0, fd = -1;
  std::shared_ptr<RenderJob> pending;  // the next frame renders while this one is encoded
};

struct Daemon::SessionStream {
  std::shared_ptr<SceneEntry> entry;
  std::shared_ptr<Session> session;
  StreamFormat format;
  int fd = -1, max_frames = 0;
  int index = 0;
  int steps_shown = 0;  // quality steps sent since the last change
  std::uint64_t shown_session = 0, shown_content = 0, shown_video = 0;
  Clock::time_point opened = Clock::now();
  // The session and scene versions as last read: what the next part shows.
  FrameRequest request;
  int interactive = 0;
  bool animate = true;
  std::uint64_t session_version = 0, content_version = 0;
};

void Daemon::create_path(const httplib::Request& req, httplib::Response& res, const PathParams& p) {
  auto e = store_.get(p.at("id"));
  const json body = parse_json_body(req);
  json out;
  e->add_path([&](const Scene& s) { return parse_path(body, s); }, options_.max_paths,
              [&](const PathEntry& path) {
                out = path_json(*e, path);
                persist_op(e, {"path", -1, "", "", path.id}, body.dump(), std::nullopt);
              });
  store_.enforce_budget(e->id);
  res.set_header("Location", out["stream"].get<std::string>());
  send_json(res, out, 201);
}

void Daemon::list_paths(const httplib::Request&, httplib::Response& res, const PathParams& p) {
  auto e = store_.get(p.at("id"));
  const json list = e->read([](const SceneEntry& x) {
    json l = json::array();
    for (const auto& [id, path] : x.paths) l.push_back(path_json(x, path));
    return l;
  });
  send_json(res, {{"paths", list}});
}

void Daemon::get_path(const httplib::Request&, httplib::Response& res, const PathParams& p) {
  auto e = store_.get(p.at("id"));
  const PathEntry path = e->path(p.at("path"));
  send_json(res, e->read([&](const SceneEntry& x) { return path_json(x, path); }));
}

void Daemon::stream_path(const httplib::Request& req, httplib::Response& res, const PathParams& p) {
  auto e = store_.get(p.at("id"));
  auto st = std::make_shared<PathStream>();
  st->entry = e;
  st->path = e->path(p.at("path"));
  st->fps = query_number(req, "fps", 30.0, 0.001, 240.0);
  st->count = path_frame_count(req, st->path, st->fps);
  st->format = stream_format(req);
  FrameRequest base;
  base.settings.width = base.settings.height = 256;
  st->settings = parse_frame_query(req, base, options_).settings;
  check_can_render();
  if (int(queue_.depth()) >= queue_.capacity()) {
    throw ApiError(429, "queue_full", "the render queue is full; retry later");
  }
  e->read([&](const SceneEntry& x) { check_scene_vpls(st->settings, *x.scene, options_); });
  open_stream(req.remote_addr);
  st->fd = connection_socket(req);
  res.set_header("Cache-Control", "no-cache, no-store");
  res.set_header("X-Frame-Count", std::to_string(st->count));
  res.set_chunked_content_provider(
      st->format.content_type(),
      [this, st](std::size_t, httplib::DataSink& sink) { return next_path_part(*st, sink); },
      [this, st, client = req.remote_addr](bool) {
        if (st->pending) {
          st->pending->cancel = true;
          metrics_.frame_dropped();
        }
        close_stream(client);
      });
}

bool Daemon::next_path_part(PathStream& st, httplib::DataSink& sink) {
  try {
    // A deleted, replaced or evicted scene ends its streams: nothing renders outside the budget.
    if (st.index >= st.count || stopping_ || st.entry->dropped) {
      // After the last frame the close delimiter is already out.
      if (!st.format.ndjson && st.index < st.count) sink.os << close_after(st.index);
      sink.done();
      return true;
    }
    auto submit = [&](int index) {
      const double t = st.path.start + index / st.fps;
      return submit_frame(st.entry, path_camera(*st.entry, st.path, t), st.settings, t, st.fd,
                          true);
    };
    auto job = st.pending ? st.pending : submit(st.index);
    st.pending.reset();
    if (!job || !await_frame(*job, st.fd)) return false;
    if (st.index + 1 < st.count && !st.entry->dropped) st.pending = submit(st.index + 1);
    const double t = st.path.start + st.index / st.fps;
    Encoded enc;
    std::string out = st.format.ndjson || st.index > 0 ? std::string() : kOpen;
    out += frame_part(*job, st.format, st.index, t, Quality{}, enc);
    record_frame(*job, enc.ms);
    if (!st.format.ndjson) out += st.index + 1 < st.count ? kNext : kClose;
    ++st.index;
    return sink.write(out.data(), out.size());
  } catch (const std::exception&) {
    return false;  // headers are gone: all that is left is to end the stream
  }
}

void Daemon::create_session(const httplib::Request& req, httplib::Response& res,
                            const PathParams& p) {
  auto e = store_.get(p.at("id"));
  FrameRequest base;
  base.settings.width = base.settings.height = 256;
  json body = parse_json_body(req);
  const int interactive = take_interactive_vpls(body, 0, options_);
  const bool animate = take_animate(body, true);
  Session::View view;
  view.request = parse_frame_request(body, base, options_, nullptr);
  view.interactive_vpls = interactive;
  view.animate = animate;
  const Camera cam = request_camera(*e, view.request);
  auto s = std::make_shared<Session>(view);
  e->add_session(s, options_.max_sessions);
  const json out = session_json(*e, s->id, view, cam);
  res.set_header("Location", out["stream"].get<std::string>());
  send_json(res, out, 201);
}

void Daemon::put_session_camera(const httplib::Request& req, httplib::Response& res,
                                const PathParams& p) {
  auto e = store_.get(p.at("id"));
  auto s = e->session(p.at("session"));
  json body = parse_json_body(req);
  // Read against the view as it is and written back as one: a change another client makes
  // meanwhile waits, and is not lost. A body that fails changes nothing.
  Camera cam;
  const Session::View view = s->change([&](Session::View& v) {
    v.interactive_vpls = take_interactive_vpls(body, v.interactive_vpls, options_);
    v.animate = take_animate(body, v.animate);
    v.request = parse_frame_request(body, v.request, options_, nullptr);
    cam = request_camera(*e, v.request);
  });
  send_json(res, session_json(*e, s->id, view, cam));
}

void Daemon::get_session(const httplib::Request&, httplib::Response& res, const PathParams& p) {
  auto e = store_.get(p.at("id"));
  auto s = e->session(p.at("session"));
  const Session::View view = s->view();
  send_json(res, session_json(*e, s->id, view, request_camera(*e, view.request)));
}

void Daemon::delete_session(const httplib::Request&, httplib::Response& res, const PathParams& p) {
  auto e = store_.get(p.at("id"));
  auto s = e->session(p.at("session"));
  s->closed = true;
  e->remove_session(s->id);
  res.status = 204;
}

void Daemon::stream_session(const httplib::Request& req, httplib::Response& res,
                            const PathParams& p) {
  auto e = store_.get(p.at("id"));
  auto st = std::make_shared<SessionStream>();
  st->entry = e;
  st->session = e->session(p.at("session"));
  st->max_frames = int(query_number(req, "max_frames", 0, 0, 1e9));
  st->format = stream_format(req);
  check_can_render();
  open_stream(req.remote_addr);
  st->fd = connection_socket(req);
  res.set_header("Cache-Control", "no-cache, no-store");
  res.set_chunked_content_provider(
      st->format.content_type(),
      [this, st](std::size_t, httplib::DataSink& sink) { return next_session_part(*st, sink); },
      [this, client = req.remote_addr](bool) { close_stream(client); });
}

Daemon::StreamStep Daemon::await_session_change(SessionStream& st) {
  // Wait for a change (the session's camera or settings, or the scene's content), or refine a
  // still view by its next quality step.
  for (;;) {
    if (stopping_ || st.session->closed || st.entry->dropped) return StreamStep::end;
    const Session::View view = st.session->view();
    st.session_version = view.version;
    st.request = view.request;
    st.interactive = view.interactive_vpls;
    st.animate = view.animate;
    st.content_version = st.entry->content_version;
    // A light video and animations advance by wall time: their next frame is a change.
    const double now = st.request.time + seconds_since(st.opened);
    const std::uint64_t vt = video_tick(*st.entry, now) * 1000003u +
                             (st.animate ? animation_tick(*st.entry, now) : 0);
    if (st.index == 0 || st.session_version != st.shown_session ||
        st.content_version != st.shown_content || vt != st.shown_video) {
      st.shown_video = vt;
      st.steps_shown = 0;
      return StreamStep::show;
    }
    if (st.steps_shown < int(vpl_ladder(st.request.settings.vpls, st.interactive).size()))
      return StreamStep::show;
    if (peer_closed(st.fd)) return StreamStep::gone;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

bool Daemon::next_session_part(SessionStream& st, httplib::DataSink& sink) {
  try {
    auto end = [&] {
      if (!st.format.ndjson && !(st.max_frames > 0 && st.index >= st.max_frames))
        sink.os << close_after(st.index);
      sink.done();
      return true;
    };
    if (st.max_frames > 0 && st.index >= st.max_frames) return end();
    const StreamStep step = await_session_change(st);
    if (step == StreamStep::end) return end();
    if (step == StreamStep::gone) return false;
    const std::vector<int> ladder = vpl_ladder(st.request.settings.vpls, st.interactive);
    const Quality q{st.steps_shown + 1, int(ladder.size())};
    RenderSettings settings = st.request.settings;
    settings.vpls = ladder[std::size_t(st.steps_shown)];
    // Anti-aliasing only in the last step: the ones before it are quick previews.
    if (q.step < q.steps) settings.samples = 1;
    st.entry->read(
        [&](const SceneEntry& x) { check_scene_vpls(st.request.settings, *x.scene, options_); });
    const Camera cam = request_camera(*st.entry, st.request);
    const double t = st.request.time + seconds_since(st.opened);
    auto job = submit_frame(st.entry, cam, settings, t, st.fd, true,
                            st.animate ? std::nullopt : std::optional<double>(st.request.time));
    if (!job || !await_frame(*job, st.fd)) return false;
    Encoded enc;
    std::string out = st.format.ndjson ? std::string() : st.index == 0 ? kOpen : kNext;
    out += frame_part(*job, st.format, st.index, t, q, enc);
    record_frame(*job, enc.ms);
    if (!st.format.ndjson) {
      const bool last = st.max_frames > 0 && st.index + 1 >= st.max_frames;
      out += last ? kClose : repeat_part(enc.jpeg, st.index);
    }
    st.shown_session = st.session_version;
    st.shown_content = st.content_version;
    ++st.steps_shown;
    ++st.index;
    return sink.write(out.data(), out.size());
  } catch (const std::exception&) {
    return false;
  }
}

}  // namespace arealight::daemon
