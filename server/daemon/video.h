// Light videos: an MP4 held in memory decoded to frames with OpenImageIO's movie reader.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "renderer/image/image.h"

namespace arealight::daemon {

// Decodes every frame (RGBA8) and the frame rate. Refuses more than `max_frames` frames or
// `max_bytes` of decoded pixels. False with `error` on failure.
bool decode_video(const std::string& bytes, std::vector<Image>& frames, double& fps,
                  std::string& error, int max_frames = 1800,
                  std::size_t max_bytes = std::size_t(1) << 30);

}  // namespace arealight::daemon
