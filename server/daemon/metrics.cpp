#include "server/daemon/metrics.h"

#include <cstdio>

namespace arealight::daemon {

namespace {

std::string num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

// Label values are route patterns and stage names, but escape anyway: the format demands it.
std::string esc(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '\\' || c == '"') o += '\\';
    if (c == '\n') {
      o += "\\n";
      continue;
    }
    o += c;
  }
  return o;
}

const std::vector<double> kLatencyBounds = {0.001, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25,
                                            0.5,   1,     2.5,  5,     10,   30};
const std::vector<double> kStageBounds = {0.0001, 0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025,
                                          0.05,   0.1,    0.25,  0.5,    1,     2.5};

}  // namespace

void Histogram::observe(double v) {
  std::size_t i = 0;
  while (i < bounds_.size() && v > bounds_[i]) ++i;
  ++counts_[i];
  sum_ += v;
  ++count_;
}

void Histogram::write(std::string& out, const std::string& name, const std::string& labels) const {
  const std::string sep = labels.empty() ? "" : ",";
  std::uint64_t cumulative = 0;
  for (std::size_t i = 0; i <= bounds_.size(); ++i) {
    cumulative += counts_[i];
    const std::string le = i < bounds_.size() ? num(bounds_[i]) : "+Inf";
    out += name + "_bucket{" + labels + sep + "le=\"" + le + "\"} " + std::to_string(cumulative) +
           "\n";
  }
  const std::string braces = labels.empty() ? "" : "{" + labels + "}";
  out += name + "_sum" + braces + " " + num(sum_) + "\n";
  out += name + "_count" + braces + " " + std::to_string(count_) + "\n";
}

void Metrics::observe_request(const std::string& method, const std::string& route, int status,
                              double seconds) {
  std::lock_guard lock(mu_);
  ++requests_[{method, route, status}];
  auto it = latency_.try_emplace({method, route}, kLatencyBounds).first;
  it->second.observe(seconds);
}

void Metrics::observe_stage(const std::string& stage, double ms) {
  std::lock_guard lock(mu_);
  stages_.try_emplace(stage, kStageBounds).first->second.observe(ms / 1000.0);
}

void Metrics::observe_frame(double queue_ms, double encode_ms) {
  std::lock_guard lock(mu_);
  ++frames_;
  queue_wait_.observe(queue_ms / 1000.0);
  encode_.observe(encode_ms / 1000.0);
}

void Metrics::queue_rejected() {
  std::lock_guard lock(mu_);
  ++rejected_;
}

void Metrics::job_cancelled() {
  std::lock_guard lock(mu_);
  ++cancelled_;
  ++dropped_;
}

void Metrics::frame_dropped() {
  std::lock_guard lock(mu_);
  ++dropped_;
}

