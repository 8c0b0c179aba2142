// Light videos: an MP4, MOV or WebM held in memory, recognised by its container signature and
// decoded by libavformat/libavcodec through a memory reader (no file, no other protocol), one
// frame at a time when a frame needs it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>

#include "renderer/image/image.h"

namespace arealight::daemon {

struct VideoLimits {
  int max_frames = 1800;
  int max_width = 4096, max_height = 4096;       // checked before a frame buffer is made
  std::size_t max_bytes = std::size_t(1) << 30;  // what the decoder holds (VideoDecoder::bytes)
};

enum class VideoResult { ok, invalid, too_large };

// "mp4" (also MOV) or "webm" by the first bytes, else null.
const char* video_container(const std::uint8_t* data, std::size_t size);

// A video kept as uploaded and decoded on demand: frame k is decoded by reading on from the last
// frame given (or from the start, for an earlier one). Not copyable; thread-safe.
class VideoDecoder {
 public:
  ~VideoDecoder();
  VideoDecoder(const VideoDecoder&) = delete;
  VideoDecoder& operator=(const VideoDecoder&) = delete;

  // Checks the upload (container, codec, frame size), counts its frames and decodes the first
  // into `first`. `invalid`: not an accepted video (error says why); `too_large`: bytes() would
  // exceed limits.max_bytes.
  static VideoResult open(std::string bytes, const VideoLimits& limits,
                          std::shared_ptr<VideoDecoder>& out, Image& first, std::string& error);

  int frames() const { return frames_; }
  double fps() const { return fps_; }
  // What it holds: the upload plus the decoder's working frames (reference frames, the converted
  // frame), estimated from the frame size. The frame on the texture is the scene's.
  std::size_t bytes() const;
  // Frame `index` (presentation order, 0 <= index < frames()) as RGBA8. False with `error` when
  // the file stops decoding (its frames past that point are then not shown).
  bool frame(int index, Image& out, std::string& error);

 private:
  struct State;
  VideoDecoder() = default;
  std::string bytes_;
  VideoLimits limits_;
  int frames_ = 0;
  double fps_ = 30.0;
  int width_ = 0, height_ = 0;
  std::mutex mu_;
  std::unique_ptr<State> state_;  // the open demuxer and decoder; null until needed again
  int next_ = 0;                  // the frame the state decodes next
};

}  // namespace arealight::daemon
