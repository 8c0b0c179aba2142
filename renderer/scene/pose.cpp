#include "renderer/scene/pose.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <glm/gtc/matrix_transform.hpp>
#include <numeric>

#include "renderer/scene/camera_path.h"

namespace arealight {

namespace {

constexpr std::uint64_t kPosedBit = std::uint64_t(1) << 63;
constexpr std::uint64_t kShapeMask = 0x7fffffffu;

// Versions of posed copies: bit 63 set, the shape in bits 32-62, a count in bits 0-31; unique in
// the process, so a GPU or Embree copy never takes one pose (or the rest pose) for another.
std::uint64_t next_posed_version(std::uint64_t shape) {
  static std::atomic<std::uint64_t> next{1};
  return kPosedBit | ((shape & kShapeMask) << 32) | (next++ & 0xffffffffu);
}

// Shapes no scene's own version reaches (it counts edits from 1).
std::uint64_t next_unique_shape() {
  static std::atomic<std::uint64_t> next{std::uint64_t(1) << 30};
  return next++ & kShapeMask;
}

bool same(const glm::mat4& a, const glm::mat4& b) {
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r)
      if (a[c][r] != b[c][r]) return false;
  return true;
}

// Vertices [first, last] of `src` moved by `m` into `dst`: positions by m, normals by its inverse
// transpose (a collapsed transform keeps the rest normals), tangents by its linear part with the
// handedness flipped by a mirroring transform.
void transform_vertices(const std::vector<Vertex>& src, const glm::mat4& m, std::size_t first,
                        std::size_t last, std::vector<Vertex>& dst) {
  const glm::mat3 linear(m);
  const float det = glm::determinant(linear);
  const bool invertible = std::abs(det) > 1e-30f && std::isfinite(det);
  const glm::mat3 normal_matrix = invertible ? glm::transpose(glm::inverse(linear)) : glm::mat3(1.0f);
  const float handed = det < 0.0f ? -1.0f : 1.0f;
  for (std::size_t v = first; v <= last; ++v) {
    const Vertex& a = src[v];
    Vertex& b = dst[v];
    b.position = glm::vec3(m * glm::vec4(a.position, 1.0f));
    const glm::vec3 n = normal_matrix * a.normal;
    const float nl = glm::length(n);
    b.normal = nl > 0.0f && std::isfinite(nl) ? n / nl : a.normal;
    const glm::vec3 tg = linear * glm::vec3(a.tangent);
    const float tl = glm::length(tg);
    b.tangent = tl > 0.0f && std::isfinite(tl) ? glm::vec4(tg / tl, a.tangent.w * handed) : a.tangent;
  }
}

// Punctual lights follow their nodes, from the scene's rest placement each time (`lights` holds
// the rest placement on entry).
void move_punctual_lights(const std::vector<glm::mat4>& rest, const std::vector<glm::mat4>& now,
                          std::vector<PunctualLight>& lights) {
  for (PunctualLight& l : lights) {
    if (l.node < 0 || std::size_t(l.node) >= rest.size()) continue;
    const std::size_t n = std::size_t(l.node);
    if (same(rest[n], now[n])) continue;
    const glm::mat4 m = now[n] * glm::inverse(rest[n]);
    l.position = glm::vec3(m * glm::vec4(l.position, 1.0f));
    const glm::vec3 d = glm::mat3(m) * l.direction;
    if (glm::length(d) > 0.0f) l.direction = glm::normalize(d);
  }
}

// The nodes carrying a primitive or a punctual light, with their ancestors.
std::vector<bool> carrying_nodes(const Scene& scene) {
  std::vector<bool> out(scene.nodes.size(), false);
  auto mark = [&](int n) {
    for (std::size_t steps = 0;
         n >= 0 && std::size_t(n) < out.size() && !out[std::size_t(n)] && steps <= out.size();
         ++steps) {
      out[std::size_t(n)] = true;
      n = scene.nodes[std::size_t(n)].parent;
    }
  };
  for (const Primitive& p : scene.primitives) mark(p.node);
  for (const PunctualLight& l : scene.punctual_lights) mark(l.node);
  return out;
}

}  // namespace

std::uint64_t geometry_shape(std::uint64_t version) {
  return (version & kPosedBit) ? (version >> 32) & kShapeMask : version;
}

glm::mat4 local_matrix(const NodeTransform& n) {
  if (n.has_matrix) return n.matrix;
  return glm::translate(glm::mat4(1.0f), n.translation) * glm::mat4_cast(n.rotation) *
         glm::scale(glm::mat4(1.0f), n.scale);
}

glm::mat4 local_matrix(const Node& n) {
  return local_matrix(NodeTransform{n.translation, n.rotation, n.scale, n.has_matrix, n.matrix});
}

