#include "renderer/frame.h"

#include <algorithm>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace arealight {

double Frame::total_ms() const {
  double t = 0.0;
  for (const StageTiming& s : timings) t += s.ms;
  return t;
}

std::vector<StageTiming> merge_stage_timings(const std::vector<StageTiming>& in) {
  std::vector<StageTiming> out;
  for (const StageTiming& t : in) {
    auto it = std::find_if(out.begin(), out.end(), [&](const StageTiming& o) { return o.name == t.name; });
    if (it == out.end()) out.push_back(t);
    else it->ms += t.ms;
  }
  return out;
}

}  // namespace arealight

namespace arealight {

bool keep_freed_frame_memory() {
#if defined(__GLIBC__)
  const bool mmap_set = mallopt(M_MMAP_THRESHOLD, 32 << 20) == 1;
  const bool trim_set = mallopt(M_TRIM_THRESHOLD, 256 << 20) == 1;
  return mmap_set && trim_set;
#else
  return false;
#endif
}

}  // namespace arealight
