// Kernels of the CPU backend's hot loops.
//
// The gather's inner loop: one receiver's irradiance and specular from every VPL. The area
// VPLs are laid out as structure of arrays so the loop runs over SIMD lanes (the build's baseline
// and, on x86-64 with GCC, an AVX2 clone picked at run time); punctual VPLs, few, stay scalar.
// gather_texel_scalar is the straightforward loop it replaced (gather_vpl per VPL), kept so tests
// can hold the two to a tolerance. Receiver and GatherSum are renderer/technique/vpl_light.h's.
#pragma once

#include <array>
#include <bit>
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
// compose writes), with no pow: the 255 linear values where the code steps up are found once, and
// a table over the float's exponent and top mantissa bits (1/256 of an octave, narrower than any
// step) gives the code at the start of c's bucket, which c's step then corrects by one at most.
class Srgb8Encoder {
 public:
  Srgb8Encoder();
  std::uint8_t operator()(float c) const {
    if (!(c >= steps_[0])) return 0;  // below the first step, negatives and NaN
    if (c >= 1.0f) return 255;
    const std::uint8_t k = bucket_[(std::bit_cast<std::uint32_t>(c) >> kShift) - first_bucket_];
    return std::uint8_t(k + (c >= steps_[k] ? 1 : 0));
  }
  // The search over the steps the table replaced (8 dependent compares), kept for the tests.
  std::uint8_t by_search(float c) const {
    int k = 0;
    for (int step = 128; step > 0; step >>= 1)
      k += c >= steps_[std::size_t(k + step - 1)] ? step : 0;
    return std::uint8_t(k);
  }

 private:
  static constexpr int kShift = 23 - 8;  // a bucket: the floats of one exponent and 8 top bits
  std::array<float, 256> steps_;         // steps_[k]: the least c whose code is k + 1 (last: +inf)
  std::vector<std::uint8_t> bucket_;     // per bucket from steps_[0]'s to 1's: its first code
  std::uint32_t first_bucket_ = 0;
};
const Srgb8Encoder& srgb8_encoder();

}  // namespace arealight
