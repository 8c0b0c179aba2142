// Reading frame requests (render bodies, session bodies, stream query strings) into the
// renderer's types, with the daemon's limits applied and errors naming the field.
#pragma once

#include <optional>
#include <string>

#include "renderer/image/image.h"
#include "renderer/pipeline.h"
#include "server/daemon/api.h"
#include "server/daemon/options.h"
#include "server/daemon/scene_store.h"

namespace httplib {
struct Request;
}

namespace arealight::daemon {

// Applies the fields present in `body` on top of `base` (so a session's camera update keeps the
// rest). Known keys: camera, eye, target, up, fov, width, height, settings, view, time, plus
// `format` when `format` is non-null. Validates the result (settings.h) and the daemon's limits.
FrameRequest parse_frame_request(const json& body, const FrameRequest& base, const Options& limits,
                                 ImageFormat* format);
// The same from query parameters (streams): size=WxH, the settings' own names, view, camera.
FrameRequest parse_frame_query(const httplib::Request& req, const FrameRequest& base,
                               const Options& limits);
void check_frame_limits(const RenderSettings& s, const Options& limits);
// width x height x VPLs x march samples (1 without visibility): what --max-frame-cost bounds.
double frame_cost(const RenderSettings& s, int vpls);
// The limits again with the scene's light count (each light takes at least one VPL).
void check_scene_vpls(const RenderSettings& s, const Scene& scene, const Options& limits);

// resolve_camera (renderer/scene/camera_spec.h) with its errors as a 400 naming the field
// ("camera" for an unknown name, "target" for eye equal to target).
Camera resolve_request_camera(const Scene& scene, const CameraSpec& spec, float aspect);
// The same for a frame request on `e`'s scene, at the request's aspect.
Camera request_camera(const SceneEntry& e, const FrameRequest& r);

json camera_json(const Camera& c);
json settings_json(const RenderSettings& s);
// proto/schemas/settings.json as the settings table (renderer/settings.h) says it must be.
nlohmann::ordered_json settings_schema();  // in the table's order
json timings_json(const Frame& f);
// "gbuffer;dur=1.8, gather;dur=12.0, ..." for every pipeline stage, then extra daemon entries.
std::string server_timing(const Frame& f, double queue_ms, double encode_ms);

// Keyframes or an animation name; throws 400 naming the field.
PathEntry parse_path(const json& body, const Scene& scene);

// A POST .../lights body as a LightRequest (scene_store.h). Throws 400 naming the field.
LightRequest parse_light(const json& body);

// A light texture image (PNG, JPEG, EXR) within the daemon's decode limits; 400 naming `field`.
// EXR stays float (linear radiance, its HDR range kept); 8-bit images are sRGB.
Image decode_light_texture(const std::uint8_t* data, std::size_t size, const std::string& field);

std::string base64_encode(const std::uint8_t* data, std::size_t n);
bool base64_decode(const std::string& in, std::string& out);

}  // namespace arealight::daemon
