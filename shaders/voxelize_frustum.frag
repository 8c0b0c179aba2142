#version 450 core
// Each fragment sets the bits of the depth slices its surface crosses within the pixel (so
// surfaces seen edge-on leave no gaps); the framebuffer ORs them in (glLogicOp(GL_OR)).
// SOLID: each fragment instead writes every slice from its own to the far end and the framebuffer
// XORs them (glLogicOp(GL_XOR)), so a column holds the slices between an odd number of surfaces:
// the inside of closed objects (Eisemann & Decoret's solid slicemap).
// VOXEL_TARGETS render targets of 128 slices each.
in float v_depth;
in vec2 v_uv;
in vec2 v_uv1;
in float v_alpha;
uniform int u_voxel_res;
#include "slices.glsl"
#include "alpha_mask.glsl"

layout(location = 0) out uvec4 out_slices0;
#if VOXEL_TARGETS > 1
layout(location = 1) out uvec4 out_slices1;
#endif
#if VOXEL_TARGETS > 2
layout(location = 2) out uvec4 out_slices2;
#endif
#if VOXEL_TARGETS > 3
layout(location = 3) out uvec4 out_slices3;
#endif

void main() {
  if (alpha_masked(v_uv, v_uv1, v_alpha)) discard;  // a hole: no voxel
  float centre = depth_to_slice(v_depth);
  // At least half a slice either side of its centre, so a surface is one slice thick even where
  // its derivatives are wrong: along the edge two triangles of a quad share, llvmpipe gave NaN or
  // too small a span (a helper pixel's depth, presumably), the fragment set no slice or too few,
  // and light leaked through the seam.
  float half_span = 0.5 * fwidth(centre);
  half_span = half_span < 1e30 ? max(half_span, 0.5) : 1.0;
  int s0 = clamp(int(floor(centre - half_span)), 0, u_voxel_res - 1);
  int s1 = clamp(int(floor(centre + half_span)), 0, u_voxel_res - 1);
  s1 = min(s1, s0 + 31);
  uvec4 bits[4] = uvec4[4](uvec4(0u), uvec4(0u), uvec4(0u), uvec4(0u));
#ifdef SOLID
  int first = clamp(int(floor(centre)), 0, u_voxel_res);
  for (int w = 0; w < 16; ++w) {
    int lo = w * 32;
    uint word = first <= lo ? 0xFFFFFFFFu : (first >= lo + 32 ? 0u : (0xFFFFFFFFu << uint(first - lo)));
    bits[w >> 2][w & 3] = word;
  }
#else
  if (centre + half_span >= 0.0 && centre - half_span < float(u_voxel_res)) {
    for (int s = s0; s <= s1; ++s) bits[s >> 7][(s >> 5) & 3] |= 1u << uint(s & 31);
  }
#endif
  out_slices0 = bits[0];
#if VOXEL_TARGETS > 1
  out_slices1 = bits[1];
#endif
#if VOXEL_TARGETS > 2
  out_slices2 = bits[2];
#endif
#if VOXEL_TARGETS > 3
  out_slices3 = bits[3];
#endif
}
