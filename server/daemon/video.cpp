#include "server/daemon/video.h"

#include <OpenImageIO/imageio.h>
#include <stdlib.h>
#include <unistd.h>

namespace arealight::daemon {

bool decode_video(const std::string& bytes, std::vector<Image>& frames, double& fps,
                  std::string& error, int max_frames, std::size_t max_bytes) {
  // ffmpeg wants a path with a name it can probe (it refused a memfd's /proc/self/fd path): a
  // private temporary file, removed as soon as the frames are decoded.
  char name[] = "/tmp/arealightd-video-XXXXXX.mp4";
  const int fd = mkstemps(name, 4);
  if (fd < 0) {
    error = "cannot hold the video for decoding";
    return false;
  }
  struct Remover {
    int fd;
    const char* name;
    ~Remover() {
      close(fd);
      unlink(name);
    }
  } remover{fd, name};
  for (std::size_t done = 0; done < bytes.size();) {
    const ssize_t n = write(fd, bytes.data() + done, bytes.size() - done);
    if (n <= 0) {
      error = "cannot hold the video for decoding";
      return false;
    }
    done += std::size_t(n);
  }
  const std::string path = name;
  auto in = OIIO::ImageInput::create("ffmpeg");
  if (!in) {
    error = "this build of OpenImageIO has no movie reader";
    return false;
  }
  OIIO::ImageSpec config;
  OIIO::ImageSpec spec;
  if (!in->open(path, spec, config)) {
    error = "not a readable video: " + in->geterror();
    return false;
  }
  fps = 30.0;
  int rate[2] = {0, 0};
  if (spec.getattribute("FramesPerSecond", OIIO::TypeRational, rate) && rate[0] > 0 &&
      rate[1] > 0) {
    fps = double(rate[0]) / double(rate[1]);
  } else if (float f = spec.get_float_attribute("FramesPerSecond", 0.0f); f > 0.0f) {
    fps = f;
  }
  std::size_t total = 0;
  frames.clear();
  for (int sub = 0;; ++sub) {
    if (sub > 0 && !in->seek_subimage(sub, 0)) break;
    const OIIO::ImageSpec& s = in->spec();
    if (s.width <= 0 || s.height <= 0 || s.width > 8192 || s.height > 8192) {
      error = "video frame size out of range";
      return false;
    }
    if (int(frames.size()) >= max_frames) {
      error = "the video has more than " + std::to_string(max_frames) + " frames";
      return false;
    }
    Image im = Image::make_u8(s.width, s.height);
    total += im.rgba8.size();
    if (total > max_bytes) {
      error = "the decoded video exceeds " + std::to_string(max_bytes >> 20) + " MB";
      return false;
    }
    // Read as RGBA: alpha is filled with 255 where the stream has none.
    std::vector<std::uint8_t> rgb(std::size_t(s.width) * std::size_t(s.height) *
                                  std::size_t(s.nchannels));
    if (!in->read_image(sub, 0, 0, s.nchannels, OIIO::TypeDesc::UINT8, rgb.data())) {
      if (!frames.empty()) break;  // a damaged tail: keep what decoded
      error = "cannot decode the video: " + in->geterror();
      return false;
    }
    const int nc = s.nchannels;
    for (std::size_t p = 0; p < im.pixel_count(); ++p) {
      for (int c = 0; c < 4; ++c) {
        std::uint8_t v = 255;
        if (c < 3)
          v = rgb[p * std::size_t(nc) + std::size_t(std::min(c, nc - 1))];
        else if (nc >= 4)
          v = rgb[p * std::size_t(nc) + 3];
        im.rgba8[p * 4 + std::size_t(c)] = v;
      }
    }
    frames.push_back(std::move(im));
  }
  in->close();
  if (frames.empty()) {
    error = "the video has no frames";
    return false;
  }
  return true;
}

}  // namespace arealight::daemon
