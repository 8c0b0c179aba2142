// Stage timers. Every pass runs inside one scope, named once; the names reach the Server-Timing
// header, the JSON, the metrics and the benchmark tables unchanged.
#pragma once

#include <chrono>
#include <string>
#include <vector>

#include "renderer/gl/objects.h"
#include "renderer/frame.h"

namespace arealight::gl {

// On a real GPU: GL_TIME_ELAPSED queries, read once at the end of the frame. On a software
// renderer (llvmpipe), where timer queries misreport fragment work, each stage finishes the GL
// queue and reads a CPU clock.
class StageTimers {
 public:
  explicit StageTimers(bool software) : software_(software) {}
  void begin(const char* name);
  void end();
  // Waits for the queries and returns every stage in order; resets for the next frame.
  std::vector<StageTiming> collect();

  class Scope {
   public:
    Scope(StageTimers& t, const char* name) : t_(t) { t_.begin(name); }
    ~Scope() { t_.end(); }
    Scope(const Scope&) = delete;
    Scope& operator=(const Scope&) = delete;

   private:
    StageTimers& t_;
  };

 private:
  struct Entry {
    std::string name;
    double cpu_ms = 0.0;
    Query query;
  };
  bool software_;
  std::vector<Entry> entries_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace arealight::gl
