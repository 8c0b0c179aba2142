// Visibility through the coarse binary voxel grid. Two grids share one interface:
//  - VOXEL_WORLD: a world-space grid over the scene's bounds, bits packed along z in an r32ui 3D
//    texture (res x res x res/32).
//  - otherwise the paper's frustum grid ("screen-space voxelization"): the camera's NDC x, y at
//    res x res, and res depth slices, stored as bits of RGBA32UI layers (128 slices per layer).
//    Slices are spaced logarithmically in view depth over the depth range the frame needs (what
//    is seen and the lights), so a voxel is as deep as it is wide at every distance: its size
//    follows the receiver's own footprint, not the scene's extent.
// Segments are walked voxel by voxel (MARCH_DDA, the default: no surface can be stepped over) or
// tested at jittered points (the paper's sampled march: cheaper, but it may miss thin surfaces).


uniform int u_voxel_res;
uniform int u_march_samples;
#ifdef VOXEL_WORLD
layout(binding = TEX_VOXELS) uniform usampler3D u_voxels;
layout(binding = TEX_OCCUPANCY) uniform usampler3D u_occupancy;  // mip m: cells of 2^(m+1) voxels, 1 if any is set
uniform int u_occupancy_levels;
uniform vec3 u_grid_min;
uniform vec3 u_grid_size;  // world extent of the grid
#else
layout(binding = TEX_VOXELS) uniform usampler2DArray u_voxels;
uniform mat4 u_voxel_view;
uniform mat4 u_voxel_view_proj;
uniform float u_voxel_tan_half_fov;  // the larger of the horizontal and vertical half-angle tangents
#include "slices.glsl"
#endif

#ifdef VOXEL_WORLD
bool voxel_set(ivec3 v) {
  if (any(lessThan(v, ivec3(0))) || any(greaterThanEqual(v, ivec3(u_voxel_res)))) return false;
  uint word = texelFetch(u_voxels, ivec3(v.xy, v.z >> 5), 0).r;
  return (word & (1u << uint(v.z & 31))) != 0u;
}
#else
bool voxel_set(ivec3 v) {
  if (any(lessThan(v, ivec3(0))) || any(greaterThanEqual(v, ivec3(u_voxel_res)))) return false;
  uvec4 words = texelFetch(u_voxels, ivec3(v.xy, v.z >> 7), 0);
  uint word = words[(v.z >> 5) & 3];
  return (word & (1u << uint(v.z & 31))) != 0u;
}

// Bits lo..lo+31 of the slice range [k0, k1] (k0 <= k1).
uint range_mask(int lo, int k0, int k1) {
  int a = max(k0 - lo, 0), b = min(k1 - lo, 31);
  if (a > b) return 0u;
  return (b - a == 31) ? 0xFFFFFFFFu : (((1u << uint(b - a + 1)) - 1u) << uint(a));
}

// Is any slice in [k0, k1] of column c set? One fetch per layer of 128 slices (the words of a
// layer are tested without a loop: llvmpipe counts every loop iteration against its limit).
bool column_set(ivec2 c, int k0, int k1) {
  k0 = max(k0, 0);
  k1 = min(k1, u_voxel_res - 1);
  for (int layer = k0 >> 7; layer <= (k1 >> 7); ++layer) {
    uvec4 words = texelFetch(u_voxels, ivec3(c, layer), 0);
    int lo = layer * 128;
    uvec4 masks = uvec4(range_mask(lo, k0, k1), range_mask(lo + 32, k0, k1), range_mask(lo + 64, k0, k1),
                        range_mask(lo + 96, k0, k1));
    if (any(notEqual(words & masks, uvec4(0u)))) return true;
  }
  return false;
}
#endif

// Grid coordinates (voxel units, continuous); outside [0, res) on any axis: not in the grid.
vec3 grid_coord(vec3 p) {
#ifdef VOXEL_WORLD
  return (p - u_grid_min) / u_grid_size * float(u_voxel_res);
#else
  vec4 clip = u_voxel_view_proj * vec4(p, 1.0);
  if (clip.w <= 0.0) return vec3(-1.0);
  vec2 ndc = clip.xy / clip.w;
  return vec3((ndc * 0.5 + 0.5) * float(u_voxel_res), depth_to_slice(clip.w));
#endif
}

