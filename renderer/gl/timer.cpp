#include "renderer/gl/timer.h"

namespace arealight::gl {

void StageTimers::begin(const char* name) {
  Entry e;
  e.name = name;
  if (software_) {
    glFinish();
    start_ = std::chrono::steady_clock::now();
  } else {
    GLuint q = 0;
    glCreateQueries(GL_TIME_ELAPSED, 1, &q);
    e.query = Query(q);
    glBeginQuery(GL_TIME_ELAPSED, q);
  }
  entries_.push_back(std::move(e));
}

void StageTimers::end() {
  Entry& e = entries_.back();
  if (software_) {
    glFinish();
    e.cpu_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start_).count();
  } else {
    glEndQuery(GL_TIME_ELAPSED);
  }
}

std::vector<StageTiming> StageTimers::collect() {
  std::vector<StageTiming> out;
  // A stage may run more than once in a frame (one gather per level): sum under its name.
  for (Entry& e : entries_) {
    double ms = e.cpu_ms;
    if (e.query) {
      GLuint64 ns = 0;
      glGetQueryObjectui64v(e.query.id(), GL_QUERY_RESULT, &ns);
      ms = double(ns) * 1e-6;
    }
    bool merged = false;
    for (StageTiming& t : out) {
      if (t.name == e.name) {
        t.ms += ms;
        merged = true;
      }
    }
    if (!merged) out.push_back({e.name, ms});
  }
  entries_.clear();
  return out;
}

}  // namespace arealight::gl
