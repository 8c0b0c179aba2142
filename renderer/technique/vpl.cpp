#include "renderer/technique/vpl.h"

#include <algorithm>
#include <cmath>

namespace arealight {

glm::vec3 vpl_irradiance(const VplRecord& v, glm::vec3 x, glm::vec3 n, glm::vec3& l) {
  if (v.radiance.w > 2.5f) {
    l = -glm::vec3(v.position_area);
    return glm::vec3(v.radiance) * std::max(glm::dot(n, l), 0.0f);
  }
  const glm::vec3 d = glm::vec3(v.position_area) - x;
  const float d2 = glm::dot(d, d);
  l = d / std::sqrt(std::max(d2, 1e-12f));
  const float cos_s = glm::dot(n, l);
  if (cos_s <= 0.0f) return glm::vec3(0.0f);
  if (v.radiance.w > 1.5f) {
    float att = 1.0f / std::max(d2, 1e-12f);
    const float range = v.position_area.w;
    if (range > 0.0f) {
      const float r = d2 / (range * range);
      const float w = std::clamp(1.0f - r * r, 0.0f, 1.0f);
      att *= w * w;
    }
    const glm::vec3 axis(v.normal_lod);
    if (glm::dot(axis, axis) > 0.0f) {
      const float t = std::clamp(glm::dot(axis, -l) * v.uv_light.x + v.uv_light.y, 0.0f, 1.0f);
      att *= t * t;
    }
    return glm::vec3(v.radiance) * (cos_s * att);
  }
  const float cos_l = -glm::dot(glm::vec3(v.normal_lod), l);
  if (cos_l <= 0.0f) return glm::vec3(0.0f);
  const float area = v.position_area.w;
  return glm::vec3(v.radiance) * (area * cos_s * cos_l / std::max(d2, 0.5f * area));
}

glm::vec3 vpl_target(const VplRecord& v, glm::vec3 x) {
  return v.radiance.w > 2.5f ? x - glm::vec3(v.position_area) * v.position_area.w : glm::vec3(v.position_area);
}

}  // namespace arealight
