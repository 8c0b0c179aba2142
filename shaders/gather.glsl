// The gather's shading of one texel, shared by the fragment gather (gather.frag: full resolution,
// or the stencil-marked texels of the flattened buffer, one draw per level) and the compute gather
// (gather.comp: the compacted list of those texels). Every shaded texel sums VPLs
// [u_vpl_first, u_vpl_first + u_vpl_count): radiance * cos(surface) * cos(light) * area / d^2 (for
// point, spot and directional lights, their own terms: vpl_irradiance in common.glsl), kept as
// irradiance (the diffuse term, albedo applied at compose) and specular radiance.
// VISIBILITY: each VPL is tested against the voxel grid (shaders/voxel.glsl).
// A frame may split its VPLs over several additive runs (renderer/passes/gather.cpp says why), so
// every output is a sum.
#include "common.glsl"
#include "brdf.glsl"
#ifdef VISIBILITY
#include "voxel.glsl"
#endif

layout(std430, binding = SSBO_VPLS) readonly buffer Vpls { Vpl vpls[]; };
layout(binding = TEX_POSITION) uniform sampler2D u_position;  // world xyz, linear depth (0: background)
layout(binding = TEX_NORMAL) uniform sampler2D u_normal;    // normal, roughness
layout(binding = TEX_ALBEDO) uniform sampler2D u_albedo;    // base colour, metallic
layout(binding = TEX_EMISSION) uniform sampler2D u_emission;  // emission, dielectric F0
uniform int u_vpl_first;
uniform int u_vpl_count;
uniform vec3 u_eye;

// One VPL's light at the receiver (x, n, v, roughness, f0): the luminance of its irradiance is
// added to `unshadowed` and, when `visible`, the irradiance and the specular radiance to theirs.
// C++ twin: gather_vpl in renderer/technique/vpl_light.h (the CPU reference and backend).
void gather_vpl(Vpl vpl, vec3 x, vec3 n, vec3 v, float roughness, vec3 f0, bool visible,
                inout vec3 irradiance, inout vec3 specular, inout float unshadowed) {
  vec3 l;
  vec3 e = vpl_irradiance(vpl, x, n, l);
  if (e == vec3(0.0)) return;
  unshadowed += dot(e, vec3(0.2126, 0.7152, 0.0722));
  if (!visible) return;
  irradiance += e;
  specular += e * specular_brdf(n, v, l, roughness, f0);
}

uint hash_seed(ivec2 p) { return uint(p.x) * 73856093u ^ uint(p.y) * 19349663u; }

// The light of this run's VPLs at `texel` of G-buffer mip `level`, whose pixel in the target is p
// (the visibility jitter's seed): irradiance (alpha 1 for the first run, which marks a gathered
// texel) and specular (alpha: the unshadowed irradiance's luminance, which the visibility view
// divides the shadowed one by). Background texels get zero.
void gather_texel(ivec2 p, ivec2 texel, int level, out vec4 out_irradiance, out vec4 out_specular) {
  vec4 pos = texelFetch(u_position, texel, level);
  if (pos.w <= 0.0) {
    out_irradiance = vec4(0.0);
    out_specular = vec4(0.0);
    return;
  }
  vec4 nr = texelFetch(u_normal, texel, level);
  vec4 alb = texelFetch(u_albedo, texel, level);
  vec3 x = pos.xyz;
  vec3 n = normalize(nr.xyz);
  vec3 v = normalize(u_eye - x);
  vec3 f0 = specular_f0(alb.rgb, alb.a, texelFetch(u_emission, texel, level).a);
  vec3 irradiance = vec3(0.0);
  vec3 specular = vec3(0.0);
  float unshadowed = 0.0;  // luminance of the irradiance without visibility
  uint seed = hash_seed(p);
  bool cluster_seen = true;
  for (int i = u_vpl_first; i < u_vpl_first + u_vpl_count; ++i) {
    Vpl vpl = vpls[i];
#ifdef VISIBILITY
    int cluster = int(vpl.uv_light.w);
    if (cluster > 0) {
      // The cluster's visibility, towards its centre (a run's VPLs start at a cluster start).
      // A punctual light is a cluster of one, tested towards its target with no surface offset.
      bool punctual = vpl_is_punctual(vpl);
      vec3 centre = vec3(0.0);
      if (punctual) {
        centre = vpl_target(vpl, x);
      } else {
        for (int k = 0; k < cluster; ++k) centre += vpls[i + k].position_area.xyz;
        centre /= float(cluster);
      }
      vec3 centre_n = punctual ? vec3(0.0) : vpl.normal_lod.xyz;
      vec3 dc = centre - x;
      cluster_seen = dot(n, dc) <= 0.0 || (!punctual && dot(centre_n, dc) >= 0.0) ||
                     vpl_visible(x, n, centre, centre_n, seed + uint(i) * 0x9E3779B9u);
    }
#endif
    gather_vpl(vpl, x, n, v, nr.w, f0, cluster_seen, irradiance, specular, unshadowed);
  }
  out_irradiance = vec4(irradiance, u_vpl_first == 0 ? 1.0 : 0.0);
  out_specular = vec4(specular, unshadowed);
}
