// Visibility through the coarse binary voxel grid. Two grids share one interface:
//  - VOXEL_WORLD: a world-space grid over the scene's bounds, bits packed along z in an r32ui 3D
//    texture (res x res x res/32).
//  - otherwise the paper's frustum grid ("screen-space voxelization"): the camera's NDC x, y at
//    res x res, and res depth slices linear in view depth, stored as bits of RGBA32UI layers
//    (128 slices per layer).
// Segments are tested at jittered points (default) or walked voxel by voxel (MARCH_DDA).
uniform int u_voxel_res;
uniform int u_march_samples;
#ifdef VOXEL_WORLD
layout(binding = 8) uniform usampler3D u_voxels;
uniform vec3 u_grid_min;
uniform vec3 u_grid_size;  // world extent of the grid
#else
layout(binding = 8) uniform usampler2DArray u_voxels;
uniform mat4 u_voxel_view;
uniform mat4 u_voxel_view_proj;
uniform vec2 u_slice_range;  // view depth of the first slice's near face and the last's far face
uniform float u_voxel_tan_half_fov;  // the larger of the horizontal and vertical half-angle tangents
#endif

// Grid coordinates (voxel units, continuous); outside [0, res) on any axis: not in the grid.
vec3 grid_coord(vec3 p) {
#ifdef VOXEL_WORLD
  return (p - u_grid_min) / u_grid_size * float(u_voxel_res);
#else
  vec4 clip = u_voxel_view_proj * vec4(p, 1.0);
  if (clip.w <= 0.0) return vec3(-1.0);
  vec2 ndc = clip.xy / clip.w;
  float depth = -(u_voxel_view * vec4(p, 1.0)).z;
  float slice = (depth - u_slice_range.x) / (u_slice_range.y - u_slice_range.x);
  return vec3((ndc * 0.5 + 0.5), slice) * float(u_voxel_res);
#endif
}

bool voxel_set(ivec3 v) {
  if (any(lessThan(v, ivec3(0))) || any(greaterThanEqual(v, ivec3(u_voxel_res)))) return false;
#ifdef VOXEL_WORLD
  uint word = texelFetch(u_voxels, ivec3(v.xy, v.z >> 5), 0).r;
  return (word & (1u << uint(v.z & 31))) != 0u;
#else
  uvec4 words = texelFetch(u_voxels, ivec3(v.xy, v.z >> 7), 0);
  uint word = words[(v.z >> 5) & 3];
  return (word & (1u << uint(v.z & 31))) != 0u;
#endif
}

// World size of a voxel around p (its largest edge), for offsets that avoid self-shadowing.
float voxel_extent(vec3 p) {
#ifdef VOXEL_WORLD
  vec3 e = u_grid_size / float(u_voxel_res);
  return max(e.x, max(e.y, e.z));
#else
  float depth = max(-(u_voxel_view * vec4(p, 1.0)).z, u_slice_range.x);
  float across = 2.0 * depth * u_voxel_tan_half_fov / float(u_voxel_res);
  float along = (u_slice_range.y - u_slice_range.x) / float(u_voxel_res);
  return max(across, along);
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

// Is the segment a -> b free of occupied voxels?
bool segment_visible(vec3 a, vec3 b, uint seed) {
#ifdef MARCH_DDA
  vec3 ga = grid_coord(a), gb = grid_coord(b);
#ifdef VOXEL_WORLD
  // Amanatides & Woo: visit every voxel the segment crosses.
  vec3 d = gb - ga;
  ivec3 v = ivec3(floor(ga));
  ivec3 last = ivec3(floor(gb));
  ivec3 step_dir = ivec3(sign(d));
  vec3 inv = vec3(abs(d.x) > 1e-9 ? 1.0 / abs(d.x) : 1e30, abs(d.y) > 1e-9 ? 1.0 / abs(d.y) : 1e30,
                  abs(d.z) > 1e-9 ? 1.0 / abs(d.z) : 1e30);
  vec3 frac_next = mix(ga - floor(ga), 1.0 - (ga - floor(ga)), greaterThan(d, vec3(0.0)));
  vec3 t_max = vec3(step_dir.x != 0 ? frac_next.x * inv.x : 1e30, step_dir.y != 0 ? frac_next.y * inv.y : 1e30,
                    step_dir.z != 0 ? frac_next.z * inv.z : 1e30);
  vec3 t_delta = inv;
  int budget = 3 * u_voxel_res + 3;
  for (int i = 0; i < budget; ++i) {
    if (voxel_set(v)) return false;
    if (v == last) break;
    if (t_max.x < t_max.y && t_max.x < t_max.z) {
      if (t_max.x > 1.0) break;
      v.x += step_dir.x;
      t_max.x += t_delta.x;
    } else if (t_max.y < t_max.z) {
      if (t_max.y > 1.0) break;
      v.y += step_dir.y;
      t_max.y += t_delta.y;
    } else {
      if (t_max.z > 1.0) break;
      v.z += step_dir.z;
      t_max.z += t_delta.z;
    }
  }
  return true;
#else
  // The frustum grid is projective: a world segment is not straight in it, so walk it in steps
  // of half a voxel of its longest axis in grid space.
  vec3 span = abs(gb - ga);
  int steps = clamp(int(ceil(2.0 * max(span.x, max(span.y, span.z)))), 1, 4 * u_voxel_res);
  for (int i = 0; i <= steps; ++i) {
    vec3 p = mix(a, b, float(i) / float(steps));
    if (voxel_set(ivec3(floor(grid_coord(p))))) return false;
  }
  return true;
#endif
#else
  uint state = seed;
  for (int i = 0; i < u_march_samples; ++i) {
    float t = (float(i) + unit_random(state)) / float(u_march_samples);
    if (voxel_set(ivec3(floor(grid_coord(mix(a, b, t)))))) return false;
  }
  return true;
#endif
}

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
