// Nodes and cameras: transforms and the hierarchy checked, world matrices, the scene shown,
// and its nodes flattened in node order (their cameras here, their meshes in gltf_primitives.cpp).
#include "renderer/scene/gltf_importer.h"

#include <algorithm>
#include <glm/gtc/type_ptr.hpp>

#include "renderer/scene/pose.h"

namespace arealight::gltf_detail {

namespace {

bool finite_matrix(const glm::mat4& m) {
  for (int c = 0; c < 4; ++c) {
    for (int r = 0; r < 4; ++r) {
      if (!std::isfinite(m[c][r])) return false;
    }
  }
  return true;
}

}  // namespace

bool Importer::build_nodes() {
  const std::size_t n = m_.nodes.size();
  scene_.nodes.assign(n, Node{});
  for (std::size_t i = 0; i < n; ++i) {
    if (!read_node(i)) return false;
  }
  if (!compute_world_matrices() || !mark_scene_nodes()) return false;
  // In node order, so that primitive and camera order do not depend on traversal details.
  for (std::size_t i = 0; i < n; ++i) {
    if (!in_scene_[i]) continue;
    if (!flatten_node(int(i), world_[i])) return false;
  }
  return true;
}

bool Importer::read_node(std::size_t i) {
  const std::size_t n = m_.nodes.size();
  const tinygltf::Node& gn = m_.nodes[i];
  Node& node = scene_.nodes[i];
  const std::string where = "node " + std::to_string(i);
  node.name = gn.name.empty() ? "node" + std::to_string(i) : gn.name;
  if (!gn.matrix.empty()) {
    if (gn.matrix.size() != 16) return fail(where + ": matrix must have 16 numbers");
    float v[16];
    for (int k = 0; k < 16; ++k) v[k] = float(gn.matrix[std::size_t(k)]);
    node.has_matrix = true;
    node.matrix = glm::make_mat4(v);  // both column-major
  }
  if (!gn.translation.empty()) {
    if (gn.translation.size() != 3) return fail(where + ": translation must have 3 numbers");
    node.translation = glm::vec3(gn.translation[0], gn.translation[1], gn.translation[2]);
  }
  if (!gn.scale.empty()) {
    if (gn.scale.size() != 3) return fail(where + ": scale must have 3 numbers");
    node.scale = glm::vec3(gn.scale[0], gn.scale[1], gn.scale[2]);
  }
  if (!gn.rotation.empty()) {
    if (gn.rotation.size() != 4) return fail(where + ": rotation must have 4 numbers");
    // glTF stores (x, y, z, w); glm's constructor takes w first.
    glm::quat q(float(gn.rotation[3]), float(gn.rotation[0]), float(gn.rotation[1]),
                float(gn.rotation[2]));
    const float len = glm::length(q);
    if (!(len > 0.0f) || !std::isfinite(len))
      return fail(where + ": rotation is not a unit quaternion");
    node.rotation = q / len;
  }
  if (gn.mesh >= 0 && std::size_t(gn.mesh) >= m_.meshes.size()) {
    return fail(where + ": mesh " + std::to_string(gn.mesh) + " does not exist (" +
                std::to_string(m_.meshes.size()) + " meshes)");
  }
  if (gn.camera >= 0 && std::size_t(gn.camera) >= m_.cameras.size()) {
    return fail(where + ": camera " + std::to_string(gn.camera) + " does not exist (" +
                std::to_string(m_.cameras.size()) + " cameras)");
  }
  if (gn.skin >= 0) warn(where + ": skin ignored (drawn in its bind pose)");
  for (int c : gn.children) {
    if (c < 0 || std::size_t(c) >= n) {
      return fail(where + ": child " + std::to_string(c) + " does not exist (" +
                  std::to_string(n) + " nodes)");
    }
    if (std::size_t(c) == i) return fail(where + ": is its own child");
    if (scene_.nodes[std::size_t(c)].parent >= 0) {
      return fail("node " + std::to_string(c) + ": has more than one parent");
    }
    scene_.nodes[std::size_t(c)].parent = int(i);
  }
  return true;
}

// World matrices top-down from the roots; a node never reached sits on a parent cycle.
bool Importer::compute_world_matrices() {
  const std::size_t n = m_.nodes.size();
  world_.assign(n, glm::mat4(1.0f));
  std::vector<bool> done(n, false);
  std::vector<int> stack;
  for (std::size_t i = 0; i < n; ++i) {
    if (scene_.nodes[i].parent < 0) stack.push_back(int(i));
  }
  while (!stack.empty()) {
    const int i = stack.back();
    stack.pop_back();
    const Node& node = scene_.nodes[std::size_t(i)];
    world_[std::size_t(i)] =
        (node.parent >= 0 ? world_[std::size_t(node.parent)] : glm::mat4(1.0f)) *
        local_matrix(node);
    if (!finite_matrix(world_[std::size_t(i)])) {
      return fail("node " + std::to_string(i) + ": transform is not finite");
    }
    done[std::size_t(i)] = true;
    for (int c : m_.nodes[std::size_t(i)].children) stack.push_back(c);
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (!done[i]) return fail("node " + std::to_string(i) + ": the node hierarchy has a cycle");
  }
  return true;
}

// The scene to show: the default one, else the first, else every root node.
bool Importer::mark_scene_nodes() {
  const std::size_t n = m_.nodes.size();
  std::vector<int> roots;
  if (!m_.scenes.empty()) {
    int s = m_.defaultScene;
    if (s >= 0 && std::size_t(s) >= m_.scenes.size()) {
      return fail("scene " + std::to_string(s) + " does not exist (" +
                  std::to_string(m_.scenes.size()) + " scenes)");
    }
    if (s < 0) s = 0;
    for (int r : m_.scenes[std::size_t(s)].nodes) {
      if (r < 0 || std::size_t(r) >= n) {
        return fail("scene " + std::to_string(s) + ": node " + std::to_string(r) +
                    " does not exist (" + std::to_string(n) + " nodes)");
      }
      roots.push_back(r);
    }
  } else {
    for (std::size_t i = 0; i < n; ++i) {
      if (scene_.nodes[i].parent < 0) roots.push_back(int(i));
    }
  }
  in_scene_.assign(n, false);
  std::vector<int> stack = roots;
  while (!stack.empty()) {
    const int i = stack.back();
    stack.pop_back();
    if (in_scene_[std::size_t(i)]) continue;  // a scene listing a node and its ancestor
    in_scene_[std::size_t(i)] = true;
    for (int c : m_.nodes[std::size_t(i)].children) stack.push_back(c);
  }
  return true;
}

bool Importer::build_camera(int node, const glm::mat4& world) {
  const tinygltf::Node& gn = m_.nodes[std::size_t(node)];
  const tinygltf::Camera& gc = m_.cameras[std::size_t(gn.camera)];
  const std::string where = "camera " + std::to_string(gn.camera);
  if (gc.type != "perspective") {
    warn(where + ": " + (gc.type.empty() ? std::string("untyped") : gc.type) +
         " camera skipped (only perspective cameras are supported)");
    return true;
  }
  Camera cam;
  cam.name = gc.name.empty() ? scene_.nodes[std::size_t(node)].name : gc.name;
  cam.node = node;
  const double yfov = gc.perspective.yfov;
  if (yfov > 0.0 && yfov < 3.1) {
    cam.yfov_deg = float(yfov * 180.0 / 3.14159265358979323846);
  } else {
    warn(where + ": yfov " + std::to_string(yfov) + " out of range; using 45 degrees");
  }
  if (gc.perspective.znear > 0.0) cam.znear = float(gc.perspective.znear);
  if (gc.perspective.zfar > gc.perspective.znear) {
    cam.zfar = float(gc.perspective.zfar);
  } else {
    cam.zfar = std::max(cam.zfar, cam.znear * 1e4f);  // glTF: no zfar means infinite
  }
  cam.eye = glm::vec3(world * glm::vec4(0, 0, 0, 1));
  const glm::vec3 fwd = glm::vec3(world * glm::vec4(0, 0, -1, 0));
  const glm::vec3 up = glm::vec3(world * glm::vec4(0, 1, 0, 0));
  if (!(glm::length(fwd) > 0.0f) || !(glm::length(up) > 0.0f)) {
    warn(where + ": node " + std::to_string(node) + " has a degenerate transform; skipped");
    return true;
  }
  cam.target = cam.eye + glm::normalize(fwd);
  cam.up = glm::normalize(up);
  scene_.nodes[std::size_t(node)].camera = int(scene_.cameras.size());
  scene_.cameras.push_back(cam);
  return true;
}

bool Importer::flatten_node(int node, const glm::mat4& world) {
  const tinygltf::Node& gn = m_.nodes[std::size_t(node)];
  if (gn.camera >= 0 && !build_camera(node, world)) return false;
  if (gn.mesh < 0) return true;
  const tinygltf::Mesh& mesh = m_.meshes[std::size_t(gn.mesh)];
  for (std::size_t p = 0; p < mesh.primitives.size(); ++p) {
    if (!flatten_primitive(gn.mesh, int(p), node, world)) return false;
  }
  return true;
}

}  // namespace arealight::gltf_detail
