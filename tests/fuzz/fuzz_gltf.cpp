// libFuzzer: glTF/GLB import from memory (the bytes a scene upload carries).
#include <cstddef>
#include <cstdint>

#include "renderer/scene/gltf.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  arealight::Scene scene;
  arealight::load_gltf(data, size, {}, "fuzz", scene);
  return 0;
}
