#version 450 core
// The world grid's occupancy pyramid, every level in one dispatch (voxel_mip.comp takes one
// dispatch a level, each cell reading 8 cells below): one workgroup per brick of 32^3 voxels
// (32 x 32 columns, one word of 32 z-voxels), 16 x 16 invocations each owning 2 x 2 columns.
// Level 1 (cells of 2 voxels) comes from the bits, each further level ORs 2 x 2 x 2 cells of the
// one below through shared memory, the z axis as the bits of a word. A cell of level L is 1 when
// any voxel inside it is set: the same cells, bit for bit, as voxel_mip.comp's pyramid, which
// stays as the reference the tests hold this one to. `u_bricks` records, per brick, whether the
// last build set any of its voxels: a brick empty then and now has an all-zero pyramid already
// and stores nothing.
layout(local_size_x = 16, local_size_y = 16) in;
layout(r32ui, binding = IMG_OCCUPANCY_BELOW) readonly uniform uimage3D u_bits;
// Past the voxelizer's own storage blocks (voxelize_world.comp), which this program does not use.
layout(std430, binding = SSBO_VOXEL_DRAW + 1) buffer Bricks { uint u_bricks[]; };
// Levels 1 .. 4: the occupancy texture's mips 0 .. 3, on consecutive image units.
layout(r8ui, binding = IMG_OCCUPANCY_LEVEL) writeonly uniform uimage3D u_level1;
layout(r8ui, binding = IMG_OCCUPANCY_LEVEL + 1) writeonly uniform uimage3D u_level2;
layout(r8ui, binding = IMG_OCCUPANCY_LEVEL + 2) writeonly uniform uimage3D u_level3;
layout(r8ui, binding = IMG_OCCUPANCY_LEVEL + 3) writeonly uniform uimage3D u_level4;
uniform int u_levels;  // occupancy levels the grid has (1 .. 4)
shared uint s_any;
// Per column of a level (x, y inside the brick), its cells along z as the bits of a word.
shared uint s_cells[16][16];

uint brick_index() {
  return (gl_WorkGroupID.z * gl_NumWorkGroups.y + gl_WorkGroupID.y) * gl_NumWorkGroups.x + gl_WorkGroupID.x;
}

// The cells of one column of a level, `cells` along z as bits, stored where the level has them:
// a grid whose size is not a multiple of 32 has a partial last brick, whose cells past a level's
// end (the levels halve rounding down) fall outside that mip's image, and a store to a texel
// outside an image has no effect (GL 4.5, 8.26: an invalid texel). VoxelizeTest holds every level
// to voxel_mip.comp's, bit for bit, at such sizes.
#define STORE_COLUMN(image, xy, z0, cells, n)                                 \
  for (int k = 0; k < (n); ++k) imageStore(image, ivec3(xy, (z0) + k), uvec4(((cells) >> uint(k)) & 1u))

// Pairs of bits ORed into one: bit k of the result is bit 2k | bit 2k + 1 of `w`.
uint pair_bits(uint w) {
  uint r = (w | (w >> 1u)) & 0x55555555u;
  r = (r | (r >> 1u)) & 0x33333333u;
  r = (r | (r >> 2u)) & 0x0F0F0F0Fu;
  r = (r | (r >> 4u)) & 0x00FF00FFu;
  return (r | (r >> 8u)) & 0x0000FFFFu;
}

void main() {
  uint brick = brick_index();
  ivec3 word0 = ivec3(gl_WorkGroupID.xy * 32u, gl_WorkGroupID.z);
  ivec2 me = ivec2(gl_LocalInvocationID.xy);
  if (me == ivec2(0)) s_any = 0u;
  barrier();
  uint w = 0u;
  for (int dy = 0; dy < 2; ++dy)
    for (int dx = 0; dx < 2; ++dx) w |= imageLoad(u_bits, word0 + ivec3(2 * me + ivec2(dx, dy), 0)).r;
  if (w != 0u) atomicOr(s_any, 1u);
  barrier();
  uint was = u_bricks[brick];
  bool any_set = s_any != 0u;
  if (!any_set && was == 0u) return;  // the whole workgroup leaves together
  // Level 1: this invocation's column of 2 x 2 voxel columns, 16 cells along z.
  uint cells = pair_bits(w);
  ivec3 cell0 = ivec3(gl_WorkGroupID.xy * 16u, gl_WorkGroupID.z * 16u);
  STORE_COLUMN(u_level1, cell0.xy + me, cell0.z, cells, 16);
  s_cells[me.y][me.x] = cells;
  int n = 16;  // columns across and cells along z at the level just stored
  for (int level = 2; level <= u_levels; ++level) {
    barrier();
    int half_n = n / 2;
    bool inside = me.x < half_n && me.y < half_n;
    uint below = 0u;
    if (inside) {
      below = s_cells[2 * me.y][2 * me.x] | s_cells[2 * me.y][2 * me.x + 1] | s_cells[2 * me.y + 1][2 * me.x] |
              s_cells[2 * me.y + 1][2 * me.x + 1];
    }
    barrier();
    if (inside) {
      cells = pair_bits(below);
      int scale = 16 / half_n;  // level-1 cells per cell of this level, along an axis
      ivec2 xy = cell0.xy / scale + me;
      int z0 = cell0.z / scale;
      if (level == 2) {
        STORE_COLUMN(u_level2, xy, z0, cells, 8);
      } else if (level == 3) {
        STORE_COLUMN(u_level3, xy, z0, cells, 4);
      } else {
        STORE_COLUMN(u_level4, xy, z0, cells, 2);
      }
      s_cells[me.y][me.x] = cells;
    }
    n = half_n;
  }
  barrier();  // every invocation has read `was`
  if (me == ivec2(0)) u_bricks[brick] = any_set ? 1u : 0u;
}
