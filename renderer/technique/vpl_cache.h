// VplCache: the VPL set a backend keeps between frames.
#pragma once

#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

#include "renderer/scene/scene.h"
#include "renderer/technique/light_sampling.h"

namespace arealight {

// The frame's VPL set kept from frame to frame (placement, and on the CPU the light textures' cell
// means) while nothing it is made from changes. Its key: the owner (the scene's GPU or Embree copy,
// held weakly: a new copy, even at a freed one's address, is another owner), the geometry version
// and arrays, the bounds, every area light (primitive, area, its material's emission, texture and
// uv transform, the texture's version and size), every punctual light, the VPL count and the
// visibility clusters. A texture edit bumps its version; a light edit changes the lights' values.
class VplCache {
 public:
  // The VPLs of `scene` for `total` and `visibility_samples`, placed anew (and `fill` run on them)
  // only when the key changed; `reused` says which. A null owner never reuses.
  template <class Fill>
  const LightSampling& get(const std::shared_ptr<const void>& owner, const Scene& scene, int total,
                           int visibility_samples, Fill fill, bool& reused) {
    std::vector<std::uint64_t> key = make_key(scene, total, visibility_samples);
    reused = valid_ && owner && owner_.lock() == owner && key == key_;
    if (!reused) {
      valid_ = false;
      sampling_ = place_vpls(scene, total, visibility_samples);
      fill(sampling_);
      key_ = std::move(key);
      owner_ = owner;
      valid_ = true;
      ++builds_;
    }
    return sampling_;
  }
  std::uint64_t builds() const { return builds_; }  // sets placed so far

 private:
  static std::vector<std::uint64_t> make_key(const Scene& scene, int total, int visibility_samples);
  std::weak_ptr<const void> owner_;
  std::vector<std::uint64_t> key_;
  LightSampling sampling_;
  bool valid_ = false;
  std::uint64_t builds_ = 0;
};

}  // namespace arealight
