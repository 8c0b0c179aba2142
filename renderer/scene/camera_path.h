// Camera paths: JSON-free keyframe paths interpolated smoothly, and glTF camera animations.
#pragma once

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>
#include <optional>
#include <string>
#include <vector>

#include "renderer/scene/scene.h"

namespace arealight {

// One key of a camera path. The view direction comes from `target` or from `orientation` (the
// glTF convention: the camera looks down its local -Z with +Y up); give exactly one.
struct CameraKeyframe {
  float time = 0.0f;  // seconds
  glm::vec3 eye{0.0f, 0.0f, 5.0f};
  std::optional<glm::vec3> target;
  std::optional<glm::quat> orientation;
  float yfov_deg = 45.0f;
};

// Keyframes sorted by time. Positions and targets follow a uniform Catmull-Rom
// spline through the keys (end keys duplicated), orientations are slerped, the field of view is
// interpolated linearly. Outside [first, last] the path holds its end keys.
class CameraPath {
 public:
  CameraPath() = default;
  // Checks keys (at least one, increasing times, one of target/orientation each, a positive fov,
  // no target equal to its eye); on failure returns false with `error` naming the key.
  static bool make(std::vector<CameraKeyframe> keys, CameraPath& out, std::string& error);

  const std::vector<CameraKeyframe>& keys() const { return keys_; }
  float start_time() const { return keys_.empty() ? 0.0f : keys_.front().time; }
  float end_time() const { return keys_.empty() ? 0.0f : keys_.back().time; }
  float duration() const { return end_time() - start_time(); }
  // The camera at time `t` (seconds, on the keys' clock). `up` is the world up for keys that give
  // a target.
  Camera evaluate(float t, glm::vec3 up = {0.0f, 1.0f, 0.0f}) const;

 private:
  std::vector<CameraKeyframe> keys_;
};

// Uniform Catmull-Rom through p1..p2 with neighbours p0, p3, at u in [0, 1].
glm::vec3 catmull_rom(const glm::vec3& p0, const glm::vec3& p1, const glm::vec3& p2,
                      const glm::vec3& p3, float u);

// The index of the camera that `animation` moves: the first scene camera whose node, or one of
// its ancestors, a channel of the animation targets. -1 when it moves no camera.
int animated_camera(const Scene& scene, const Animation& animation);

// Local transforms of every node with the animation's channels sampled at time `t` (clamped to
// the keys; linear, step and cubic-spline interpolation as glTF defines them).
std::vector<Node> sample_animation(const Scene& scene, const Animation& animation, float t);
// The same, on `nodes` in place (channels naming no node of `nodes` are skipped).
void apply_animation(const Animation& animation, float t, std::vector<Node>& nodes);

// The scene camera `camera` (an index into Scene::cameras, carried by a node) as the animation
// places it at time `t`: eye at the node's world origin, looking down its -Z, up its +Y.
Camera evaluate_camera_animation(const Scene& scene, const Animation& animation, int camera,
                                 float t);

}  // namespace arealight
