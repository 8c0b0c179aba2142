// libFuzzer: every JSON request body reader — render and session bodies (parse_frame_request,
// with and without `format`), camera paths (parse_path), added lights (parse_light), node
// placements (parse_node_placement, then posed) — on the demo scene, as the daemon runs them. ApiError and json exceptions are the expected answers (400); anything else is a bug.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include "renderer/scene/demo.h"
#include "renderer/scene/pose.h"
#include "server/daemon/api.h"
#include "server/daemon/frame_request.h"
#include "server/daemon/nodes.h"

using namespace arealight::daemon;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const arealight::Scene scene = arealight::make_demo_scene();
  static const Options options;
  const std::string body(reinterpret_cast<const char*>(data), size);
  json j;
  try {
    j = parse_json_object(body);
  } catch (const ApiError&) {
    return 0;
  }
  try {
    arealight::ImageFormat format = arealight::ImageFormat::png;
    const FrameRequest r = parse_frame_request(j, FrameRequest{}, options, &format);
    resolve_request_camera(scene, r.camera, float(r.settings.width) / float(r.settings.height));
  } catch (const ApiError&) {
  } catch (const json::exception&) {
  }
  try {
    FrameRequest base;
    base.settings.width = base.settings.height = 256;
    parse_frame_request(j, base, options, nullptr);
  } catch (const ApiError&) {
  } catch (const json::exception&) {
  }
  try {
    parse_path(j, scene);
  } catch (const ApiError&) {
  } catch (const json::exception&) {
  }
  try {
    parse_light(j);
  } catch (const ApiError&) {
  } catch (const json::exception&) {
  }
  try {
    // A placement the parser accepts poses to finite vertices.
    arealight::Scene placed = scene;
    placed.nodes[0].placed = parse_node_placement(j, placed, 0);
    arealight::ScenePoser poser;
    for (const arealight::Vertex& v : poser.pose(placed, 1.0).vertices) {
      if (!std::isfinite(v.position.x + v.position.y + v.position.z)) __builtin_trap();
    }
  } catch (const ApiError&) {
  } catch (const json::exception&) {
  }
  return 0;
}
