// The camera's matrices for a frame: view, projection and their product, with near and far planes
// fitted to the scene. The G-buffer pass rasterises with them; the CPU paths cast their primary
// rays through their inverse.
#pragma once

#include <glm/glm.hpp>

#include "renderer/scene/scene.h"

namespace arealight {

struct CameraMatrices {
  glm::mat4 view{1.0f};
  glm::mat4 proj{1.0f};
  glm::mat4 view_proj{1.0f};
  glm::vec3 eye{0.0f};
  float znear = 0.01f, zfar = 100.0f;
};

// Near and far planes fitted to the scene's bounds.
CameraMatrices camera_matrices(const Camera& camera, const Bounds& bounds, float aspect);

}  // namespace arealight
