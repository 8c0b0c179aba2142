#version 450 core
// Light samples: each VPL of a grid light (a quad) takes its cell's mean over the light texture:
// the cell's parallelogram in uv (u_cell_s, u_cell_t around the VPL's uv) integrated over the
// texels of the finest mip level on which it spans at most kMaxCellTexels texels a side. An
// axis-aligned cell is exact there (each texel weighted by the part of it the cell covers); a
// rotated one averages kTaps x kTaps nearest-texel taps. The same as texture_cell_mean on the CPU,
// which stays on level 0. Other lights' VPLs read the mip level of their share.
#include "common.glsl"
layout(local_size_x = 64) in;

layout(std430, binding = SSBO_VPLS) buffer Vpls { Vpl vpls[]; };
layout(binding = TEX_LIGHT) uniform sampler2D u_emissive_tex;
uniform bool u_has_texture;
uniform bool u_grid;      // a grid light: u_cell_s and u_cell_t hold its cell's uv edges
uniform vec2 u_cell_s;
uniform vec2 u_cell_t;
uniform ivec2 u_wrap;     // per axis, as Wrap: 0 repeat, 1 clamp, 2 mirrored repeat
uniform vec3 u_emission;  // emissive factor x strength
uniform uint u_first;
uniform uint u_count;

const int kMaxCellTexels = 16;
const int kTaps = 16;

int wrap_index(int i, int n, int mode) {
  if (mode == 1) return clamp(i, 0, n - 1);
  if (mode == 2) {
    int p = ((i % (2 * n)) + 2 * n) % (2 * n);
    return p < n ? p : 2 * n - 1 - p;
  }
  return ((i % n) + n) % n;
}

vec3 fetch(ivec2 p, ivec2 size, int level) {
  return texelFetch(u_emissive_tex, ivec2(wrap_index(p.x, size.x, u_wrap.x), wrap_index(p.y, size.y, u_wrap.y)),
                    level).rgb;
}

// The length of texel i that [a, b] covers; a range thinner than 1e-6 texel counts whole.
float cover(float a, float b, int i) {
  return b - a <= 1e-6 ? 1.0 : max(min(b, float(i + 1)) - max(a, float(i)), 0.0);
}

vec3 cell_mean(vec2 c) {
  bool flat_s = min(abs(u_cell_s.x), abs(u_cell_s.y)) <= 1e-4 * length(u_cell_s);
  bool flat_t = min(abs(u_cell_t.x), abs(u_cell_t.y)) <= 1e-4 * length(u_cell_t);
  vec2 half_extent = 0.5 * (abs(u_cell_s) + abs(u_cell_t));  // of the cell's bounding box
  ivec2 size0 = textureSize(u_emissive_tex, 0);
  float span = 2.0 * max(half_extent.x * float(size0.x), half_extent.y * float(size0.y));
  int level = clamp(int(ceil(log2(max(span / float(kMaxCellTexels), 1.0)))), 0, textureQueryLevels(u_emissive_tex) - 1);
  ivec2 size = textureSize(u_emissive_tex, level);
  if (flat_s && flat_t) {
    vec2 a = (c - half_extent) * vec2(size), b = (c + half_extent) * vec2(size);
    ivec2 i0 = ivec2(floor(a));
    ivec2 i1 = min(max(i0 + 1, ivec2(ceil(b))), i0 + kMaxCellTexels + 2);
    // A cell inside the texture (the usual case) reads its texels without wrapping them.
    bool inside = all(greaterThanEqual(i0, ivec2(0))) && all(lessThanEqual(i1, size));
    vec3 sum = vec3(0.0);
    float total = 0.0;
    for (int y = i0.y; y < i1.y; ++y) {
      float wy = cover(a.y, b.y, y);
      for (int x = i0.x; x < i1.x; ++x) {
        float w = cover(a.x, b.x, x) * wy;
        sum += w * (inside ? texelFetch(u_emissive_tex, ivec2(x, y), level).rgb : fetch(ivec2(x, y), size, level));
        total += w;
      }
    }
    return sum / max(total, 1e-30);
  }
  vec3 sum = vec3(0.0);
  for (int j = 0; j < kTaps; ++j) {
    for (int i = 0; i < kTaps; ++i) {
      vec2 p = c + ((float(i) + 0.5) / float(kTaps) - 0.5) * u_cell_s + ((float(j) + 0.5) / float(kTaps) - 0.5) * u_cell_t;
      sum += fetch(ivec2(floor(p * vec2(size))), size, level);
    }
  }
  return sum / float(kTaps * kTaps);
}

void main() {
  uint i = gl_GlobalInvocationID.x;
  if (i >= u_count) return;
  Vpl v = vpls[u_first + i];
  vec3 l = u_emission;
  if (u_has_texture) l *= u_grid ? cell_mean(v.uv_light.xy) : textureLod(u_emissive_tex, v.uv_light.xy, v.normal_lod.w).rgb;
  vpls[u_first + i].radiance = vec4(l, 1.0);
}
