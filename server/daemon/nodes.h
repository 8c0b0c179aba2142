// A scene's nodes on the wire: their transforms (GET .../nodes) and a client placing one
// (PATCH .../nodes/{node}), which moves the primitives and lights it carries from the next frame.
#pragma once

#include <cstddef>
#include <optional>
#include <string>

#include "renderer/scene/scene.h"
#include "server/daemon/api.h"
#include "server/daemon/scene_store.h"

namespace arealight::daemon {

// The placement a PATCH body asks for on node `index`: translation, rotation and scale (those not
// given keep the node's current ones) or a matrix; nullopt for {"reset": true} (back to the
// file's transform). Throws ApiError 400 naming the field.
std::optional<NodeTransform> parse_node_placement(const json& body, const Scene& scene,
                                                  std::size_t index);

// A placement as --store keeps it: {"node": index, ...} with the whole transform (or "reset"), so
// that only a node's last one need be replayed.
json stored_placement(std::size_t index, const std::optional<NodeTransform>& placed);
// Replays a stored placement on `e` (SceneEntry::place_node, within `budget`). Throws
// StoreError failed when it does not fit the scene.
void replay_placement(SceneEntry& e, const json& stored, std::size_t budget);

// One node's JSON: its transform now (placed, else the file's), whether it is placed or animated,
// the primitives it carries and its world matrix (placements applied, animations not).
json node_json(const Scene& scene, std::size_t index);
// Every node's, as GET .../nodes answers.
json nodes_json(const Scene& scene);

}  // namespace arealight::daemon
