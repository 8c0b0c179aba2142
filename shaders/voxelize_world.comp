#version 450 core
// World voxelization of small triangles without the rasteriser: one invocation per triangle
// projects it along its dominant axis (as voxelize_world.geom does), and when its projection
// covers at most u_max_pixels pixel centres it sets their voxels itself, with the same coverage
// (pixel centres inside; a centre on an edge is taken by both triangles, which an OR of bits
// makes harmless, where the rasteriser gives it to one), the same interpolated depth and
// the same depth span (fwidth of the depth plane) as voxelize_world.frag. Larger triangles are
// appended to an index list drawn afterwards by the rasterising path (an indirect draw).
// Alpha-masked scenes do not come here (their holes need the material's texture per fragment).
// The triangles are read through buffer textures over the scene's own buffers: a triangle's
// indices as one RGB32UI texel, a vertex's position as the first RGB32F texel of its record.
// llvmpipe loads a storage block's words one lane at a time, where a texel fetch loads a whole
// texel per lane; measured on the million-triangle sphere field, the pass takes about a third
// less. VERTEX_STORAGE: the same reads from storage blocks (the reference the tests hold the
// texels to, and the path for buffers past GL_MAX_TEXTURE_BUFFER_SIZE texels).
layout(local_size_x = 64) in;
#ifdef VERTEX_STORAGE
layout(std430, binding = SSBO_VOXEL_VERTICES) readonly buffer Vertices { float vertex_floats[]; };
layout(std430, binding = SSBO_VOXEL_INDICES) readonly buffer Indices { uint indices[]; };
#else
layout(binding = TEX_VOXEL_VERTICES) uniform samplerBuffer u_vertex_texels;  // RGB32F
layout(binding = TEX_VOXEL_INDICES) uniform usamplerBuffer u_index_texels;   // RGB32UI
#endif
layout(std430, binding = SSBO_VOXEL_LARGE) writeonly buffer Large { uint large[]; };
// A DrawElementsIndirectCommand: count, instanceCount, firstIndex, baseVertex, baseInstance.
layout(std430, binding = SSBO_VOXEL_DRAW) buffer Draw { uint draw_count; uint draw_rest[4]; };
layout(r32ui, binding = IMG_VOXEL_GRID) uniform coherent uimage3D u_grid;
uniform vec3 u_grid_min;
uniform vec3 u_grid_size;
uniform int u_voxel_res;
uniform uint u_first_triangle;  // this dispatch's triangles: [u_first_triangle, u_triangles)
uniform uint u_triangles;
uniform int u_max_pixels;
uniform int u_vertex_floats;  // floats per vertex (position first; a multiple of 3 for the texels)

vec3 grid_position(uint i) {
#ifdef VERTEX_STORAGE
  uint b = i * uint(u_vertex_floats);
  vec3 p = vec3(vertex_floats[b], vertex_floats[b + 1u], vertex_floats[b + 2u]);
#else
  vec3 p = texelFetch(u_vertex_texels, int(i * uint(u_vertex_floats / 3))).xyz;
#endif
  return (p - u_grid_min) / u_grid_size * float(u_voxel_res);
}

uvec3 triangle_indices(uint t) {
#ifdef VERTEX_STORAGE
  return uvec3(indices[3u * t], indices[3u * t + 1u], indices[3u * t + 2u]);
#else
  return texelFetch(u_index_texels, int(t)).xyz;
#endif
}

void set_voxel(ivec3 v) {
  if (any(lessThan(v, ivec3(0))) || any(greaterThanEqual(v, ivec3(u_voxel_res)))) return;
  imageAtomicOr(u_grid, ivec3(v.xy, v.z >> 5), 1u << uint(v.z & 31));
}

// Twice the signed area of (a, b, c).
float edge(vec2 a, vec2 b, vec2 c) { return (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x); }

void main() {
  uint t = u_first_triangle + gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * 64u;
  if (t >= u_triangles) return;
  uvec3 tri = triangle_indices(t);
  uint i0 = tri.x, i1 = tri.y, i2 = tri.z;
  vec3 g0 = grid_position(i0), g1 = grid_position(i1), g2 = grid_position(i2);
  vec3 n = abs(cross(g1 - g0, g2 - g0));
  int axis = (n.x >= n.y && n.x >= n.z) ? 0 : (n.y >= n.z ? 1 : 2);
  // Each vertex as (u, v, depth) along the axis: whole-vector selects, no index that varies.
  vec3 q0 = axis == 0 ? g0.yzx : (axis == 1 ? g0.xzy : g0);
  vec3 q1 = axis == 0 ? g1.yzx : (axis == 1 ? g1.xzy : g1);
  vec3 q2 = axis == 0 ? g2.yzx : (axis == 1 ? g2.xzy : g2);
  vec2 p0 = q0.xy, p1 = q1.xy, p2 = q2.xy;
  float area = edge(p0, p1, p2);
  if (area == 0.0) return;  // seen edge-on: the rasteriser draws nothing either
  vec2 lo = min(min(p0, p1), p2), hi = max(max(p0, p1), p2);
  ivec2 first = ivec2(ceil(lo - 0.5)), last = ivec2(floor(hi - 0.5));
  ivec2 span = max(last - first + 1, ivec2(0));
  if (span.x == 0 || span.y == 0) return;  // no pixel centre: nothing to set
  if (span.x * span.y > u_max_pixels) {
    uint at = atomicAdd(draw_count, 3u);
    large[at] = i0;
    large[at + 1u] = i1;
    large[at + 2u] = i2;
    return;
  }
  float d0 = q0.z, d1 = q1.z, d2 = q2.z;
  if (area < 0.0) {  // counter-clockwise, so that inside is where every edge function is positive
    vec2 sp = p1; p1 = p2; p2 = sp;
    float sd = d1; d1 = d2; d2 = sd;
    area = -area;
  }
  // The depth plane's gradient in pixels: fwidth of the interpolated depth.
  vec2 e1 = p1 - p0, e2 = p2 - p0;
  vec2 grad = vec2((d1 - d0) * e2.y - (d2 - d0) * e1.y, (d2 - d0) * e1.x - (d1 - d0) * e2.x) / area;
  float half_span = 0.5 * (abs(grad.x) + abs(grad.y));
  for (int y = first.y; y <= last.y; ++y) {
    for (int x = first.x; x <= last.x; ++x) {
      vec2 c = vec2(x, y) + 0.5;
      float w0 = edge(p1, p2, c), w1 = edge(p2, p0, c), w2 = edge(p0, p1, c);
      if (w0 < 0.0 || w1 < 0.0 || w2 < 0.0) continue;
      float depth = (w0 * d0 + w1 * d1 + w2 * d2) / area;
      int k0 = int(floor(depth - half_span)), k1 = int(floor(depth + half_span));
      for (int k = k0; k <= min(k1, k0 + 3); ++k) {
        set_voxel(axis == 0 ? ivec3(k, x, y) : (axis == 1 ? ivec3(x, k, y) : ivec3(x, y, k)));
      }
    }
  }
}
