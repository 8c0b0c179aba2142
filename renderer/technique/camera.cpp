#include "renderer/technique/camera.h"

#include <algorithm>
#include <cmath>
#include <glm/gtc/matrix_transform.hpp>

namespace arealight {

CameraMatrices camera_matrices(const Camera& camera, const Bounds& bounds, float aspect) {
  CameraMatrices m;
  m.eye = camera.eye;
  glm::vec3 up = camera.up;
  const glm::vec3 fwd = camera.target - camera.eye;
  if (glm::length(glm::cross(glm::normalize(fwd), glm::normalize(up))) < 1e-4f) up = {0, 0, 1};
  m.view = glm::lookAt(camera.eye, camera.target, up);
  // Fit the depth range to the scene: the farthest corner of the bounds, and a near plane a
  // small fraction of it (never beyond what the camera asked for).
  float far_d = 0.0f;
  for (int i = 0; i < 8; ++i) {
    const glm::vec3 c((i & 1) ? bounds.max.x : bounds.min.x, (i & 2) ? bounds.max.y : bounds.min.y,
                      (i & 4) ? bounds.max.z : bounds.min.z);
    far_d = std::max(far_d, glm::length(c - camera.eye));
  }
  m.zfar = std::max(far_d * 1.05f, 1e-3f);
  m.znear = std::clamp(m.zfar * 1e-4f, 1e-4f, std::max(camera.znear, 1e-4f));
  m.proj = glm::perspective(glm::radians(camera.yfov_deg), aspect, m.znear, m.zfar);
  m.view_proj = m.proj * m.view;
  return m;
}

}  // namespace arealight
