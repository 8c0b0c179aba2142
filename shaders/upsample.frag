#version 450 core
// Upsampling, coarsest to finest, one level per draw: a texel gathered at this level keeps its
// value; a texel resolved by a coarser level takes the bilinear blend of the (up to four) nearest
// coarser texels that hold a value, weights renormalised; a texel resolved by finer levels holds
// none (alpha 0). Reads the level above from the same targets (a texture barrier separates draws).
#include "multires.glsl"
layout(binding = TEX_GATHERED_IRRADIANCE) uniform sampler2D u_gathered_irradiance;
layout(binding = TEX_GATHERED_SPECULAR) uniform sampler2D u_gathered_specular;
layout(binding = TEX_UPSAMPLED_IRRADIANCE) uniform sampler2D u_up_irradiance;
layout(binding = TEX_UPSAMPLED_SPECULAR) uniform sampler2D u_up_specular;
uniform int u_level;

layout(location = 0) out vec4 out_irradiance;
layout(location = 1) out vec4 out_specular;

void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  ivec2 t = p - u_level_rect[u_level].xy;
  vec4 g = texelFetch(u_gathered_irradiance, p, 0);
  if (g.a > 0.0) {
    out_irradiance = g;
    out_specular = texelFetch(u_gathered_specular, p, 0);
    return;
  }
  if (u_level == u_level_count - 1 || discontinuous(t, u_level)) {
    out_irradiance = vec4(0.0);
    out_specular = vec4(0.0);
    return;
  }
  int up = u_level + 1;
  ivec4 r = u_level_rect[up];
  vec2 c = (vec2(t) + 0.5) * 0.5 - 0.5;
  ivec2 i0 = ivec2(floor(c));
  vec2 f = c - vec2(i0);
  vec3 irr = vec3(0.0);
  vec4 spec = vec4(0.0);  // alpha: the unshadowed irradiance's luminance
  float wsum = 0.0;
  for (int dy = 0; dy <= 1; ++dy) {
    for (int dx = 0; dx <= 1; ++dx) {
      ivec2 q = clamp(i0 + ivec2(dx, dy), ivec2(0), r.zw - 1);
      float w = (dx == 1 ? f.x : 1.0 - f.x) * (dy == 1 ? f.y : 1.0 - f.y);
      vec4 v = texelFetch(u_up_irradiance, r.xy + q, 0);
      if (v.a <= 0.0 || w <= 0.0) continue;
      irr += w * v.rgb;
      spec += w * texelFetch(u_up_specular, r.xy + q, 0);
      wsum += w;
    }
  }
  if (wsum <= 0.0) {
    out_irradiance = vec4(0.0);
    out_specular = vec4(0.0);
    return;
  }
  out_irradiance = vec4(irr / wsum, 1.0);
  out_specular = spec / wsum;
}
