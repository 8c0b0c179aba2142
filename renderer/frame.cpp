#include "renderer/frame.h"

namespace arealight {

double Frame::total_ms() const {
  double t = 0.0;
  for (const StageTiming& s : timings) t += s.ms;
  return t;
}

}  // namespace arealight
