#version 450 core
// World voxelization of small triangles without the rasteriser: one invocation per triangle
// projects it along its dominant axis (as voxelize_world.geom does), and when its projection
// covers at most u_max_pixels pixel centres it sets their voxels itself, with the same coverage
// (pixel centres inside; a centre on an edge is taken by both triangles, which an OR of bits
// makes harmless, where the rasteriser gives it to one), the same interpolated depth and
// the same depth span (fwidth of the depth plane) as voxelize_world.frag. Larger triangles are
// appended to an index list drawn afterwards by the rasterising path (an indirect draw).
// Alpha-masked scenes do not come here (their holes need the material's texture per fragment).
layout(local_size_x = 64) in;
layout(std430, binding = SSBO_VOXEL_VERTICES) readonly buffer Vertices { float vertex_floats[]; };
layout(std430, binding = SSBO_VOXEL_INDICES) readonly buffer Indices { uint indices[]; };
layout(std430, binding = SSBO_VOXEL_LARGE) writeonly buffer Large { uint large[]; };
// A DrawElementsIndirectCommand: count, instanceCount, firstIndex, baseVertex, baseInstance.
layout(std430, binding = SSBO_VOXEL_DRAW) buffer Draw { uint draw_count; uint draw_rest[4]; };
layout(r32ui, binding = IMG_VOXEL_GRID) uniform coherent uimage3D u_grid;
uniform vec3 u_grid_min;
uniform vec3 u_grid_size;
uniform int u_voxel_res;
uniform uint u_triangles;
uniform int u_max_pixels;
uniform int u_vertex_floats;  // floats per vertex (position first)

vec3 grid_position(uint i) {
  uint b = i * uint(u_vertex_floats);
  vec3 p = vec3(vertex_floats[b], vertex_floats[b + 1u], vertex_floats[b + 2u]);
  return (p - u_grid_min) / u_grid_size * float(u_voxel_res);
}

void set_voxel(ivec3 v) {
  if (any(lessThan(v, ivec3(0))) || any(greaterThanEqual(v, ivec3(u_voxel_res)))) return;
  imageAtomicOr(u_grid, ivec3(v.xy, v.z >> 5), 1u << uint(v.z & 31));
}

// Twice the signed area of (a, b, c).
float edge(vec2 a, vec2 b, vec2 c) { return (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x); }

void main() {
  uint t = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * 64u;
  if (t >= u_triangles) return;
  uint i0 = indices[3u * t], i1 = indices[3u * t + 1u], i2 = indices[3u * t + 2u];
  vec3 g[3] = vec3[3](grid_position(i0), grid_position(i1), grid_position(i2));
  vec3 n = abs(cross(g[1] - g[0], g[2] - g[0]));
  int axis = (n.x >= n.y && n.x >= n.z) ? 0 : (n.y >= n.z ? 1 : 2);
  ivec2 uv_axes = axis == 0 ? ivec2(1, 2) : (axis == 1 ? ivec2(0, 2) : ivec2(0, 1));
  vec2 p[3];
  float d[3];
  for (int k = 0; k < 3; ++k) {
    p[k] = vec2(g[k][uv_axes.x], g[k][uv_axes.y]);
    d[k] = g[k][axis];
  }
  float area = edge(p[0], p[1], p[2]);
  if (area == 0.0) return;  // seen edge-on: the rasteriser draws nothing either
  vec2 lo = min(min(p[0], p[1]), p[2]), hi = max(max(p[0], p[1]), p[2]);
  ivec2 first = ivec2(ceil(lo - 0.5)), last = ivec2(floor(hi - 0.5));
  ivec2 span = max(last - first + 1, ivec2(0));
  if (span.x * span.y > u_max_pixels) {
    uint at = atomicAdd(draw_count, 3u);
    large[at] = i0;
    large[at + 1u] = i1;
    large[at + 2u] = i2;
    return;
  }
  if (area < 0.0) {  // counter-clockwise, so that inside is where every edge function is positive
    vec2 sp = p[1]; p[1] = p[2]; p[2] = sp;
    float sd = d[1]; d[1] = d[2]; d[2] = sd;
    area = -area;
  }
  // The depth plane's gradient in pixels: fwidth of the interpolated depth.
  vec2 e1 = p[1] - p[0], e2 = p[2] - p[0];
  vec2 grad = vec2((d[1] - d[0]) * e2.y - (d[2] - d[0]) * e1.y, (d[2] - d[0]) * e1.x - (d[1] - d[0]) * e2.x) / area;
  float half_span = 0.5 * (abs(grad.x) + abs(grad.y));
  for (int y = first.y; y <= last.y; ++y) {
    for (int x = first.x; x <= last.x; ++x) {
      vec2 c = vec2(x, y) + 0.5;
      float w0 = edge(p[1], p[2], c), w1 = edge(p[2], p[0], c), w2 = edge(p[0], p[1], c);
      if (w0 < 0.0 || w1 < 0.0 || w2 < 0.0) continue;
      float depth = (w0 * d[0] + w1 * d[1] + w2 * d[2]) / area;
      int d0 = int(floor(depth - half_span)), d1 = int(floor(depth + half_span));
      for (int k = d0; k <= min(d1, d0 + 3); ++k) {
        ivec3 v;
        v[uv_axes.x] = x;
        v[uv_axes.y] = y;
        v[axis] = k;
        set_voxel(v);
      }
    }
  }
}
