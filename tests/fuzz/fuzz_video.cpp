// libFuzzer: light-video open and decode from memory (MP4/MOV/WebM), small limits: the upload's
// checks, then every frame in order as frames play, and the first again (a rewind).
#include <cstddef>
#include <cstdint>
#include <string>

#include "server/daemon/video.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::string error;
  arealight::daemon::VideoLimits limits;
  limits.max_frames = 64;
  limits.max_width = limits.max_height = 1024;
  limits.max_bytes = std::size_t(64) << 20;
  std::shared_ptr<arealight::daemon::VideoDecoder> video;
  arealight::Image frame;
  if (arealight::daemon::VideoDecoder::open(std::string(reinterpret_cast<const char*>(data), size),
                                            limits, video, frame,
                                            error) != arealight::daemon::VideoResult::ok)
    return 0;
  for (int i = 1; i < video->frames(); ++i) {
    if (!video->frame(i, frame, error)) break;
  }
  video->frame(0, frame, error);
  return 0;
}
