// The BRDF: Lambert diffuse plus a GGX specular lobe (Smith height-correlated visibility,
// Schlick Fresnel). The CPU paths (renderer/technique/brdf.h) mirror these names.

// Roughness below this makes a VPL a visible speck on glossy surfaces.
const float MIN_ROUGHNESS = 0.08;

float ggx_distribution(float n_dot_h, float alpha) {
  float a2 = alpha * alpha;
  float d = n_dot_h * n_dot_h * (a2 - 1.0) + 1.0;
  return a2 / (PI * d * d);
}

// G / (4 n.l n.v), height-correlated Smith.
float smith_visibility(float n_dot_v, float n_dot_l, float alpha) {
  float a2 = alpha * alpha;
  float gv = n_dot_l * sqrt(n_dot_v * n_dot_v * (1.0 - a2) + a2);
  float gl = n_dot_v * sqrt(n_dot_l * n_dot_l * (1.0 - a2) + a2);
  return 0.5 / max(gv + gl, 1e-6);
}

vec3 fresnel_schlick(vec3 f0, float v_dot_h) {
  return f0 + (vec3(1.0) - f0) * pow(1.0 - clamp(v_dot_h, 0.0, 1.0), 5.0);
}

// Specular BRDF value for unit n (normal), v (to the eye), l (to the light).
vec3 specular_brdf(vec3 n, vec3 v, vec3 l, float roughness, vec3 f0) {
  vec3 h = normalize(v + l);
  float n_dot_v = max(dot(n, v), 1e-4);
  float n_dot_l = max(dot(n, l), 0.0);
  float r = max(roughness, MIN_ROUGHNESS);
  float alpha = r * r;
  return ggx_distribution(max(dot(n, h), 0.0), alpha) * smith_visibility(n_dot_v, n_dot_l, alpha) *
         fresnel_schlick(f0, dot(v, h));
}

vec3 specular_f0(vec3 base_color, float metallic, float dielectric_f0) {
  return mix(vec3(dielectric_f0), base_color, metallic);
}
