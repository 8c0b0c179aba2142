#version 450 core
// G-buffer: world position + linear view depth, normal + roughness, base colour + metallic,
// emitted radiance + coverage.
in vec3 v_world;
in vec3 v_normal;
in vec2 v_uv;
in vec2 v_uv1;
in vec4 v_color;
in vec4 v_tangent;
in float v_depth;

uniform vec4 u_base_color;
uniform float u_metallic;
uniform float u_roughness;
uniform vec3 u_emission;  // emissive factor x strength
uniform float u_dielectric_f0;  // the non-metal specular lobe's F0 (Material::dielectric_f0)
uniform bool u_double_sided;
uniform bool u_has_base_tex;
uniform bool u_has_mr_tex;
uniform bool u_has_emissive_tex;
uniform bool u_has_normal_tex;
uniform bool u_has_occlusion_tex;
uniform float u_normal_scale;
uniform float u_occlusion_strength;
uniform bool u_alpha_mask;
uniform float u_alpha_cutoff;
// Per texture (base, metallic-roughness, emissive, normal, occlusion): the uv set it reads and
// its KHR_texture_transform matrix.
uniform mat3 u_uv_transform[5];
uniform int u_uv_set[5];
layout(binding = TEX_BASE_COLOR) uniform sampler2D u_base_tex;
layout(binding = TEX_METALLIC_ROUGHNESS) uniform sampler2D u_mr_tex;
layout(binding = TEX_EMISSIVE) uniform sampler2D u_emissive_tex;
layout(binding = TEX_NORMAL_MAP) uniform sampler2D u_normal_tex;
layout(binding = TEX_OCCLUSION) uniform sampler2D u_occlusion_tex;

layout(location = 0) out vec4 out_position;
layout(location = 1) out vec4 out_normal;
layout(location = 2) out vec4 out_albedo;
layout(location = 3) out vec4 out_emission;

vec2 tex_uv(int k) { return (u_uv_transform[k] * vec3(u_uv_set[k] == 1 ? v_uv1 : v_uv, 1.0)).xy; }

void main() {
  vec4 base = u_base_color * v_color;
  if (u_has_base_tex) base *= texture(u_base_tex, tex_uv(0));
  // alphaMode MASK (and BLEND, read as MASK): below the cutoff there is no surface.
  if (u_alpha_mask && base.a < u_alpha_cutoff) discard;
  vec3 n = normalize(v_normal);
  if (u_has_normal_tex) {
    vec3 t = v_tangent.xyz - n * dot(n, v_tangent.xyz);
    if (dot(t, t) > 1e-12) {
      t = normalize(t);
      vec3 b = cross(n, t) * (v_tangent.w < 0.0 ? -1.0 : 1.0);
      vec3 tn = texture(u_normal_tex, tex_uv(3)).xyz * 2.0 - 1.0;
      tn.xy *= u_normal_scale;
      n = normalize(mat3(t, b, n) * tn);
    }
  }
  if (u_double_sided && !gl_FrontFacing) n = -n;
  float metallic = u_metallic;
  float roughness = u_roughness;
  if (u_has_mr_tex) {
    vec4 mr = texture(u_mr_tex, tex_uv(1));
    roughness *= mr.g;
    metallic *= mr.b;
  }
  // Occlusion scales the light the base colour reflects (an approximation, see the README).
  if (u_has_occlusion_tex) base.rgb *= mix(1.0, texture(u_occlusion_tex, tex_uv(4)).r, u_occlusion_strength);
  vec3 emission = u_emission;
  if (u_has_emissive_tex) emission *= texture(u_emissive_tex, tex_uv(2)).rgb;
  // Emission is one-sided, like the VPLs that stand for it.
  if (!gl_FrontFacing) emission = vec3(0.0);
  out_position = vec4(v_world, v_depth);
  out_normal = vec4(n, clamp(roughness, 0.0, 1.0));
  out_albedo = vec4(base.rgb, clamp(metallic, 0.0, 1.0));
  out_emission = vec4(emission, u_dielectric_f0);
}
