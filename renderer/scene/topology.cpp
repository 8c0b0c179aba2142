#include "renderer/scene/topology.h"

#include <algorithm>
#include <cstring>
#include <map>
#include <unordered_map>

namespace arealight {
namespace {

struct PositionKey {
  std::uint32_t x, y, z;
  bool operator==(const PositionKey& o) const { return x == o.x && y == o.y && z == o.z; }
};
struct PositionHash {
  std::size_t operator()(const PositionKey& k) const {
    return (std::size_t(k.x) * 73856093u) ^ (std::size_t(k.y) * 19349663u) ^ (std::size_t(k.z) * 83492791u);
  }
};

PositionKey key_of(const glm::vec3& p) {
  PositionKey k;
  // +0.0 and -0.0 are the same point.
  const glm::vec3 q = p + glm::vec3(0.0f);
  std::memcpy(&k.x, &q.x, 4);
  std::memcpy(&k.y, &q.y, 4);
  std::memcpy(&k.z, &q.z, 4);
  return k;
}

}  // namespace

std::vector<std::uint32_t> closed_surface_indices(const Scene& scene) {
  // Group primitives by node.
  std::map<long, std::vector<const Primitive*>> groups;
  for (std::size_t i = 0; i < scene.primitives.size(); ++i) {
    const Primitive& p = scene.primitives[i];
    // An alpha-masked surface has holes: it bounds no volume.
    if (p.material >= 0 && std::size_t(p.material) < scene.materials.size() &&
        scene.materials[std::size_t(p.material)].alpha_mask) {
      continue;
    }
    groups[p.node >= 0 ? long(p.node) : -1 - long(i)].push_back(&p);
  }
  std::vector<std::uint32_t> out;
  std::unordered_map<PositionKey, std::uint32_t, PositionHash> welded;
  for (const auto& [key, prims] : groups) {
    welded.clear();
    std::unordered_map<std::uint64_t, int> edges;
    auto weld = [&](std::uint32_t v) {
      auto [it, inserted] = welded.emplace(key_of(scene.vertices[v].position), std::uint32_t(welded.size()));
      return it->second;
    };
    bool degenerate = false;
    for (const Primitive* p : prims) {
      for (std::uint32_t t = 0; t + 2 < p->index_count; t += 3) {
        std::uint32_t w[3];
        for (int k = 0; k < 3; ++k) w[k] = weld(scene.indices[p->first_index + t + std::uint32_t(k)]);
        if (w[0] == w[1] || w[1] == w[2] || w[0] == w[2]) {
          degenerate = true;
          continue;
        }
        for (int k = 0; k < 3; ++k) {
          const std::uint32_t a = std::min(w[k], w[(k + 1) % 3]), b = std::max(w[k], w[(k + 1) % 3]);
          ++edges[(std::uint64_t(a) << 32) | b];
        }
      }
    }
    if (edges.empty() || degenerate) continue;
    const bool closed = std::all_of(edges.begin(), edges.end(), [](const auto& e) { return e.second == 2; });
    if (!closed) continue;
    for (const Primitive* p : prims) {
      out.insert(out.end(), scene.indices.begin() + p->first_index,
                 scene.indices.begin() + p->first_index + p->index_count);
    }
  }
  return out;
}

}  // namespace arealight
