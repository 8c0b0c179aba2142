#version 450 core
// The world grid's occupancy pyramid, one level per dispatch: a cell of level L (2^L voxels on a
// side) is 1 when any voxel inside it is set. Level 1 reads the grid's bits (32 z-voxels per
// texel); each further level ORs the 8 cells below it. The march skips empty cells whole.
layout(local_size_x = 4, local_size_y = 4, local_size_z = 4) in;
#ifdef FROM_BITS
layout(r32ui, binding = IMG_OCCUPANCY_BELOW) readonly uniform uimage3D u_below;
#else
layout(r8ui, binding = IMG_OCCUPANCY_BELOW) readonly uniform uimage3D u_below;
#endif
layout(r8ui, binding = IMG_OCCUPANCY_LEVEL) writeonly uniform uimage3D u_level;

void main() {
  ivec3 c = ivec3(gl_GlobalInvocationID);
  if (any(greaterThanEqual(c, imageSize(u_level)))) return;
  uint any_set = 0u;
  for (int dy = 0; dy < 2; ++dy) {
    for (int dx = 0; dx < 2; ++dx) {
#ifdef FROM_BITS
      int z = 2 * c.z;
      uint word = imageLoad(u_below, ivec3(2 * c.x + dx, 2 * c.y + dy, z >> 5)).r;
      any_set |= (word >> uint(z & 31)) & 3u;
#else
      any_set |= imageLoad(u_below, ivec3(2 * c.x + dx, 2 * c.y + dy, 2 * c.z)).r;
      any_set |= imageLoad(u_below, ivec3(2 * c.x + dx, 2 * c.y + dy, 2 * c.z + 1)).r;
#endif
    }
  }
  imageStore(u_level, c, uvec4(any_set != 0u ? 1u : 0u));
}
