// The BRDF of shaders/brdf.glsl, term for term with the same names, for the CPU paths (the
// reference and the CPU backend).
#pragma once

#include <algorithm>
#include <cmath>
#include <glm/glm.hpp>

namespace arealight::brdf {

inline constexpr float kPi = 3.14159265358979f;
inline constexpr float kMinRoughness = 0.08f;

inline float ggx_distribution(float n_dot_h, float alpha) {
  const float a2 = alpha * alpha;
  const float d = n_dot_h * n_dot_h * (a2 - 1.0f) + 1.0f;
  return a2 / (kPi * d * d);
}

inline float smith_visibility(float n_dot_v, float n_dot_l, float alpha) {
  const float a2 = alpha * alpha;
  const float gv = n_dot_l * std::sqrt(n_dot_v * n_dot_v * (1.0f - a2) + a2);
  const float gl = n_dot_v * std::sqrt(n_dot_l * n_dot_l * (1.0f - a2) + a2);
  return 0.5f / std::max(gv + gl, 1e-6f);
}

inline glm::vec3 fresnel_schlick(glm::vec3 f0, float v_dot_h) {
  // x^5 by multiplication: std::pow is a libm call per VPL in the CPU gather's inner loop.
  const float x = 1.0f - std::clamp(v_dot_h, 0.0f, 1.0f), x2 = x * x;
  return f0 + (glm::vec3(1.0f) - f0) * (x2 * x2 * x);
}

inline glm::vec3 specular_brdf(glm::vec3 n, glm::vec3 v, glm::vec3 l, float roughness, glm::vec3 f0) {
  const glm::vec3 h = glm::normalize(v + l);
  const float n_dot_v = std::max(glm::dot(n, v), 1e-4f);
  const float n_dot_l = std::max(glm::dot(n, l), 0.0f);
  const float r = std::max(roughness, kMinRoughness);
  const float alpha = r * r;
  return ggx_distribution(std::max(glm::dot(n, h), 0.0f), alpha) *
         smith_visibility(n_dot_v, n_dot_l, alpha) * fresnel_schlick(f0, glm::dot(v, h));
}

inline glm::vec3 specular_f0(glm::vec3 base_color, float metallic, float dielectric_f0) {
  return glm::mix(glm::vec3(dielectric_f0), base_color, metallic);
}

inline float luminance(glm::vec3 c) { return 0.2126f * c.r + 0.7152f * c.g + 0.0722f * c.b; }

// Tone mapping of shaders/tonemap.glsl.
inline glm::vec3 tonemap_aces(glm::vec3 x) {
  return glm::clamp((x * (2.51f * x + 0.03f)) / (x * (2.43f * x + 0.59f) + 0.14f), 0.0f, 1.0f);
}

}  // namespace arealight::brdf