std::vector<glm::mat4> world_matrices(const Scene& scene, const std::vector<glm::mat4>& local) {
  const std::size_t n = std::min(scene.nodes.size(), local.size());
  std::vector<glm::mat4> world(n, glm::mat4(1.0f));
  // 0: not yet, 1: on the walk, 2: done. Parents first, without recursion.
  std::vector<char> state(n, 0);
  std::vector<std::size_t> walk;
  for (std::size_t i = 0; i < n; ++i) {
    if (state[i] == 2) continue;
    walk.clear();
    std::size_t j = i;
    for (;;) {
      state[j] = 1;
      walk.push_back(j);
      const int p = scene.nodes[j].parent;
      if (p < 0 || std::size_t(p) >= n || state[std::size_t(p)] != 0) break;
      j = std::size_t(p);
    }
    // walk runs child to ancestor: fill from the ancestor down.
    for (auto it = walk.rbegin(); it != walk.rend(); ++it) {
      const int p = scene.nodes[*it].parent;
      const bool parent_done = p >= 0 && std::size_t(p) < n && state[std::size_t(p)] == 2;
      world[*it] = parent_done ? world[std::size_t(p)] * local[*it] : local[*it];
      state[*it] = 2;
    }
  }
  return world;
}

std::vector<glm::mat4> rest_world_matrices(const Scene& scene) {
  std::vector<glm::mat4> local(scene.nodes.size());
  for (std::size_t i = 0; i < scene.nodes.size(); ++i) local[i] = local_matrix(scene.nodes[i]);
  return world_matrices(scene, local);
}

float animation_time(const Animation& animation, double t) {
  if (!(t > 0.0)) return 0.0f;
  const double d = animation.duration;
  if (!(d > 0.0) || t <= d) return float(t);
  return float(std::fmod(t, d));
}

std::vector<glm::mat4> posed_world_matrices(const Scene& scene, double t) {
  std::vector<Node> nodes = scene.nodes;
  for (const Animation& a : scene.animations) apply_animation(a, animation_time(a, t), nodes);
  std::vector<glm::mat4> local(nodes.size());
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    local[i] = nodes[i].placed ? local_matrix(*nodes[i].placed) : local_matrix(nodes[i]);
  }
  return world_matrices(scene, local);
}

bool animates_geometry(const Scene& scene) {
  if (scene.animations.empty()) return false;
  const std::vector<bool> carrying = carrying_nodes(scene);
  for (const Animation& a : scene.animations)
    for (const AnimationChannel& c : a.channels)
      if (c.node >= 0 && std::size_t(c.node) < carrying.size() && carrying[std::size_t(c.node)])
        return true;
  return false;
}

bool has_placed_nodes(const Scene& scene) {
  return std::any_of(scene.nodes.begin(), scene.nodes.end(),
                     [](const Node& n) { return n.placed.has_value(); });
}

void ScenePoser::clear() {
  posed_ = Scene{};
  copy_ = false;
  source_ = nullptr;
  first_vertex_.clear();
  last_vertex_.clear();
  applied_.clear();
  flipped_.clear();
}

void ScenePoser::rebuild(const Scene& scene) {
  posed_ = Scene{};
  posed_.vertices = scene.vertices;
  posed_.indices = scene.indices;
  posed_.textures = scene.textures;
  auto rest = std::make_shared<std::vector<glm::vec3>>(scene.vertices.size() + 1, glm::vec3(0.0f));
  for (std::size_t v = 0; v < scene.vertices.size(); ++v) (*rest)[v] = scene.vertices[v].position;
  posed_.rest_positions = std::move(rest);
  copy_ = true;
  source_ = &scene;
  source_version_ = scene.geometry_version;
  source_vertices_ = scene.vertices.size();
  source_indices_ = scene.indices.size();
  source_primitives_ = scene.primitives.size();
  shape_ = scene.geometry_version & kShapeMask;
  const std::size_t np = scene.primitives.size();
  first_vertex_.assign(np, 1);
  last_vertex_.assign(np, 0);
  applied_.assign(np, std::nullopt);
  flipped_.assign(np, false);
  for (std::size_t p = 0; p < np; ++p) {
    const Primitive& prim = scene.primitives[p];
    const std::size_t begin = std::min<std::size_t>(prim.first_index, scene.indices.size());
    const std::size_t end = std::min(scene.indices.size(), begin + prim.index_count);
    if (begin >= end) continue;
    const auto [lo, hi] = std::minmax_element(scene.indices.begin() + std::ptrdiff_t(begin),
                                              scene.indices.begin() + std::ptrdiff_t(end));
    if (*hi >= scene.vertices.size()) continue;
    first_vertex_[p] = *lo;
    last_vertex_[p] = *hi;
  }
  // Ranges shared by primitives of different nodes cannot move apart: those stay at rest.
  std::vector<std::size_t> order(np);
  std::iota(order.begin(), order.end(), std::size_t(0));
  std::sort(order.begin(), order.end(),
            [&](std::size_t a, std::size_t b) { return first_vertex_[a] < first_vertex_[b]; });
  std::vector<bool> shared(np, false);
  std::size_t open = np;  // the primitive reaching furthest so far
  for (std::size_t p : order) {
    if (last_vertex_[p] < first_vertex_[p]) continue;
    if (open < np && first_vertex_[p] <= last_vertex_[open]) {
      if (scene.primitives[p].node != scene.primitives[open].node) shared[p] = shared[open] = true;
      if (last_vertex_[p] > last_vertex_[open]) open = p;
    } else {
      open = p;
    }
  }
  for (std::size_t p = 0; p < np; ++p) {
    if (shared[p]) {
      first_vertex_[p] = 1;
      last_vertex_[p] = 0;
    }
  }
}

