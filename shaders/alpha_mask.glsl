// alphaMode MASK outside the G-buffer (the voxelization): the same test as gbuffer.frag's, on the
// base colour's alpha (factor x vertex colour x texture). renderer/passes/gbuffer.h sets these.
uniform bool u_alpha_mask;
uniform float u_alpha_cutoff;
uniform vec4 u_base_color;
uniform bool u_has_base_tex;
uniform mat3 u_uv_transform[5];
uniform int u_uv_set[5];
layout(binding = TEX_BASE_COLOR) uniform sampler2D u_base_tex;

bool alpha_masked(vec2 uv0, vec2 uv1, float vertex_alpha) {
  if (!u_alpha_mask) return false;
  float a = u_base_color.a * vertex_alpha;
  if (u_has_base_tex) a *= texture(u_base_tex, (u_uv_transform[0] * vec3(u_uv_set[0] == 1 ? uv1 : uv0, 1.0)).xy).a;
  return a < u_alpha_cutoff;
}