// World size of a voxel around p (its largest edge), for offsets that avoid self-shadowing.
float voxel_extent(vec3 p) {
#ifdef VOXEL_WORLD
  vec3 e = u_grid_size / float(u_voxel_res);
  return max(e.x, max(e.y, e.z));
#else
  float depth = max(-(u_voxel_view * vec4(p, 1.0)).z, slice_near());
  float across = 2.0 * depth * u_voxel_tan_half_fov / float(u_voxel_res);
  return max(across, slice_thickness(depth));
#endif
}

// The most loop iterations one segment test takes (the gather splits its VPLs so that a loop
// nest stays under llvmpipe's iteration limit; see renderer/passes/gather.cpp).
int march_bound() {
#ifdef MARCH_DDA
#ifdef VOXEL_WORLD
  return 4 * u_voxel_res + 16;  // every voxel of a diagonal, plus the level changes
#else
  return 2 * u_voxel_res + 2;  // columns; each may loop over up to res/128 layers
#endif
#else
  return u_march_samples;
#endif
}

uint hash_u32(uint x) {
  x ^= x >> 16u;
  x *= 0x7feb352du;
  x ^= x >> 15u;
  x *= 0x846ca68bu;
  x ^= x >> 16u;
  return x;
}

float unit_random(inout uint state) {
  state = hash_u32(state);
  return float(state >> 8u) * (1.0 / 16777216.0);
}

