#include "server/daemon/frame_request.h"

#include <httplib.h>

#include <charconv>
#include <cmath>
#include <cstdio>

#include "renderer/frame_bytes.h"

namespace arealight::daemon {

namespace {

std::string join_names(const std::vector<std::string>& names) {
  std::string out;
  for (const std::string& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

int int_field(const json& obj, const char* key, const std::string& path, int current) {
  auto v = opt_integer(obj, key, path);
  if (!v) return current;
  if (*v < -1000000000LL || *v > 1000000000LL) bad_request(path, path + " is out of range");
  return int(*v);
}

// Every key of the settings object by the table (renderer/settings.h); ranges are validate()'s.
void parse_settings(const json& s, RenderSettings& out) {
  if (!s.is_object()) bad_request("settings", "settings must be an object");
  std::vector<const char*> names;
  for (const SettingInfo& i : setting_table()) names.push_back(i.name.c_str());
  reject_unknown(s, names, "settings");
  for (const SettingInfo& i : setting_table()) {
    const std::string path = "settings." + i.name;
    switch (i.type) {
      case SettingInfo::Type::integer:
        if (s.contains(i.name)) i.set_number(out, int_field(s, i.name.c_str(), path, 0));
        break;
      case SettingInfo::Type::number:
        if (auto v = opt_number(s, i.name.c_str(), path)) i.set_number(out, *v);
        break;
      case SettingInfo::Type::choice:
        if (auto v = opt_string(s, i.name.c_str(), path)) {
          if (!i.set_choice(out, *v)) bad_request(path, path + " must be " + i.allowed());
        }
        break;
    }
  }
}

void parse_camera_fields(const json& obj, CameraSpec& spec, const std::string& prefix) {
  const std::string p = prefix.empty() ? "" : prefix + ".";
  if (auto v = opt_vec3(obj, "eye", p + "eye")) spec.eye = v;
  if (auto v = opt_vec3(obj, "target", p + "target")) spec.target = v;
  if (auto v = opt_vec3(obj, "up", p + "up")) {
    if (glm::length(*v) < 1e-6f) bad_request(p + "up", p + "up must be a non-zero vector");
    spec.up = v;
  }
  if (auto v = opt_number(obj, "fov", p + "fov")) {
    if (!(*v > 0.0 && *v < 180.0)) bad_request(p + "fov", p + "fov must be in (0, 180) degrees");
    spec.fov = float(*v);
  }
}

// The setting to name when a frame needs more working memory than allowed: the one whose default
// (or smallest) value would make it fit, on the same backend; else the frame's size.
std::string frame_memory_field(const RenderSettings& s, bool software_gl, std::size_t limit) {
  RenderSettings t = s;
  t.backend = resolve_backend(s, software_gl);
  auto fits = [&](const RenderSettings& x) { return frame_bytes(x, software_gl) <= limit; };
  if (s.temporal) {
    t.temporal = false;
    if (fits(t)) return "settings.temporal";
    t.temporal = s.temporal;
  }
  if (s.samples > 1) {
    t.samples = 1;
    if (fits(t)) return "settings.samples";
    t.samples = s.samples;
  }
  if (s.view != View::final) {
    t.view = View::final;
    if (fits(t)) return "settings.view";
    t.view = s.view;
  }
  if (s.visibility == Visibility::voxel && s.voxel_res > limits::kMinVoxelRes) {
    t.voxel_res = limits::kMinVoxelRes;
    if (fits(t)) return "settings.voxel_res";
  }
  return "width";
}

std::string field_path(const std::string& f) {
  if (f.empty() || f == "width" || f == "height" || f == "view") return f;
  return "settings." + f;
}

}  // namespace

void check_frame_limits(const RenderSettings& s, const Options& limits) {
  std::string field, message;
  if (!validate(s, field, message)) bad_request(field_path(field), message);
  if (s.width <= 0 || s.height <= 0) bad_request("width", "width and height must be positive");
  if ((long long)s.width * (long long)s.height > limits.max_pixels) {
    bad_request("width", "width x height = " + std::to_string((long long)s.width * s.height) +
                             " exceeds this daemon's --max-pixels " +
                             std::to_string(limits.max_pixels));
  }
  if (s.vpls > limits.max_vpls) {
    bad_request("settings.vpls",
                "vpls exceeds this daemon's --max-vpls " + std::to_string(limits.max_vpls));
  }
  const double cost = frame_cost(s, s.vpls);
  if (cost > double(limits.max_frame_cost)) {
    char msg[256];
    std::snprintf(msg, sizeof msg,
                  "the frame's cost, width x height x vpls x march work x samples = %.4g, exceeds this "
                  "daemon's --max-frame-cost %lld",
                  cost, limits.max_frame_cost);
    bad_request("settings.vpls", msg);
  }
  const std::size_t memory_limit = limits.frame_memory_mb << 20;
  const std::size_t memory = frame_bytes(s, limits.software_gl);
  if (memory > memory_limit) {
    const Backend backend = resolve_backend(s, limits.software_gl);
    bad_request(frame_memory_field(s, limits.software_gl, memory_limit),
                "the frame needs " + std::to_string(memory) + " bytes of working memory on the " +
                    to_string(backend) + " backend (" + std::to_string(s.width) + " x " +
                    std::to_string(s.height) + ", voxel_res " + std::to_string(s.voxel_res) +
                    ", samples " + std::to_string(s.samples) + (s.temporal ? ", temporal" : "") +
                    "), more than this daemon's --frame-memory-mb " +
                    std::to_string(limits.frame_memory_mb) + " (" + std::to_string(memory_limit) +
                    " bytes)");
  }
}

double frame_cost(const RenderSettings& s, int vpls) {
  // A march's work: the jittered points, or for the voxel walk about voxel_res / 8 steps (the
  // occupancy pyramid skips empty space). Each anti-aliasing sample is another frame.
  double march = 1.0;
  if (s.visibility != Visibility::none) {
    march = s.march == March::jitter ? double(std::max(1, s.march_samples)) : std::max(1.0, s.voxel_res / 8.0);
  }
  return double(s.width) * double(s.height) * double(std::max(1, vpls)) * march * double(std::max(1, s.samples));
}

void check_scene_vpls(const RenderSettings& s, const Scene& scene, const Options& limits) {
  // Every light with power gets a VPL whatever `vpls` asks (area and punctual alike): the light
  // count is a floor.
  const std::size_t lights = scene.lights.size() + scene.punctual_lights.size();
  const long long vpls = std::max<long long>(s.vpls, (long long)lights);
  if (vpls > limits.max_vpls) {
    bad_request("settings.vpls", "the scene's " + std::to_string(lights) +
                                     " lights need a VPL each, more than this daemon's --max-vpls " +
                                     std::to_string(limits.max_vpls));
  }
  if (frame_cost(s, int(vpls)) > double(limits.max_frame_cost)) {
    bad_request("settings.vpls", "the frame's cost with the scene's " + std::to_string(lights) +
                                     " lights exceeds this daemon's --max-frame-cost " +
                                     std::to_string(limits.max_frame_cost));
  }
}

FrameRequest parse_frame_request(const json& body, const FrameRequest& base, const Options& limits,
                                 ImageFormat* format) {
  FrameRequest r = base;
  if (format) {
    reject_unknown(body, {"camera", "eye", "target", "up", "fov", "width", "height", "settings",
                          "view", "time", "format"});
  } else {
    reject_unknown(body, {"camera", "eye", "target", "up", "fov", "width", "height", "settings",
                          "view", "time"});
  }
  if (auto it = body.find("camera"); it != body.end() && !it->is_null()) {
    r.camera = {};  // a new camera replaces the old one whole
    if (it->is_string()) {
      r.camera.name = it->get<std::string>();
    } else if (it->is_object()) {
      reject_unknown(*it, {"name", "eye", "target", "up", "fov"}, "camera");
      r.camera.name = opt_string(*it, "name", "camera.name");
      parse_camera_fields(*it, r.camera, "camera");
    } else {
      bad_request("camera", "camera must be a camera name or an object with eye/target/up/fov");
    }
  }
  parse_camera_fields(body, r.camera, "");
  if (r.camera.eye && r.camera.target && glm::length(*r.camera.eye - *r.camera.target) < 1e-6f) {
    bad_request("target", "target must differ from eye");
  }
  r.settings.width = int_field(body, "width", "width", r.settings.width);
  r.settings.height = int_field(body, "height", "height", r.settings.height);
  if (auto it = body.find("settings"); it != body.end() && !it->is_null())
    parse_settings(*it, r.settings);
  if (auto v = opt_string(body, "view", "view")) {
    if (!parse(*v, r.settings.view)) bad_request("view", "view must be one of " + join_names(view_names()));
  }
  if (auto t = opt_number(body, "time", "time")) {
    if (*t < 0) bad_request("time", "time must not be negative");
    r.time = *t;
  }
  if (format) {
    if (auto f = opt_string(body, "format", "format")) {
      if (!parse_image_format(*f, *format))
        bad_request("format", "format must be png, jpeg or exr");
    }
  }
  check_frame_limits(r.settings, limits);
  return r;
}

FrameRequest parse_frame_query(const httplib::Request& req, const FrameRequest& base,
                               const Options& limits) {
  json body = json::object();
  json settings = json::object();
  // Numbers stay strings when they do not parse, so the JSON reader names the field.
  auto value = [](const std::string& s) -> json {
    double d = 0;
    auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), d);
    if (ec == std::errc() && p == s.data() + s.size()) {
      if (d == std::floor(d) && std::abs(d) < 1e15) return (long long)d;
      return d;
    }
    return s;
  };
  for (const SettingInfo& i : setting_table()) {
    if (!req.has_param(i.name)) continue;
    const std::string v = req.get_param_value(i.name);
    settings[i.name] = i.type == SettingInfo::Type::choice ? json(v) : value(v);
  }
  if (!settings.empty()) body["settings"] = settings;
  if (req.has_param("view")) body["view"] = req.get_param_value("view");
  if (req.has_param("camera")) body["camera"] = req.get_param_value("camera");
  if (req.has_param("size")) {
    const std::string s = req.get_param_value("size");
    int w = 0, h = 0;
    char x = 0, extra = 0;
    if (std::sscanf(s.c_str(), "%d%c%d%c", &w, &x, &h, &extra) != 3 || (x != 'x' && x != 'X')) {
      bad_request("size", "size must be WIDTHxHEIGHT, e.g. 256x256");
    }
    body["width"] = w;
    body["height"] = h;
  }
  return parse_frame_request(body, base, limits, nullptr);
}

Camera resolve_request_camera(const Scene& scene, const CameraSpec& spec, float aspect) {
  try {
    return resolve_camera(scene, spec, aspect);
  } catch (const CameraError& e) {
    bad_request(e.field, e.what());
  }
}

json camera_json(const Camera& c) {
  return {{"name", c.name},
          {"eye", to_json(c.eye)},
          {"target", to_json(c.target)},
          {"up", to_json(c.up)},
          {"fov", c.yfov_deg}};
}

json settings_json(const RenderSettings& s) {
  json out = json::object();
  for (const SettingInfo& i : setting_table()) {
    if (i.type == SettingInfo::Type::choice) out[i.name] = i.choice(s);
    else if (i.type == SettingInfo::Type::integer) out[i.name] = int(i.number(s));
    else out[i.name] = float(i.number(s));
  }
  return out;
}

nlohmann::ordered_json settings_schema() {
  nlohmann::ordered_json props = nlohmann::ordered_json::object();
  for (const SettingInfo& i : setting_table()) {
    nlohmann::ordered_json p = nlohmann::ordered_json::object();
    const RenderSettings d;
    switch (i.type) {
      case SettingInfo::Type::choice:
        p["type"] = "string";
        p["enum"] = i.choices;
        p["default"] = i.choice(d);
        break;
      case SettingInfo::Type::integer:
        p["type"] = "integer";
        p["minimum"] = (long long)i.min;
        p["maximum"] = (long long)i.max;
        p["default"] = int(i.number(d));
        break;
      case SettingInfo::Type::number:
        p["type"] = "number";
        if (i.above_min) p["exclusiveMinimum"] = i.min;
        else p["minimum"] = i.min;
        if (i.has_max) p["maximum"] = i.max;
        p["default"] = std::stod(i.default_text());  // as written, not the float's binary value
        break;
    }
    p["description"] = i.help;
    props[i.name] = p;
  }
  nlohmann::ordered_json schema = nlohmann::ordered_json::object();
  schema["$schema"] = "https://json-schema.org/draft/2020-12/schema";
  schema["title"] = "Render settings (all optional in requests; all present in answers)";
  schema["description"] = "Generated from the settings table in renderer/settings.cpp; a test holds this file to it.";
  schema["type"] = "object";
  schema["additionalProperties"] = false;
  schema["properties"] = props;
  return schema;
}

json timings_json(const Frame& f) {
  json t = json::array();
  for (const StageTiming& s : f.timings) t.push_back({{"name", s.name}, {"ms", s.ms}});
  return t;
}

std::string server_timing(const Frame& f, double queue_ms, double encode_ms) {
  std::string out;
  char buf[64];
  auto add = [&](const std::string& name, double ms) {
    std::snprintf(buf, sizeof buf, ";dur=%.3f", ms);
    if (!out.empty()) out += ", ";
    out += name + buf;
  };
  for (const StageTiming& s : f.timings) add(s.name, s.ms);
  add("queue", queue_ms);
  add("encode", encode_ms);
  // Where the frame ran: a zero-duration entry whose description names the backend.
  out += std::string(", backend;dur=0;desc=\"") + to_string(f.backend) + "\"";
  return out;
}

PathEntry parse_path(const json& body, const Scene& scene) {
  reject_unknown(body, {"keyframes", "animation", "camera", "up"});
  PathEntry p;
  const bool has_keys = body.contains("keyframes");
  const bool has_anim = body.contains("animation");
  if (has_keys == has_anim) bad_request("keyframes", "give either keyframes or animation");
  if (has_keys) {
    const json& keys = body["keyframes"];
    if (!keys.is_array() || keys.empty())
      bad_request("keyframes", "keyframes must be a non-empty array");
    if (keys.size() > 100000) bad_request("keyframes", "too many keyframes");
    std::vector<CameraKeyframe> frames;
    for (std::size_t i = 0; i < keys.size(); ++i) {
      const std::string at = "keyframes[" + std::to_string(i) + "]";
      const json& k = keys[i];
      if (!k.is_object()) bad_request(at, at + " must be an object");
      reject_unknown(k, {"time", "eye", "target", "orientation", "fov"}, at);
      CameraKeyframe f;
      auto t = opt_number(k, "time", at + ".time");
      if (!t) bad_request(at + ".time", at + ".time is required");
      f.time = float(*t);
      auto eye = opt_vec3(k, "eye", at + ".eye");
      if (!eye) bad_request(at + ".eye", at + ".eye is required");
      f.eye = *eye;
      if (auto v = opt_vec3(k, "target", at + ".target")) f.target = *v;
      if (auto q = opt_quat(k, "orientation", at + ".orientation")) f.orientation = *q;
      if (auto fov = opt_number(k, "fov", at + ".fov")) f.yfov_deg = float(*fov);
      frames.push_back(f);
    }
    CameraPath path;
    std::string error;
    if (!CameraPath::make(std::move(frames), path, error)) {
      const std::size_t dot = error.find_first_of(" ");
      bad_request(error.substr(0, dot), error);
    }
    if (auto up = opt_vec3(body, "up", "up")) {
      if (glm::length(*up) < 1e-6f) bad_request("up", "up must be a non-zero vector");
      p.up = glm::normalize(*up);
    }
    p.start = path.start_time();
    p.duration = path.duration();
    p.keys = std::move(path);
    return p;
  }
  const json& a = body["animation"];
  if (a.is_string()) {
    for (std::size_t i = 0; i < scene.animations.size(); ++i) {
      if (scene.animations[i].name == a.get<std::string>()) p.animation = int(i);
    }
  } else if (a.is_number_integer()) {
    const long long i = a.get<long long>();
    if (i >= 0 && i < (long long)scene.animations.size()) p.animation = int(i);
  } else {
    bad_request("animation", "animation must be an animation's name or index");
  }
  if (p.animation < 0) bad_request("animation", "the scene has no such animation");
  const Animation& anim = scene.animations[std::size_t(p.animation)];
  if (auto cam = opt_string(body, "camera", "camera")) {
    for (std::size_t i = 0; i < scene.cameras.size(); ++i) {
      if (scene.cameras[i].name == *cam) p.camera = int(i);
    }
    if (p.camera < 0) bad_request("camera", "the scene has no camera '" + *cam + "'");
  } else {
    p.camera = animated_camera(scene, anim);
    if (p.camera < 0) bad_request("animation", "the animation moves no camera of the scene");
  }
  p.duration = anim.duration;
  return p;
}

LightRequest parse_light(const json& body) {
  reject_unknown(body, {"name", "position", "normal", "up", "orientation", "size", "color",
                        "strength", "texture"});
  LightRequest l;
  l.name = opt_string(body, "name", "name");
  auto position = opt_vec3(body, "position", "position");
  if (!position) bad_request("position", "position is required");
  l.position = *position;
  auto size = opt_vec2(body, "size", "size");
  if (!size) bad_request("size", "size is required");
  if (!(size->x > 0 && size->y > 0)) bad_request("size", "size must be positive");
  l.size = *size;
  if (auto q = opt_quat(body, "orientation", "orientation")) {
    if (body.contains("normal") || body.contains("up")) {
      bad_request("orientation", "give orientation or normal/up, not both");
    }
    l.normal = *q * glm::vec3(0, 0, 1);
    l.up = *q * glm::vec3(0, 1, 0);
  }
  if (auto n = opt_vec3(body, "normal", "normal")) {
    if (!(glm::length(*n) >= 1e-6f)) bad_request("normal", "normal must be non-zero");
    l.normal = glm::normalize(*n);
    if (!body.contains("up"))
      l.up = std::abs(l.normal.y) > 0.9f ? glm::vec3(0, 0, -1) : glm::vec3(0, 1, 0);
  }
  if (auto u = opt_vec3(body, "up", "up")) l.up = *u;
  l.up -= glm::dot(l.up, l.normal) * l.normal;  // keep up within the light's plane
  if (!(glm::length(l.up) >= 1e-4f)) bad_request("up", "up must not be parallel to the normal");
  l.up = glm::normalize(l.up);
  l.color = opt_vec3(body, "color", "color").value_or(glm::vec3(1.0f));
  if (!(l.color.r >= 0 && l.color.g >= 0 && l.color.b >= 0))
    bad_request("color", "color must not be negative");
  const double strength = opt_number(body, "strength", "strength").value_or(1.0);
  if (!(strength >= 0)) bad_request("strength", "strength must not be negative");
  l.strength = float(strength);
  if (auto t = opt_string(body, "texture", "texture")) {
    std::string bytes;
    if (!base64_decode(*t, bytes))
      bad_request("texture", "texture must be a base64 PNG, JPEG or EXR");
    l.texture = decode_light_texture(reinterpret_cast<const std::uint8_t*>(bytes.data()),
                                     bytes.size(), "texture");
  }
  return l;
}

Image decode_light_texture(const std::uint8_t* data, std::size_t size, const std::string& field) {
  Image im;
  std::string error;
  DecodeLimits limits;
  limits.max_width = 8192;
  limits.max_height = 8192;
  limits.max_megabytes = 512;
  if (!decode_image(data, size, im, error, limits)) {
    bad_request(field, "cannot decode the image: " + error);
  }
  return im;
}

namespace {
const char kB64[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
}

std::string base64_encode(const std::uint8_t* data, std::size_t n) {
  std::string out;
  out.reserve((n + 2) / 3 * 4);
  for (std::size_t i = 0; i < n; i += 3) {
    const std::uint32_t v = std::uint32_t(data[i]) << 16 |
                            (i + 1 < n ? std::uint32_t(data[i + 1]) << 8 : 0) |
                            (i + 2 < n ? std::uint32_t(data[i + 2]) : 0);
    out += kB64[(v >> 18) & 63];
    out += kB64[(v >> 12) & 63];
    out += i + 1 < n ? kB64[(v >> 6) & 63] : '=';
    out += i + 2 < n ? kB64[v & 63] : '=';
  }
  return out;
}

bool base64_decode(const std::string& in, std::string& out) {
  out.clear();
  std::uint32_t acc = 0;
  int bits = 0;
  for (char c : in) {
    int v;
    if (c >= 'A' && c <= 'Z')
      v = c - 'A';
    else if (c >= 'a' && c <= 'z')
      v = c - 'a' + 26;
    else if (c >= '0' && c <= '9')
      v = c - '0' + 52;
    else if (c == '+' || c == '-')
      v = 62;
    else if (c == '/' || c == '_')
      v = 63;
    else if (c == '=' || c == '\n' || c == '\r' || c == ' ')
      continue;
    else
      return false;
    acc = (acc << 6) | std::uint32_t(v);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out += char((acc >> bits) & 0xff);
    }
  }
  return true;
}

Camera request_camera(const SceneEntry& e, const FrameRequest& r) {
  return e.read([&](const SceneEntry& x) {
    return resolve_request_camera(*x.scene, r.camera,
                                  float(r.settings.width) / float(r.settings.height));
  });
}

}  // namespace arealight::daemon
