// The upsampling of one texel (after multires.glsl): a texel gathered at its level keeps its
// value; a texel resolved by a coarser level takes the bilinear blend of the (up to four) nearest
// texels of the level above that hold a value, weights renormalised; a texel resolved by finer
// levels holds none (alpha 0). upsample.frag runs it level by level into the flattened buffer;
// compose.frag (UPSAMPLE) runs it for level 0 at each pixel, reading level 1 as upsampled.
layout(binding = TEX_GATHERED_IRRADIANCE) uniform sampler2D u_gathered_irradiance;
layout(binding = TEX_GATHERED_SPECULAR) uniform sampler2D u_gathered_specular;
layout(binding = TEX_UPSAMPLED_IRRADIANCE) uniform sampler2D u_up_irradiance;
layout(binding = TEX_UPSAMPLED_SPECULAR) uniform sampler2D u_up_specular;

// Texel t of `level` upsampled: irradiance (alpha 1 where it holds a value) and specular (alpha:
// the unshadowed irradiance's luminance).
void upsample_texel(ivec2 t, int level, out vec4 irradiance, out vec4 specular) {
  ivec2 p = u_level_rect[level].xy + t;
  vec4 g = texelFetch(u_gathered_irradiance, p, 0);
  if (g.a > 0.0) {
    irradiance = g;
    specular = texelFetch(u_gathered_specular, p, 0);
    return;
  }
  irradiance = vec4(0.0);
  specular = vec4(0.0);
  if (level == u_level_count - 1 || discontinuous(t, level)) return;
  ivec4 r = u_level_rect[level + 1];
  vec2 c = (vec2(t) + 0.5) * 0.5 - 0.5;
  ivec2 i0 = ivec2(floor(c));
  vec2 f = c - vec2(i0);
  vec3 irr = vec3(0.0);
  vec4 spec = vec4(0.0);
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
  if (wsum <= 0.0) return;
  irradiance = vec4(irr / wsum, 1.0);
  specular = spec / wsum;
}
