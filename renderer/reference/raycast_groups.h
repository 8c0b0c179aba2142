// RayScene's groups (raycast_groups.cpp): the primitives that move together, and the BVH over
// their triangles at rest that an instance places. Internal to renderer/reference/.
#pragma once

#include <embree3/rtcore.h>

#include <cstdint>
#include <glm/glm.hpp>
#include <vector>

#include "renderer/reference/raycast.h"

namespace arealight {

// Which primitives move together, and how: the rest group (every primitive at rest, and the loose
// triangles), then one group per moving node and motion, in the order of their first primitive.
struct RayScene::GroupKey {
  bool rest = false;
  glm::mat4 motion{1.0f};
  std::vector<int> primitives;
};

struct RayScene::Group {
  GroupKey key;
  std::vector<std::uint32_t> triangles;  // group triangle -> scene triangle
  std::vector<std::uint32_t> corners;    // their vertex indices, three a triangle (Embree's)
  RTCScene bvh = nullptr;  // over the rest positions; null: no triangles
  Group() = default;
  Group(const Group&) = delete;
  Group& operator=(const Group&) = delete;
  ~Group() {
    if (bvh) rtcReleaseScene(bvh);
  }
};

}  // namespace arealight