void ScenePoser::sync_small(const Scene& scene) {
  posed_.name = scene.name;
  posed_.primitives = scene.primitives;
  posed_.materials = scene.materials;
  posed_.cameras = scene.cameras;
  posed_.nodes = scene.nodes;
  posed_.punctual_lights = scene.punctual_lights;
  // Textures: only those replaced since (a light video's frame, a new light texture).
  posed_.textures.resize(scene.textures.size());
  for (std::size_t i = 0; i < scene.textures.size(); ++i) {
    const Texture& src = scene.textures[i];
    Texture& dst = posed_.textures[i];
    if (dst.version != src.version || dst.image.width != src.image.width ||
        dst.image.height != src.image.height || dst.name != src.name) {
      dst = src;
    }
  }
}

const Scene& ScenePoser::pose(const Scene& scene, double t) {
  if (scene.animations.empty() && !has_placed_nodes(scene)) return scene;
  const std::vector<glm::mat4> rest = rest_world_matrices(scene);
  const std::vector<glm::mat4> now = posed_world_matrices(scene, t);
  auto moved = [&](int node) {
    return node >= 0 && std::size_t(node) < rest.size() &&
           !same(rest[std::size_t(node)], now[std::size_t(node)]);
  };
  bool any = false;
  for (const Primitive& p : scene.primitives) any = any || moved(p.node);
  for (const PunctualLight& l : scene.punctual_lights) any = any || moved(l.node);
  if (!any) return scene;

  bool fresh = false;
  if (!copy_ || source_ != &scene || source_version_ != scene.geometry_version ||
      source_vertices_ != scene.vertices.size() || source_indices_ != scene.indices.size() ||
      source_primitives_ != scene.primitives.size()) {
    rebuild(scene);
    fresh = true;
  }
  sync_small(scene);

  // A fresh copy has no lights or bounds yet: it is finalized below even if only punctual lights
  // moved.
  bool changed = fresh;
  for (std::size_t p = 0; p < scene.primitives.size(); ++p) {
    const Primitive& prim = scene.primitives[p];
    if (last_vertex_[p] < first_vertex_[p]) continue;
    std::optional<glm::mat4> delta;
    if (moved(prim.node)) {
      const std::size_t n = std::size_t(prim.node);
      delta = now[n] * glm::inverse(rest[n]);
    }
    if (delta.has_value() == applied_[p].has_value() && (!delta || same(*delta, *applied_[p]))) {
      continue;
    }
    changed = true;
    const std::size_t first = first_vertex_[p], last = last_vertex_[p];
    if (!delta) {
      std::copy(scene.vertices.begin() + std::ptrdiff_t(first),
                scene.vertices.begin() + std::ptrdiff_t(last + 1),
                posed_.vertices.begin() + std::ptrdiff_t(first));
    } else {
      transform_vertices(scene.vertices, *delta, first, last, posed_.vertices);
    }
    // A mirroring transform turns counter-clockwise into clockwise: swap to keep front faces.
    const bool flip = delta && glm::determinant(glm::mat3(*delta)) < 0.0f;
    if (flip != flipped_[p]) {
      const std::size_t begin = prim.first_index;
      const std::size_t end = std::min(posed_.indices.size(), begin + prim.index_count);
      for (std::size_t i = begin; i + 2 < end; i += 3)
        std::swap(posed_.indices[i + 1], posed_.indices[i + 2]);
      flipped_[p] = flip;
      shape_ = next_unique_shape();  // the triangles changed: not only the vertices
    }
    applied_[p] = delta;
  }
  move_punctual_lights(rest, now, posed_.punctual_lights);
  if (changed) {
    posed_.geometry_version = next_posed_version(shape_);
    posed_.motions.resize(scene.primitives.size());
    for (std::size_t p = 0; p < scene.primitives.size(); ++p)
      posed_.motions[p] = applied_[p].value_or(glm::mat4(1.0f));
    // Bounds and the lights' areas (a scaled emitter's area scales) follow the posed vertices.
    posed_.finalize();
  }
  return posed_;
}

}  // namespace arealight
