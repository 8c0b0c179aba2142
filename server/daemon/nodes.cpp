// Node routes: the node hierarchy with its transforms, and placing a node (PATCH), which bumps the
// scene's version like any edit (live sessions render again) and is kept by --store.
#include "server/daemon/nodes.h"

#include <httplib.h>

#include <algorithm>
#include <cctype>
#include <cmath>

#include "renderer/scene/pose.h"
#include "server/daemon/daemon.h"

namespace arealight::daemon {

namespace {

// Transform values beyond this are refused: a scene a million units across is already unusual,
// and posed vertices must stay finite in float.
constexpr double kMaxTransformValue = 1e6;

json quat_json(const glm::quat& q) { return json::array({q.x, q.y, q.z, q.w}); }

json matrix_json(const glm::mat4& m) {
  json out = json::array();
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) out.push_back(m[c][r]);
  return out;
}

NodeTransform file_transform(const Node& n) {
  return {n.translation, n.rotation, n.scale, n.has_matrix, n.matrix};
}

void check_bounded(const glm::vec3& v, const std::string& field) {
  for (int k = 0; k < 3; ++k) {
    if (!(std::abs(v[k]) <= kMaxTransformValue))
      bad_request(field, field + " values must be finite and within [-1e6, 1e6]");
  }
}

std::vector<int> primitive_counts(const Scene& s) {
  std::vector<int> out(s.nodes.size(), 0);
  for (const Primitive& p : s.primitives)
    if (p.node >= 0 && std::size_t(p.node) < out.size()) ++out[std::size_t(p.node)];
  return out;
}

std::vector<bool> animated_nodes(const Scene& s) {
  std::vector<bool> out(s.nodes.size(), false);
  for (const Animation& a : s.animations)
    for (const AnimationChannel& c : a.channels)
      if (c.node >= 0 && std::size_t(c.node) < out.size()) out[std::size_t(c.node)] = true;
  return out;
}

std::vector<glm::mat4> placed_world(const Scene& s) {
  std::vector<glm::mat4> local(s.nodes.size());
  for (std::size_t i = 0; i < s.nodes.size(); ++i) {
    const Node& n = s.nodes[i];
    local[i] = n.placed ? local_matrix(*n.placed) : local_matrix(n);
  }
  return world_matrices(s, local);
}

json one_node(const Scene& s, std::size_t i, const std::vector<int>& prims,
              const std::vector<bool>& animated, const std::vector<glm::mat4>& world) {
  const Node& n = s.nodes[i];
  const NodeTransform t = n.placed ? *n.placed : file_transform(n);
  json j = {{"index", i},
            {"name", n.name},
            {"parent", n.parent >= 0 ? json(n.parent) : json(nullptr)},
            {"primitives", prims[i]},
            {"animated", bool(animated[i])},
            {"placed", n.placed.has_value()},
            {"camera", n.camera >= 0 && std::size_t(n.camera) < s.cameras.size()
                           ? json(s.cameras[std::size_t(n.camera)].name)
                           : json(nullptr)},
            {"translation", nullptr},
            {"rotation", nullptr},
            {"scale", nullptr},
            {"matrix", nullptr},
            {"world", matrix_json(world[i])}};
  if (t.has_matrix) {
    j["matrix"] = matrix_json(t.matrix);
  } else {
    j["translation"] = to_json(t.translation);
    j["rotation"] = quat_json(t.rotation);
    j["scale"] = to_json(t.scale);
  }
  return j;
}

std::optional<std::string> if_match_header(const httplib::Request& req) {
  if (!req.has_header("If-Match")) return std::nullopt;
  return req.get_header_value("If-Match");
}

}  // namespace