#ifdef MARCH_DDA
#ifdef VOXEL_WORLD
// Every voxel the segment crosses is visited, but empty space is crossed a cell of the occupancy
// pyramid at a time: at each point take the cell of the current level; if it is empty, jump to
// where the segment leaves it and try one level up; if not, go one level down; a set voxel at
// level 0 blocks.
bool segment_visible(vec3 a, vec3 b, uint seed) {
  vec3 ga = grid_coord(a), gb = grid_coord(b);
  vec3 d = gb - ga;
  vec3 inv = vec3(abs(d.x) > 1e-9 ? 1.0 / d.x : 1e30, abs(d.y) > 1e-9 ? 1.0 / d.y : 1e30,
                  abs(d.z) > 1e-9 ? 1.0 / d.z : 1e30);
  // Clip to the grid's box.
  vec3 t0 = (vec3(0.0) - ga) * inv, t1 = (vec3(float(u_voxel_res)) - ga) * inv;
  vec3 tlo = min(t0, t1), thi = max(t0, t1);
  float t = max(max(max(tlo.x, tlo.y), tlo.z), 0.0);
  float t_end = min(min(min(thi.x, thi.y), thi.z), 1.0);
  vec3 nudge = sign(d) * 1e-3;  // a point on a cell face belongs to the cell the segment enters
  vec3 ahead = step(vec3(0.0), d);
  int level = min(1, u_occupancy_levels);  // the start is next to its own surface: begin low
  int budget = march_bound();
  for (int i = 0; i < budget && t < t_end; ++i) {
    ivec3 v = clamp(ivec3(floor(ga + t * d + nudge)), ivec3(0), ivec3(u_voxel_res - 1));
    // The pyramid's levels round down: at a voxel_res that is not a power of two a coarse level
    // does not cover the grid's last voxels. A cell past its level's end is taken as occupied, so
    // the walk goes down to a level that covers them.
    // (Level L >= 1 is mip L - 1 of a res / 2 texture: max(1, (res / 2) >> (L - 1)) cells a side.
    // Integer arithmetic: textureSize in this loop doubled the march's time on llvmpipe, and was
    // wrong there: llvmpipe (Mesa 22.3) answers textureSize(sampler, lod) for a batch of
    // invocations with the size of the lod its first one asks, so a segment at another level got
    // that level's end, and a cell past its own level's end was fetched (found empty) instead of
    // taken as occupied: 8-17% of the light through FidelityTest.AWallInTheGridsLastVoxels... at
    // 100, 104 and 200, with either pyramid.)
    ivec3 cell = v >> level;
    bool occupied = level == 0 ? voxel_set(v)
                    : any(greaterThanEqual(cell, ivec3(max(1, (u_voxel_res >> 1) >> (level - 1))))) ||
                          texelFetch(u_occupancy, cell, level - 1).r != 0u;
    if (occupied) {
      if (level == 0) return false;
      --level;
      continue;
    }
    float size = float(1 << level);
    vec3 far_face = (floor(vec3(cell)) + ahead) * size;
    vec3 tf = (far_face - ga) * inv;
    tf = mix(tf, vec3(1e30), lessThan(abs(d), vec3(1e-9)));
    t = min(min(tf.x, tf.y), tf.z);
    level = min(level + 1, u_occupancy_levels);
  }
  return true;
}
#else
// The frustum grid is projective, but a world segment still projects to a straight line in its
// x, y (NDC), and view depth along that line is the harmonic interpolation of the end depths. So
// walk the columns the line crosses (2D Amanatides & Woo) and test, in each, every slice between
// the depths where the segment enters and leaves it: one fetch covers 128 slices.
bool segment_visible(vec3 a, vec3 b, uint seed) {
  vec4 ca = u_voxel_view_proj * vec4(a, 1.0);
  vec4 cb = u_voxel_view_proj * vec4(b, 1.0);
  float near = slice_near();
  if (ca.w < near && cb.w < near) return true;
  // Clip to the slices' near depth (clip w is view depth).
  if (ca.w < near) ca = mix(ca, cb, (near - ca.w) / (cb.w - ca.w));
  if (cb.w < near) cb = mix(cb, ca, (near - cb.w) / (ca.w - cb.w));
  float res = float(u_voxel_res);
  vec2 ga = (ca.xy / ca.w * 0.5 + 0.5) * res;
  vec2 gb = (cb.xy / cb.w * 0.5 + 0.5) * res;
  vec2 d = gb - ga;
  ivec2 c = ivec2(floor(ga));
  ivec2 last = ivec2(floor(gb));
  ivec2 step_dir = ivec2(sign(d));
  vec2 inv = vec2(abs(d.x) > 1e-9 ? 1.0 / abs(d.x) : 1e30, abs(d.y) > 1e-9 ? 1.0 / abs(d.y) : 1e30);
  vec2 frac_next = mix(ga - floor(ga), 1.0 - (ga - floor(ga)), greaterThan(d, vec2(0.0)));
  vec2 s_max = vec2(step_dir.x != 0 ? frac_next.x * inv.x : 1e30, step_dir.y != 0 ? frac_next.y * inv.y : 1e30);
  float inv_wa = 1.0 / ca.w, inv_wb = 1.0 / cb.w;
  float s_in = 0.0;
  float k_in = depth_to_slice(ca.w);
  int budget = march_bound();
  for (int i = 0; i < budget; ++i) {
    float s_out = min(min(s_max.x, s_max.y), 1.0);
    float k_out = depth_to_slice(1.0 / mix(inv_wa, inv_wb, s_out));
    bool inside = all(greaterThanEqual(c, ivec2(0))) && all(lessThan(c, ivec2(u_voxel_res)));
    if (inside && column_set(c, int(floor(min(k_in, k_out))), int(floor(max(k_in, k_out))))) return false;
    if (s_out >= 1.0 || c == last) break;
    if (s_max.x < s_max.y) {
      c.x += step_dir.x;
      s_max.x += inv.x;
    } else {
      c.y += step_dir.y;
      s_max.y += inv.y;
    }
    s_in = s_out;
    k_in = k_out;
  }
  return true;
}
#endif
#else
bool segment_visible(vec3 a, vec3 b, uint seed) {
  uint state = seed;
  for (int i = 0; i < u_march_samples; ++i) {
    float t = (float(i) + unit_random(state)) / float(u_march_samples);
    if (voxel_set(ivec3(floor(grid_coord(mix(a, b, t)))))) return false;
  }
  return true;
}
#endif

// Visibility of a VPL at `light` (normal `light_n`) from surface point x (normal n): the
// segment starts and ends a voxel and a half away from both surfaces, so neither shadows itself.
bool vpl_visible(vec3 x, vec3 n, vec3 light, vec3 light_n, uint seed) {
  vec3 l = normalize(light - x);
  float ex = 1.5 * voxel_extent(x);
  float el = 1.5 * voxel_extent(light);
  vec3 a = x + n * ex + l * ex;
  vec3 b = light + light_n * el - l * el;
  if (dot(b - a, l) <= 0.0) return true;  // closer than the offsets: nothing fits between
  return segment_visible(a, b, seed);
}