std::string Metrics::render(const Gauges& g) const {
  std::lock_guard lock(mu_);
  std::string o;
  o += "# HELP arealight_requests_total HTTP requests answered, by route and status.\n";
  o += "# TYPE arealight_requests_total counter\n";
  for (const auto& [key, n] : requests_) {
    const auto& [method, route, status] = key;
    o += "arealight_requests_total{method=\"" + esc(method) + "\",route=\"" + esc(route) +
         "\",status=\"" + std::to_string(status) + "\"} " + std::to_string(n) + "\n";
  }
  o += "# HELP arealight_request_duration_seconds Time from request headers to the last byte.\n";
  o += "# TYPE arealight_request_duration_seconds histogram\n";
  for (const auto& [key, h] : latency_) {
    h.write(o, "arealight_request_duration_seconds",
            "method=\"" + esc(key.first) + "\",route=\"" + esc(key.second) + "\"");
  }
  o += "# HELP arealight_stage_duration_seconds Pipeline stage time per frame.\n";
  o += "# TYPE arealight_stage_duration_seconds histogram\n";
  for (const auto& [stage, h] : stages_) {
    h.write(o, "arealight_stage_duration_seconds", "stage=\"" + esc(stage) + "\"");
  }
  o += "# HELP arealight_queue_wait_seconds Time a frame waited for the render thread.\n";
  o += "# TYPE arealight_queue_wait_seconds histogram\n";
  queue_wait_.write(o, "arealight_queue_wait_seconds", "");
  o += "# HELP arealight_encode_seconds Time to encode a frame.\n";
  o += "# TYPE arealight_encode_seconds histogram\n";
  encode_.write(o, "arealight_encode_seconds", "");
  o += "# TYPE arealight_frames_total counter\narealight_frames_total " + std::to_string(frames_) +
       "\n";
  o += "# TYPE arealight_queue_rejected_total counter\narealight_queue_rejected_total " +
       std::to_string(rejected_) + "\n";
  o += "# HELP arealight_jobs_cancelled_total Frames abandoned because their client went away.\n";
  o += "# TYPE arealight_jobs_cancelled_total counter\narealight_jobs_cancelled_total " +
       std::to_string(cancelled_) + "\n";
  o += "# TYPE arealight_queue_depth gauge\narealight_queue_depth " +
       std::to_string(g.queue_depth) + "\n";
  o += "# TYPE arealight_queue_capacity gauge\narealight_queue_capacity " +
       std::to_string(g.queue_capacity) + "\n";
  o += "# TYPE arealight_scenes gauge\narealight_scenes " + std::to_string(g.scenes) + "\n";
  o += "# TYPE arealight_scene_bytes gauge\narealight_scene_bytes " + std::to_string(g.bytes_held) +
       "\n";
  o += "# TYPE arealight_scene_evictions_total counter\narealight_scene_evictions_total " +
       std::to_string(g.evictions) + "\n";
  o += "# HELP arealight_frame_bytes Frames' working memory the render thread holds, by backend.\n";
  o += "# TYPE arealight_frame_bytes gauge\narealight_frame_bytes{backend=\"cpu\"} " +
       std::to_string(g.frame_bytes_cpu) + "\narealight_frame_bytes{backend=\"gl\"} " +
       std::to_string(g.frame_bytes_gl) + "\n";
  o += "# HELP arealight_frame_memory_limit_bytes The most working memory one frame may need.\n";
  o += "# TYPE arealight_frame_memory_limit_bytes gauge\narealight_frame_memory_limit_bytes " +
       std::to_string(g.frame_memory_limit) + "\n";
  o += "# TYPE arealight_open_streams gauge\narealight_open_streams " +
       std::to_string(g.open_streams) + "\n";
  o += "# TYPE arealight_uptime_seconds gauge\narealight_uptime_seconds " + num(g.uptime_s) + "\n";
  o += "# HELP arealight_frames_dropped_total Frames queued or rendered for a client that never "
       "got them.\n";
  o += "# TYPE arealight_frames_dropped_total counter\narealight_frames_dropped_total " +
       std::to_string(dropped_) + "\n";
  o += "# HELP arealight_device_info The GL device frames render on; gpu=\"0\" is llvmpipe.\n";
  o += "# TYPE arealight_device_info gauge\narealight_device_info{platform=\"" +
       esc(g.gl_platform) + "\",device=\"" + esc(g.gl_device) + "\",vendor=\"" + esc(g.gl_vendor) +
       "\",renderer=\"" + esc(g.gl_renderer) + "\",gpu=\"" +
       (g.gl_ok && !g.gl_software ? "1" : "0") + "\"} " + (g.gl_ok ? "1" : "0") + "\n";
  if (g.store_bytes >= 0) {
    o += "# HELP arealight_store_bytes Bytes in the --store directory (every replica's).\n";
    o += "# TYPE arealight_store_bytes gauge\narealight_store_bytes " +
         std::to_string(g.store_bytes) + "\n";
    o += "# TYPE arealight_store_scenes gauge\narealight_store_scenes " +
         std::to_string(g.store_scenes) + "\n";
  }
  o += "# HELP arealight_build_info The build that serves: its version, compiler and type.\n";
  o += "# TYPE arealight_build_info gauge\narealight_build_info{version=\"" AREALIGHT_VERSION
       "\",compiler=\"" +
       esc(__VERSION__) + "\",build_type=\"" AREALIGHT_BUILD_TYPE "\"} 1\n";
  return o;
}

}  // namespace arealight::daemon
