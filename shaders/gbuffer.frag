#version 450 core
// G-buffer: world position + linear view depth, normal + roughness, base colour + metallic,
// emitted radiance + coverage.
in vec3 v_world;
in vec3 v_normal;
in vec2 v_uv;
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
layout(binding = 0) uniform sampler2D u_base_tex;
layout(binding = 1) uniform sampler2D u_mr_tex;
layout(binding = 2) uniform sampler2D u_emissive_tex;

layout(location = 0) out vec4 out_position;
layout(location = 1) out vec4 out_normal;
layout(location = 2) out vec4 out_albedo;
layout(location = 3) out vec4 out_emission;

void main() {
  vec3 n = normalize(v_normal);
  if (u_double_sided && !gl_FrontFacing) n = -n;
  vec4 base = u_base_color;
  if (u_has_base_tex) base *= texture(u_base_tex, v_uv);
  float metallic = u_metallic;
  float roughness = u_roughness;
  if (u_has_mr_tex) {
    vec4 mr = texture(u_mr_tex, v_uv);
    roughness *= mr.g;
    metallic *= mr.b;
  }
  vec3 emission = u_emission;
  if (u_has_emissive_tex) emission *= texture(u_emissive_tex, v_uv).rgb;
  // Emission is one-sided, like the VPLs that stand for it.
  if (!gl_FrontFacing) emission = vec3(0.0);
  out_position = vec4(v_world, v_depth);
  out_normal = vec4(n, clamp(roughness, 0.0, 1.0));
  out_albedo = vec4(base.rgb, clamp(metallic, 0.0, 1.0));
  out_emission = vec4(emission, u_dielectric_f0);
}
