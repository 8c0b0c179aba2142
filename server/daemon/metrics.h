// Prometheus text metrics: requests by route and status, latency and per-stage histograms.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <tuple>
#include <vector>

namespace arealight::daemon {

class Histogram {
 public:
  explicit Histogram(std::vector<double> bounds)
      : bounds_(std::move(bounds)), counts_(bounds_.size() + 1) {}
  void observe(double v);
  // Appends `name_bucket{labels,le=...}`, `name_sum`, `name_count` lines.
  void write(std::string& out, const std::string& name, const std::string& labels) const;

 private:
  std::vector<double> bounds_;
  std::vector<std::uint64_t> counts_;
  double sum_ = 0.0;
  std::uint64_t count_ = 0;
};

struct Gauges {
  double uptime_s = 0.0;
  std::size_t queue_depth = 0;
  int queue_capacity = 0;
  std::size_t scenes = 0;
  std::size_t bytes_held = 0;
  std::size_t evictions = 0;
  // Frames' working memory: the render thread's by backend (RenderQueue::frame_held), and the
  // most one frame may need (--frame-memory-mb).
  std::size_t frame_bytes_cpu = 0, frame_bytes_gl = 0, frame_memory_limit = 0;
  int open_streams = 0;
  // The GL device frames render on (GlInfo): a GPU's, or llvmpipe (software).
  std::string gl_platform, gl_device, gl_vendor, gl_renderer;
  bool gl_ok = false, gl_software = false;
  // --store: scenes and bytes in the shared directory (-1: no store).
  long long store_scenes = -1, store_bytes = -1;
};

class Metrics {
 public:
  void observe_request(const std::string& method, const std::string& route, int status,
                       double seconds);
  void observe_stage(const std::string& stage, double ms);
  void observe_frame(double queue_ms, double encode_ms);
  void queue_rejected();
  void job_cancelled();
  // A frame rendered or queued for a client that never got it (it went away, or its stream
  // ended with the next frame already queued).
  void frame_dropped();
  std::string render(const Gauges& g) const;

 private:
  mutable std::mutex mu_;
  std::map<std::tuple<std::string, std::string, int>, std::uint64_t> requests_;
  std::map<std::pair<std::string, std::string>, Histogram> latency_;
  std::map<std::string, Histogram> stages_;
  Histogram queue_wait_{{0.0005, 0.001, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5}};
  Histogram encode_{{0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25}};
  std::uint64_t frames_ = 0;
  std::uint64_t rejected_ = 0;
  std::uint64_t cancelled_ = 0;
  std::uint64_t dropped_ = 0;
};

}  // namespace arealight::daemon
