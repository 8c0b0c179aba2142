// libFuzzer: light-video open and decode from memory (MP4/MOV/WebM), small limits.
#include <cstddef>
#include <cstdint>
#include <string>

#include "server/daemon/video.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::vector<arealight::Image> frames;
  double fps = 0.0;
  std::string error;
  arealight::daemon::VideoLimits limits;
  limits.max_frames = 64;
  limits.max_width = limits.max_height = 1024;
  limits.max_bytes = std::size_t(64) << 20;
  arealight::daemon::decode_video(std::string(reinterpret_cast<const char*>(data), size), frames,
                                  fps, error, limits);
  return 0;
}
