// The daemon's reports of itself: GET /v1/health (the GL context, the queue, what holds memory)
// and GET /metrics (Prometheus text).
#include <httplib.h>
#include <unistd.h>

#include <fstream>

#include "server/daemon/daemon.h"

namespace arealight::daemon {

namespace {

// The process' resident set (/proc/self/statm's second field, in pages); 0 where unreadable.
std::size_t resident_bytes() {
  std::ifstream statm("/proc/self/statm");
  std::size_t size = 0, resident = 0;
  if (!(statm >> size >> resident)) return 0;
  const long page = sysconf(_SC_PAGESIZE);
  return resident * std::size_t(page > 0 ? page : 4096);
}

}  // namespace

json Daemon::memory_json() const {
  const SceneStore::Held h = store_.held_by();
  const RenderQueue::FrameHeld frames = queue_.frame_held();
  const std::size_t frame_limit = options_.frame_memory_mb << 20;
  return {{"budget", store_.budget()},
          {"held", h.total()},
          {"scenes",
           {{"scene", h.scene},
            {"gpu", h.gpu},
            {"posed", h.posed},
            {"cpu_backend", h.cpu_backend},
            {"frame_copies", h.frame_copies}}},
          {"frame_limit", frame_limit},
          // One working set per backend on the render thread, each at most one frame's.
          {"frame_reserved", 2 * frame_limit},
          {"frames", {{"cpu", frames.cpu}, {"gl", frames.gl}}},
          {"resident", resident_bytes()}};
}

void Daemon::health(const httplib::Request&, httplib::Response& res, const PathParams&) {
  const GlInfo& gl = queue_.gl();
  json g = gl.ok
               ? json{{"platform", gl.platform}, {"device", gl.device},   {"vendor", gl.vendor},
                      {"renderer", gl.renderer}, {"version", gl.version}, {"software", gl.software}}
               : json{{"error", gl.error}};
  json body = {{"status", gl.ok ? (stopping_ ? "stopping" : "ok") : "unavailable"},
               {"version", AREALIGHT_VERSION},
               {"replica", options_.replica},
               {"uptime_s", uptime_s()},
               {"gl", g},
               // What a frame with the default backend (auto) runs on here.
               {"backend", to_string(resolve_backend(RenderSettings{}, gl.ok && gl.software))},
               {"queue", {{"depth", queue_.depth()}, {"capacity", queue_.capacity()}}},
               {"scenes", store_.count()},
               {"memory", memory_json()}};
  send_json(res, body, gl.ok ? 200 : 503);
}

void Daemon::metrics(const httplib::Request&, httplib::Response& res, const PathParams&) {
  Gauges g;
  g.uptime_s = uptime_s();
  g.queue_depth = queue_.depth();
  g.queue_capacity = queue_.capacity();
  g.scenes = store_.count();
  g.bytes_held = store_.bytes_held();
  g.evictions = store_.evictions();
  const RenderQueue::FrameHeld frames = queue_.frame_held();
  g.frame_bytes_cpu = frames.cpu;
  g.frame_bytes_gl = frames.gl;
  g.frame_memory_limit = options_.frame_memory_mb << 20;
  g.open_streams = open_streams_;
  const GlInfo& gl = queue_.gl();
  g.gl_ok = gl.ok;
  g.gl_software = gl.software;
  g.gl_platform = gl.platform;
  g.gl_device = gl.device;
  g.gl_vendor = gl.vendor;
  g.gl_renderer = gl.renderer;
  if (disk_) {
    g.store_scenes = (long long)disk_->count();
    g.store_bytes = (long long)disk_->bytes();
  }
  res.set_content(metrics_.render(g), "text/plain; version=0.0.4");
}

}  // namespace arealight::daemon
