// The camera a request asks for (a scene camera by name, overrides), resolved against a scene.
// One rule for the daemon's bodies and queries and for the command line.
#pragma once

#include <glm/glm.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>

#include "renderer/scene/scene.h"

namespace arealight {

// What a request says about its camera; every part may be absent.
struct CameraSpec {
  std::optional<std::string> name;
  std::optional<glm::vec3> eye, target, up;
  std::optional<float> fov;  // vertical, degrees
};

// A spec that cannot be met. `field` is the part at fault: "camera" (an unknown name), "up",
// "fov" or "target" (eye equal to target); callers name it in their own terms.
struct CameraError : std::runtime_error {
  CameraError(std::string f, const std::string& message)
      : std::runtime_error(message), field(std::move(f)) {}
  std::string field;
};

// The camera `spec` names: the scene camera called `name`, else the scene's first camera, else
// frame_bounds(bounds, fov or 45, aspect). Then eye, target, up (normalised) and fov replace the
// chosen camera's. Where the bounds' framing is the base and the eye or target is replaced, the
// clip planes are Camera's defaults, since the framing's are fitted to its own eye. Throws
// CameraError for an unknown name, a zero up, a fov outside (0, 180) or eye equal to target.
Camera resolve_camera(const Scene& scene, const CameraSpec& spec, float aspect);

}  // namespace arealight
