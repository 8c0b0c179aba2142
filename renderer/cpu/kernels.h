// Kernels of the CPU backend's hot loops.
//
// The gather's inner loop: one receiver's irradiance and specular from every VPL. The area
// VPLs are laid out as structure of arrays so the loop runs over SIMD lanes (the build's baseline
// and, on x86-64 with GCC, an AVX2 clone picked at run time); punctual VPLs, few, stay scalar.
// gather_texel_scalar is the straightforward loop it replaced (gather_vpl per VPL), kept so tests
// can hold the two to a tolerance. Receiver and GatherSum are renderer/technique/vpl_light.h's.
#pragma once

#include <array>
#include <cstdint>
#include <glm/glm.hpp>
#include <vector>

#include "renderer/technique/vpl_light.h"

namespace arealight {

// The frame's area VPLs as arrays, padded with zero-radiance entries to a multiple of kLanes;
// `first[i]` is the VPL index of entry i. Punctual VPLs are listed by index.
struct VplArrays {
  static constexpr int kLanes = 16;
  std::vector<float> px, py, pz, nx, ny, nz, r, g, b, area;
  std::vector<int> first;     // entry -> VPL index (-1: padding)
  std::vector<int> punctual;  // VPL indices of the punctual lights
  int count = 0;              // entries, padding included
  void build(const std::vector<VplRecord>& vpls);
};

// `visible`: per VPL (indexed like `vpls`), 1 visible, 0 blocked; null: all visible.
// `scratch` holds per-entry visibility between calls (sized here).
GatherSum gather_texel(const VplArrays& arrays, const std::vector<VplRecord>& vpls,
                       const Receiver& rcv, const float* visible, std::vector<float>& scratch);
GatherSum gather_texel_scalar(const std::vector<VplRecord>& vpls, const Receiver& rcv,
                              const float* visible);

// 8-bit sRGB of a linear value, exactly lround(clamp(linear_to_srgb(c), 0, 1) * 255) (what
// compose writes), by a search over the 255 linear values where the result steps up: no pow.
class Srgb8Encoder {
 public:
  Srgb8Encoder();
  std::uint8_t operator()(float c) const {
    // Branch-free binary search: the count of thresholds <= c.
    int k = 0;
    for (int step = 128; step > 0; step >>= 1)
      k += c >= steps_[std::size_t(k + step - 1)] ? step : 0;
    return std::uint8_t(k);
  }

 private:
  std::array<float, 256> steps_;  // steps_[k]: the least c whose code is k + 1 (last: +inf)
};
const Srgb8Encoder& srgb8_encoder();

}  // namespace arealight
