#include "renderer/scene/camera_path.h"

#include <algorithm>
#include <cmath>
#include <glm/gtc/matrix_transform.hpp>

namespace arealight {

namespace {

glm::quat to_quat(const glm::vec4& v) { return glm::normalize(glm::quat(v.w, v.x, v.y, v.z)); }

// The point a key looks at: its target, or one unit down its local -Z.
glm::vec3 key_target(const CameraKeyframe& k) {
  if (k.target) return *k.target;
  return k.eye + (*k.orientation) * glm::vec3(0.0f, 0.0f, -1.0f);
}

glm::quat key_orientation(const CameraKeyframe& k, glm::vec3 up) {
  if (k.orientation) return *k.orientation;
  const glm::vec3 f = glm::normalize(*k.target - k.eye);
  // quatLookAt wants a non-parallel up; fall back to +Z when looking straight up or down.
  const glm::vec3 u = std::abs(glm::dot(f, glm::normalize(up))) > 0.999f ? glm::vec3(0, 0, 1) : up;
  return glm::quatLookAt(f, u);
}

// Locates `t` among increasing `times`: the key before it and the fraction to the next.
void locate(const std::vector<float>& times, float t, std::size_t& i, float& u) {
  if (times.size() < 2 || t <= times.front()) {
    i = 0;
    u = 0.0f;
    return;
  }
  if (t >= times.back()) {
    i = times.size() - 1;
    u = 0.0f;
    return;
  }
  i = std::size_t(std::upper_bound(times.begin(), times.end(), t) - times.begin()) - 1;
  const float span = times[i + 1] - times[i];
  u = span > 0.0f ? (t - times[i]) / span : 0.0f;
}

glm::vec4 sample_channel(const AnimationChannel& c, float t) {
  const bool cubic = c.interpolation == AnimationChannel::Interpolation::cubic_spline;
  const std::size_t stride = cubic ? 3 : 1;
  const bool rotation = c.path == AnimationChannel::Path::rotation;
  const std::size_t n = std::min(c.times.size(), c.values.size() / stride);
  if (n == 0) return rotation ? glm::vec4(0, 0, 0, 1) : glm::vec4(0.0f);
  const std::vector<float> times(c.times.begin(), c.times.begin() + std::ptrdiff_t(n));
  std::size_t i = 0;
  float u = 0.0f;
  locate(times, t, i, u);
  auto value = [&](std::size_t k) { return c.values[k * stride + (cubic ? 1 : 0)]; };
  if (i + 1 >= n || c.interpolation == AnimationChannel::Interpolation::step || u == 0.0f) {
    return value(i);
  }
  if (c.interpolation == AnimationChannel::Interpolation::linear) {
    if (rotation) {
      const glm::quat q = glm::slerp(to_quat(value(i)), to_quat(value(i + 1)), u);
      return {q.x, q.y, q.z, q.w};
    }
    return glm::mix(value(i), value(i + 1), u);
  }
  // glTF cubic spline: Hermite with tangents scaled by the key interval.
  const float dt = times[i + 1] - times[i];
  const float u2 = u * u, u3 = u2 * u;
  const glm::vec4 out_tangent = c.values[i * 3 + 2] * dt;
  const glm::vec4 in_tangent = c.values[(i + 1) * 3] * dt;
  glm::vec4 v = (2 * u3 - 3 * u2 + 1) * value(i) + (u3 - 2 * u2 + u) * out_tangent +
                (-2 * u3 + 3 * u2) * value(i + 1) + (u3 - u2) * in_tangent;
  if (rotation) {
    const glm::quat q = to_quat(v);
    v = {q.x, q.y, q.z, q.w};
  }
  return v;
}

}  // namespace

glm::vec3 catmull_rom(const glm::vec3& p0, const glm::vec3& p1, const glm::vec3& p2,
                      const glm::vec3& p3, float u) {
  const float u2 = u * u, u3 = u2 * u;
  return 0.5f * ((2.0f * p1) + (-p0 + p2) * u + (2.0f * p0 - 5.0f * p1 + 4.0f * p2 - p3) * u2 +
                 (-p0 + 3.0f * p1 - 3.0f * p2 + p3) * u3);
}

bool CameraPath::make(std::vector<CameraKeyframe> keys, CameraPath& out, std::string& error) {
  if (keys.empty()) {
    error = "a camera path needs at least one keyframe";
    return false;
  }
  for (std::size_t i = 0; i < keys.size(); ++i) {
    const CameraKeyframe& k = keys[i];
    const std::string where = "keyframes[" + std::to_string(i) + "]";
    if (!std::isfinite(k.time)) {
      error = where + ".time must be a finite number";
      return false;
    }
    if (i > 0 && !(k.time > keys[i - 1].time)) {
      error = where + ".time must be greater than the previous key's";
      return false;
    }
    if (k.target.has_value() == k.orientation.has_value()) {
      error = where + " needs exactly one of target and orientation";
      return false;
    }
    if (k.target && glm::length(*k.target - k.eye) < 1e-6f) {
      error = where + ".target must differ from eye";
      return false;
    }
    if (k.orientation && !(glm::length(glm::vec4(k.orientation->x, k.orientation->y,
                                                 k.orientation->z, k.orientation->w)) > 1e-6f)) {
      error = where + ".orientation must be a non-zero quaternion";
      return false;
    }
    if (!(k.yfov_deg > 0.0f && k.yfov_deg < 180.0f)) {
      error = where + ".fov must be in (0, 180) degrees";
      return false;
    }
  }
  for (CameraKeyframe& k : keys) {
    if (k.orientation) k.orientation = glm::normalize(*k.orientation);
  }
  out.keys_ = std::move(keys);
  return true;
}

Camera CameraPath::evaluate(float t, glm::vec3 up) const {
  Camera cam;
  cam.name = "path";
  if (keys_.empty()) return cam;
  std::vector<float> times;
  times.reserve(keys_.size());
  for (const CameraKeyframe& k : keys_) times.push_back(k.time);
  std::size_t i = 0;
  float u = 0.0f;
  locate(times, t, i, u);
  const std::size_t n = keys_.size();
  const std::size_t j = std::min(i + 1, n - 1);
  const CameraKeyframe& a = keys_[i];
  const CameraKeyframe& b = keys_[j];
  const CameraKeyframe& before = keys_[i == 0 ? 0 : i - 1];
  const CameraKeyframe& after = keys_[std::min(j + 1, n - 1)];
  cam.eye = catmull_rom(before.eye, a.eye, b.eye, after.eye, u);
  cam.yfov_deg = glm::mix(a.yfov_deg, b.yfov_deg, u);
  cam.up = up;
  if (a.target && b.target) {
    cam.target =
        catmull_rom(key_target(before), key_target(a), key_target(b), key_target(after), u);
    if (glm::length(cam.target - cam.eye) < 1e-6f) cam.target = cam.eye + (*a.target - a.eye);
    return cam;
  }
  // Any key given by orientation: slerp orientations, so the path turns at a steady rate.
  const glm::quat q = glm::slerp(key_orientation(a, up), key_orientation(b, up), u);
  cam.target = cam.eye + q * glm::vec3(0.0f, 0.0f, -1.0f);
  cam.up = q * glm::vec3(0.0f, 1.0f, 0.0f);
  return cam;
}

int animated_camera(const Scene& scene, const Animation& animation) {
  auto moved = [&](int node) {
    for (int n = node, guard = 0; n >= 0 && n < int(scene.nodes.size()) && guard < 1024;
         n = scene.nodes[std::size_t(n)].parent, ++guard) {
      for (const AnimationChannel& c : animation.channels) {
        if (c.node == n) return true;
      }
    }
    return false;
  };
  for (std::size_t c = 0; c < scene.cameras.size(); ++c) {
    if (scene.cameras[c].node >= 0 && moved(scene.cameras[c].node)) return int(c);
  }
  return -1;
}

std::vector<Node> sample_animation(const Scene& scene, const Animation& animation, float t) {
  std::vector<Node> nodes = scene.nodes;
  apply_animation(animation, t, nodes);
  return nodes;
}

void apply_animation(const Animation& animation, float t, std::vector<Node>& nodes) {
  for (const AnimationChannel& c : animation.channels) {
    if (c.node < 0 || c.node >= int(nodes.size())) continue;
    Node& node = nodes[std::size_t(c.node)];
    const glm::vec4 v = sample_channel(c, t);
    switch (c.path) {
      case AnimationChannel::Path::translation:
        node.translation = glm::vec3(v);
        break;
      case AnimationChannel::Path::rotation:
        node.rotation = to_quat(v);
        break;
      case AnimationChannel::Path::scale:
        node.scale = glm::vec3(v);
        break;
    }
  }
}

Camera evaluate_camera_animation(const Scene& scene, const Animation& animation, int camera,
                                 float t) {
  if (camera < 0 || camera >= int(scene.cameras.size())) return {};
  Camera cam = scene.cameras[std::size_t(camera)];
  if (cam.node < 0 || cam.node >= int(scene.nodes.size())) return cam;
  // A scene holding only the sampled nodes reuses Scene's own parent walk.
  Scene posed;
  posed.nodes = sample_animation(scene, animation, t);
  const glm::mat4 m = posed.node_world_matrix(cam.node);
  cam.eye = glm::vec3(m * glm::vec4(0, 0, 0, 1));
  const glm::vec3 forward = glm::normalize(glm::vec3(m * glm::vec4(0, 0, -1, 0)));
  cam.target = cam.eye + forward;
  cam.up = glm::normalize(glm::vec3(m * glm::vec4(0, 1, 0, 0)));
  return cam;
}

}  // namespace arealight
