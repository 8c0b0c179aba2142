// Which triangles bound closed volumes: the solid voxelization may fill only the inside of
// watertight surfaces (an open surface would fill everything behind it).
#pragma once

#include <cstdint>
#include <vector>

#include "renderer/scene/scene.h"

namespace arealight {

// Indices (triples into Scene::vertices) of the triangles of every watertight group: the
// primitives of one node taken together (each primitive alone when it has no node), where every
// edge, with vertices welded by position, is shared by exactly two triangles. Alpha-masked
// primitives never count: their holes bound nothing.
std::vector<std::uint32_t> closed_surface_indices(const Scene& scene);

}  // namespace arealight