std::optional<NodeTransform> parse_node_placement(const json& body, const Scene& scene,
                                                  std::size_t index) {
  reject_unknown(body, {"translation", "rotation", "scale", "matrix", "reset"});
  const bool trs =
      body.contains("translation") || body.contains("rotation") || body.contains("scale");
  if (body.contains("reset")) {
    const json& r = body.at("reset");
    if (!r.is_boolean() || !r.get<bool>()) bad_request("reset", "reset must be true when given");
    if (trs || body.contains("matrix"))
      bad_request("reset", "reset goes alone: it puts the node back to the file's transform");
    return std::nullopt;
  }
  if (body.contains("matrix") && trs) {
    bad_request("matrix", "matrix excludes translation, rotation and scale");
  }
  const Node& node = scene.nodes[index];
  NodeTransform t = node.placed ? *node.placed : file_transform(node);
  if (body.contains("matrix")) {
    const json& m = body.at("matrix");
    if (!m.is_array() || m.size() != 16)
      bad_request("matrix", "matrix must be an array of 16 numbers (column-major, as in glTF)");
    glm::mat4 out(1.0f);
    for (std::size_t k = 0; k < 16; ++k) {
      const std::string field = "matrix[" + std::to_string(k) + "]";
      if (!m[k].is_number()) bad_request(field, field + " must be a number");
      const double v = m[k].get<double>();
      if (!(std::abs(v) <= kMaxTransformValue))
        bad_request(field, field + " must be finite and within [-1e6, 1e6]");
      out[int(k / 4)][int(k % 4)] = float(v);
    }
    if (out[0][3] != 0.0f || out[1][3] != 0.0f || out[2][3] != 0.0f || out[3][3] != 1.0f) {
      bad_request("matrix", "matrix must be affine: elements 3, 7, 11 and 15 must be 0, 0, 0, 1");
    }
    t = NodeTransform{};
    t.has_matrix = true;
    t.matrix = out;
    return t;
  }
  if (!trs) bad_request("body", "give translation, rotation and/or scale, or matrix, or reset");
  // A node the file gave by matrix: the fields not given start from the identity.
  if (t.has_matrix) t = NodeTransform{};
  if (auto v = opt_vec3(body, "translation", "translation")) {
    check_bounded(*v, "translation");
    t.translation = *v;
  }
  if (auto q = opt_quat(body, "rotation", "rotation")) t.rotation = *q;
  if (auto v = opt_vec3(body, "scale", "scale")) {
    check_bounded(*v, "scale");
    t.scale = *v;
  }
  return t;
}

json stored_placement(std::size_t index, const std::optional<NodeTransform>& placed) {
  json j = {{"node", index}};
  if (!placed) {
    j["reset"] = true;
  } else if (placed->has_matrix) {
    j["matrix"] = matrix_json(placed->matrix);
  } else {
    j["translation"] = to_json(placed->translation);
    j["rotation"] = quat_json(placed->rotation);
    j["scale"] = to_json(placed->scale);
  }
  return j;
}

void replay_placement(SceneEntry& e, const json& stored, std::size_t budget) {
  const auto index = opt_integer(stored, "node", "node");
  const std::size_t nodes = e.read([](const SceneEntry& x) { return x.scene->nodes.size(); });
  if (!index || *index < 0 || std::size_t(*index) >= nodes)
    throw StoreError(StoreError::Kind::failed, "a stored node placement names a missing node");
  json body = stored;
  body.erase("node");
  e.place_node(
      std::to_string(*index),
      [&](const Scene& scene, std::size_t node) { return parse_node_placement(body, scene, node); },
      budget, nullptr);
}

json node_json(const Scene& scene, std::size_t index) {
  return one_node(scene, index, primitive_counts(scene), animated_nodes(scene),
                  placed_world(scene));
}

json nodes_json(const Scene& scene) {
  const std::vector<int> prims = primitive_counts(scene);
  const std::vector<bool> animated = animated_nodes(scene);
  const std::vector<glm::mat4> world = placed_world(scene);
  json list = json::array();
  for (std::size_t i = 0; i < scene.nodes.size(); ++i)
    list.push_back(one_node(scene, i, prims, animated, world));
  return list;
}

void Daemon::list_nodes(const httplib::Request&, httplib::Response& res, const PathParams& p) {
  auto e = store_.get(p.at("id"));
  const json list = e->read([](const SceneEntry& x) { return nodes_json(*x.scene); });
  send_json(res, {{"nodes", list}});
}

void Daemon::patch_node(const httplib::Request& req, httplib::Response& res, const PathParams& p) {
  auto e = store_.get(p.at("id"));
  const std::optional<std::string> match = if_match_header(req);
  if (match && !if_match_holds(*match, store_.etag(*e))) throw stale_version(store_.etag(*e));
  const json body = parse_json_body(req);
  json out;
  e->place_node(
      p.at("node"),
      [&](const Scene& scene, std::size_t index) {
        return parse_node_placement(body, scene, index);
      },
      store_.budget(),
      [&](const SceneEntry& x, std::size_t index) {
        StoredOp op{"node", -1, "", "", ""};
        op.node = int(index);
        persist_op(e, op, stored_placement(index, x.scene->nodes[index].placed).dump(), match);
        out = node_json(*x.scene, index);
      });
  store_.enforce_budget(e->id);
  std::string tag(1, '"');  // built by appends: GCC 12 misreads "\"" + string as overlapping
  tag += store_.etag(*e);
  tag += '"';
  res.set_header("ETag", tag);
  send_json(res, out);
}

}  // namespace arealight::daemon
