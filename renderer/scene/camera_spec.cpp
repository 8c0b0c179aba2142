#include "renderer/scene/camera_spec.h"

namespace arealight {

namespace {

Camera base_camera(const Scene& scene, const CameraSpec& spec, float aspect) {
  if (!spec.name) {
    if (!scene.cameras.empty()) return scene.cameras.front();
    Camera cam = frame_bounds(scene.bounds, spec.fov.value_or(45.0f), aspect);
    if (spec.eye || spec.target) {
      const Camera defaults;
      cam.znear = defaults.znear;
      cam.zfar = defaults.zfar;
    }
    return cam;
  }
  std::string names;
  for (const Camera& c : scene.cameras) {
    if (c.name == *spec.name) return c;
    names += (names.empty() ? "" : ", ") + c.name;
  }
  throw CameraError("camera",
                    "the scene has no camera '" + *spec.name + "'" +
                        (names.empty() ? std::string(" (it has none)") : "; it has: " + names));
}

}  // namespace

Camera resolve_camera(const Scene& scene, const CameraSpec& spec, float aspect) {
  if (spec.up && glm::length(*spec.up) < 1e-6f)
    throw CameraError("up", "up must be a non-zero vector");
  if (spec.fov && !(*spec.fov > 0.0f && *spec.fov < 180.0f)) {
    throw CameraError("fov", "fov must be in (0, 180) degrees");
  }
  Camera cam = base_camera(scene, spec, aspect);
  if (spec.eye) cam.eye = *spec.eye;
  if (spec.target) cam.target = *spec.target;
  if (spec.up) cam.up = glm::normalize(*spec.up);
  if (spec.fov) cam.yfov_deg = *spec.fov;
  if (glm::length(cam.target - cam.eye) < 1e-6f)
    throw CameraError("target", "target must differ from eye");
  return cam;
}

}  // namespace arealight
