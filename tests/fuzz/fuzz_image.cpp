// libFuzzer: light-texture image decode (PNG, JPEG, EXR) with the daemon's limits.
#include <cstddef>
#include <cstdint>
#include <string>

#include "renderer/image/image.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  arealight::Image im;
  std::string error;
  arealight::DecodeLimits limits;
  limits.max_width = 8192;
  limits.max_height = 8192;
  limits.max_megabytes = 512;
  arealight::decode_image(data, size, im, error, limits);
  return 0;
}
