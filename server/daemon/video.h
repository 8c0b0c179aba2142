// Light videos: an MP4, MOV or WebM held in memory, recognised by its container signature and
// decoded by libavformat/libavcodec through a memory reader (no file, no other protocol).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "renderer/image/image.h"

namespace arealight::daemon {

struct VideoLimits {
  int max_frames = 1800;
  int max_width = 4096, max_height = 4096;        // checked before a frame buffer is made
  std::size_t max_bytes = std::size_t(1) << 30;  // decoded RGBA8 of all frames together
};

enum class VideoResult { ok, invalid, too_large };

// "mp4" (also MOV) or "webm" by the first bytes, else null.
const char* video_container(const std::uint8_t* data, std::size_t size);

// Decodes every frame (RGBA8) and the frame rate. `invalid`: not an accepted video (error says
// why); `too_large`: the decoded frames would exceed max_bytes.
VideoResult decode_video(const std::string& bytes, std::vector<Image>& frames, double& fps,
                         std::string& error, const VideoLimits& limits = {});

}  // namespace arealight::daemon
