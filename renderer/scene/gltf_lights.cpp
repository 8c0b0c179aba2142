// KHR_lights_punctual: point, spot and directional lights placed by their nodes.
#include <cmath>

#include "renderer/scene/gltf_internal.h"

namespace arealight::gltf_detail {

namespace {

// Light definition i, checked; false with `error` set if it is malformed.
bool read_light(const tinygltf::Light& gl, std::size_t i, PunctualLight& l,
                std::vector<std::string>& warnings, std::string& error) {
  const std::string where = "KHR_lights_punctual light " + std::to_string(i);
  l.name = gl.name.empty() ? "light" + std::to_string(i) : gl.name;
  if (gl.type == "point") {
    l.type = PunctualLight::Type::point;
  } else if (gl.type == "spot") {
    l.type = PunctualLight::Type::spot;
  } else if (gl.type == "directional") {
    l.type = PunctualLight::Type::directional;
  } else {
    error = where + ": unknown type '" + gl.type + "'";
    return false;
  }
  if (!gl.color.empty()) {
    if (gl.color.size() != 3) {
      error = where + ": color must have 3 numbers";
      return false;
    }
    for (int c = 0; c < 3; ++c) l.color[c] = float(gl.color[std::size_t(c)]);
  }
  l.intensity = float(gl.intensity);
  l.range = float(gl.range);
  if (!std::isfinite(l.intensity) || l.intensity < 0.0f || !std::isfinite(l.range) || l.range < 0.0f ||
      !std::isfinite(l.color.r + l.color.g + l.color.b) || l.color.r < 0.0f || l.color.g < 0.0f ||
      l.color.b < 0.0f) {
    error = where + ": color, intensity and range must be finite and >= 0";
    return false;
  }
  if (l.type == PunctualLight::Type::spot) {
    l.inner_cone = float(gl.spot.innerConeAngle);
    l.outer_cone = float(gl.spot.outerConeAngle);
    if (!(l.inner_cone >= 0.0f) || !(l.outer_cone > l.inner_cone) || !(l.outer_cone <= 1.5707964f)) {
      error = where + ": spot cone angles need 0 <= innerConeAngle < outerConeAngle <= pi/2";
      return false;
    }
  }
  if (l.type == PunctualLight::Type::directional && l.range > 0.0f) {
    warnings.push_back(where + ": range is ignored on a directional light");
    l.range = 0.0f;
  }
  return true;
}

}  // namespace

bool read_punctual_lights(const tinygltf::Model& model, const std::vector<glm::mat4>& world,
                          const std::vector<bool>& in_scene, Scene& out,
                          std::vector<std::string>& warnings, std::string& error) {
  // The light definitions first, checked once each.
  std::vector<PunctualLight> defs(model.lights.size());
  for (std::size_t i = 0; i < model.lights.size(); ++i)
    if (!read_light(model.lights[i], i, defs[i], warnings, error)) return false;
  for (std::size_t n = 0; n < model.nodes.size(); ++n) {
    auto it = model.nodes[n].extensions.find("KHR_lights_punctual");
    if (it == model.nodes[n].extensions.end()) continue;
    const std::string where = "node " + std::to_string(n);
    const tinygltf::Value& e = it->second;
    if (!e.IsObject() || !e.Has("light") || !e.Get("light").IsNumber()) {
      error = where + ": KHR_lights_punctual needs a light index";
      return false;
    }
    const double index = e.Get("light").GetNumberAsDouble();
    if (!(index >= 0.0) || index >= double(defs.size()) || index != std::floor(index)) {
      error = where + ": KHR_lights_punctual light " + std::to_string(index) + " does not exist (" +
              std::to_string(defs.size()) + " lights)";
      return false;
    }
    if (n >= in_scene.size() || !in_scene[n]) continue;
    PunctualLight l = defs[std::size_t(index)];
    l.node = int(n);
    l.position = glm::vec3(world[n] * glm::vec4(0, 0, 0, 1));
    const glm::vec3 dir = glm::vec3(world[n] * glm::vec4(0, 0, -1, 0));
    if (!(glm::length(dir) > 0.0f) || !std::isfinite(glm::length(dir))) {
      warnings.push_back(where + ": light '" + l.name + "' has a degenerate transform; skipped");
      continue;
    }
    l.direction = glm::normalize(dir);
    if (l.intensity <= 0.0f || (l.color.r <= 0.0f && l.color.g <= 0.0f && l.color.b <= 0.0f)) continue;
    // Each is a VPL of its own, on top of the frame's VPL count: bounded like a frame's VPLs.
    if (out.punctual_lights.size() >= kMaxPunctualLights) {
      error = where + ": more than " + std::to_string(kMaxPunctualLights) + " KHR_lights_punctual lights in the scene";
      return false;
    }
    out.punctual_lights.push_back(l);
  }
  return true;
}

}  // namespace arealight::gltf_detail
