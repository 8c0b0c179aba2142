// Scene and light routes: uploads in each accepted form, summaries, area lights, light textures.
#include <httplib.h>

#include <algorithm>
#include <cctype>

#include "renderer/scene/gltf.h"
#include "server/daemon/api.h"
#include "server/daemon/daemon.h"
#include "server/daemon/frame_request.h"
#include "server/daemon/video.h"

namespace arealight::daemon {

namespace {

std::string media_type(const httplib::Request& req) {
  std::string ct = req.get_header_value("Content-Type");
  ct = ct.substr(0, ct.find(';'));
  ct.erase(std::remove_if(ct.begin(), ct.end(), [](unsigned char c) { return std::isspace(c); }),
           ct.end());
  std::transform(ct.begin(), ct.end(), ct.begin(), [](unsigned char c) { return std::tolower(c); });
  return ct;
}

bool valid_id(const std::string& id) {
  if (id.empty() || id.size() > 64) return false;
  return std::all_of(id.begin(), id.end(), [](unsigned char c) {
    return std::isalnum(c) || c == '-' || c == '_' || c == '.';
  });
}

bool ends_with(const std::string& s, const std::string& suffix) {
  if (s.size() < suffix.size()) return false;
  return std::equal(suffix.rbegin(), suffix.rend(), s.rbegin(), [](char a, char b) {
    return std::tolower((unsigned char)a) == std::tolower((unsigned char)b);
  });
}

json light_json(const Scene& scene, const std::map<int, VideoTexture>& videos, std::size_t index) {
  const AreaLight& l = scene.lights[index];
  json j = {{"index", index}, {"name", l.name}, {"area", l.area}, {"primitive", l.primitive}};
  const Material* m = nullptr;
  if (l.primitive >= 0 && l.primitive < int(scene.primitives.size())) {
    const int mi = scene.primitives[std::size_t(l.primitive)].material;
    if (mi >= 0 && mi < int(scene.materials.size())) m = &scene.materials[std::size_t(mi)];
  }
  j["material"] = m ? json(m->name) : json(nullptr);
  j["emission"] = m ? to_json(m->emissive_factor) : to_json(glm::vec3(0.0f));
  j["strength"] = m ? m->emissive_strength : 0.0f;
  j["texture"] = nullptr;
  if (m && m->emissive_texture >= 0 && m->emissive_texture < int(scene.textures.size())) {
    const Texture& t = scene.textures[std::size_t(m->emissive_texture)];
    json tj = {{"index", m->emissive_texture},
               {"width", t.image.width},
               {"height", t.image.height},
               {"version", t.version},
               {"video", nullptr}};
    if (auto v = videos.find(m->emissive_texture); v != videos.end()) {
      tj["video"] = {{"frames", v->second.frames()}, {"fps", v->second.fps()}};
    }
    j["texture"] = tj;
  }
  return j;
}

json scene_json(SceneEntry& e) {
  std::shared_lock lock(e.mu);
  const Scene& s = *e.scene;
  json lights = json::array();
  for (std::size_t i = 0; i < s.lights.size(); ++i) lights.push_back(light_json(s, e.videos, i));
  json cameras = json::array();
  for (const Camera& c : s.cameras) cameras.push_back(camera_json(c));
  json animations = json::array();
  for (const Animation& a : s.animations) {
    const int cam = animated_camera(s, a);
    animations.push_back(
        {{"name", a.name},
         {"duration", a.duration},
         {"camera", cam >= 0 ? json(s.cameras[std::size_t(cam)].name) : json(nullptr)}});
  }
  return {{"id", e.id},
          {"name", s.name},
          {"triangles", s.triangle_count()},
          {"vertices", s.vertices.size()},
          {"lights", lights},
          {"cameras", cameras},
          {"animations", animations},
          {"bounds", {{"min", to_json(s.bounds.min)}, {"max", to_json(s.bounds.max)}}},
          {"warnings", e.warnings},
          {"ignored_extensions", e.ignored_extensions},
          {"bytes", e.cpu_bytes.load()},
          {"gpu_bytes", e.gpu_bytes.load()}};
}

// An index ("0") or a light's name.
std::size_t find_light(const Scene& scene, const std::string& key) {
  if (!key.empty() &&
      std::all_of(key.begin(), key.end(), [](unsigned char c) { return std::isdigit(c); }) &&
      key.size() < 9) {
    const std::size_t i = std::stoul(key);
    if (i < scene.lights.size()) return i;
  }
  for (std::size_t i = 0; i < scene.lights.size(); ++i) {
    if (scene.lights[i].name == key) return i;
  }
  throw ApiError(404, "not_found", "the scene has no light '" + key + "'", "light");
}

std::size_t image_bytes(const Image& im) {
  return im.rgba8.size() + im.rgba32f.size() * sizeof(float);
}

// The bytes light `index`'s emissive texture (and its video) holds now.
std::size_t light_texture_bytes(const SceneEntry& e, std::size_t index) {
  const Scene& s = *e.scene;
  const AreaLight& l = s.lights[index];
  if (l.primitive < 0 || l.primitive >= int(s.primitives.size())) return 0;
  const int mi = s.primitives[std::size_t(l.primitive)].material;
  if (mi < 0 || mi >= int(s.materials.size())) return 0;
  const int t = s.materials[std::size_t(mi)].emissive_texture;
  if (t < 0 || t >= int(s.textures.size())) return 0;
  std::size_t n = image_bytes(s.textures[std::size_t(t)].image);
  if (auto v = e.videos.find(t); v != e.videos.end()) n += v->second.bytes();
  return n;
}

// Sets `image` as the emissive texture of light `index`'s material; returns the texture index.
int set_light_texture(SceneEntry& e, Scene& s, std::size_t index, Image image) {
  const AreaLight& l = s.lights[index];
  if (l.primitive < 0 || l.primitive >= int(s.primitives.size())) {
    throw ApiError(409, "conflict", "the light has no primitive to texture", "light");
  }
  Primitive& prim = s.primitives[std::size_t(l.primitive)];
  if (prim.material < 0 || prim.material >= int(s.materials.size())) {
    throw ApiError(409, "conflict", "the light has no material to texture", "light");
  }
  Material& m = s.materials[std::size_t(prim.material)];
  if (m.emissive_texture >= 0 && m.emissive_texture < int(s.textures.size())) {
    Texture& t = s.textures[std::size_t(m.emissive_texture)];
    t.image = std::move(image);
    t.srgb = true;
    ++t.version;  // the pipeline refreshes its copy and the VPLs for the next frame
    return m.emissive_texture;
  }
  Texture t;
  t.name = l.name + "/dynamic";
  t.image = std::move(image);
  t.wrap_s = t.wrap_t = Wrap::clamp;  // a screen's edge must not filter in colour from the opposite edge
  s.textures.push_back(std::move(t));
  m.emissive_texture = int(s.textures.size()) - 1;
  ++e.geometry_version;  // a material gained a texture: rebuild the GPU copy
  return m.emissive_texture;
}

}  // namespace

std::shared_ptr<SceneEntry> Daemon::store_scene(const std::string& id, const httplib::Request& req,
                                                bool& replaced) {
  const std::string type = media_type(req);
  Scene scene;
  GltfResult result;
  try {
    if (type == "model/gltf-binary" || type == "model/gltf+json") {
      if (req.body.empty()) bad_request("body", "the body is empty");
      result = load_gltf(reinterpret_cast<const std::uint8_t*>(req.body.data()), req.body.size(),
                         {}, id, scene);
    } else if (type == "multipart/form-data") {
      const httplib::MultipartFormData* main = nullptr;
      for (const auto& [name, part] : req.files) {
        const bool is_scene = name == "scene" || name == "gltf" ||
                              ends_with(part.filename, ".gltf") || ends_with(part.filename, ".glb");
        if (is_scene && !main) main = &part;
      }
      if (!main) {
        bad_request("scene",
                    "the multipart upload needs a part named 'scene' (or a file *.gltf/*.glb)");
      }
      FileMap files;
      for (const auto& [name, part] : req.files) {
        if (&part == main) continue;
        // A .gltf names its files by URI: key each part by its file name and its field name.
        if (!part.filename.empty())
          files[part.filename].assign(part.content.begin(), part.content.end());
        if (!name.empty() && !files.count(name))
          files[name].assign(part.content.begin(), part.content.end());
      }
      result = load_gltf(reinterpret_cast<const std::uint8_t*>(main->content.data()),
                         main->content.size(), files, id, scene);
    } else {
      throw ApiError(415, "unsupported_media_type",
                     "a scene is model/gltf-binary, model/gltf+json or multipart/form-data, not '" +
                         type + "'",
                     "Content-Type");
    }
  } catch (const ApiError&) {
    throw;
  } catch (const std::exception& ex) {
    bad_request("body", std::string("the glTF could not be read: ") + ex.what());
  }
  if (!result.ok) bad_request("body", "the glTF could not be read: " + result.error);
  if (scene.triangle_count() == 0) bad_request("body", "the glTF has no triangles");
  auto entry = store_.put(id, std::move(scene), replaced);
  std::lock_guard lock(entry->mu);
  entry->warnings = std::move(result.warnings);
  entry->ignored_extensions = std::move(result.ignored_extensions);
  return entry;
}

void Daemon::list_scenes(const httplib::Request&, httplib::Response& res, const PathParams&) {
  json list = json::array();
  for (auto& e : store_.list()) list.push_back(scene_json(*e));
  send_json(res, {{"scenes", list}});
}

void Daemon::create_scene(const httplib::Request& req, httplib::Response& res, const PathParams&) {
  bool replaced = false;
  auto e = store_scene(store_.new_id(), req, replaced);
  res.set_header("Location", "/v1/scenes/" + e->id);
  send_json(res, scene_json(*e), 201);
}

void Daemon::put_scene(const httplib::Request& req, httplib::Response& res, const PathParams& p) {
  const std::string& id = p.at("id");
  if (!valid_id(id)) bad_request("id", "a scene id is 1-64 of A-Z a-z 0-9 . _ -");
  bool replaced = false;
  auto e = store_scene(id, req, replaced);
  if (!replaced) res.set_header("Location", "/v1/scenes/" + e->id);
  send_json(res, scene_json(*e), replaced ? 200 : 201);
}

void Daemon::get_scene(const httplib::Request&, httplib::Response& res, const PathParams& p) {
  send_json(res, scene_json(*store_.get(p.at("id"))));
}

void Daemon::delete_scene(const httplib::Request&, httplib::Response& res, const PathParams& p) {
  if (!store_.remove(p.at("id"))) store_.get(p.at("id"));  // throws the right 404
  res.status = 204;
}

void Daemon::list_lights(const httplib::Request&, httplib::Response& res, const PathParams& p) {
  auto e = store_.get(p.at("id"));
  std::shared_lock lock(e->mu);
  json lights = json::array();
  for (std::size_t i = 0; i < e->scene->lights.size(); ++i)
    lights.push_back(light_json(*e->scene, e->videos, i));
  send_json(res, {{"lights", lights}});
}

void Daemon::add_light(const httplib::Request& req, httplib::Response& res, const PathParams& p) {
  auto e = store_.get(p.at("id"));
  LightRequest light = parse_light(parse_json_body(req));
  json out;
  {
    std::unique_lock lock(e->mu);
    Scene& s = e->edit(lock, store_.room(*e));
    // Every light takes at least one VPL of a frame: more lights than --max-vpls never render.
    if (int(s.lights.size()) >= options_.max_vpls) {
      throw ApiError(429, "too_many_lights",
                     "the scene has " + std::to_string(s.lights.size()) +
                         " lights; each needs a VPL and this daemon's --max-vpls is " +
                         std::to_string(options_.max_vpls),
                     "");
    }
    store_.check_fits(*e, light.texture ? image_bytes(*light.texture) + sizeof(AreaLight)
                                        : sizeof(AreaLight));
    const std::string name = light.name.value_or("light" + std::to_string(s.lights.size()));
    int tex = -1;
    if (light.texture) {
      Texture t;
      t.name = name + "/texture";
      t.image = std::move(*light.texture);
      s.textures.push_back(std::move(t));
      tex = int(s.textures.size()) - 1;
    }
    const int index = s.add_rect_light(name, light.position, light.normal, light.up, light.size,
                                       light.color, light.strength, tex);
    ++e->geometry_version;
    ++e->content_version;
    e->recount_locked();
    out = light_json(s, e->videos, std::size_t(index));
  }
  store_.enforce_budget(e->id);
  send_json(res, out, 201);
}

void Daemon::put_light_texture(const httplib::Request& req, httplib::Response& res,
                               const PathParams& p) {
  auto e = store_.get(p.at("id"));
  {
    std::shared_lock lock(e->mu);
    find_light(*e->scene, p.at("light"));  // 404 before decoding anything
  }
  const std::string type = media_type(req);
  const auto* data = reinterpret_cast<const std::uint8_t*>(req.body.data());
  if (req.body.empty()) bad_request("body", "the body is empty");
  std::optional<Image> image;
  VideoTexture video;
  Image first;  // a video's first frame, on the texture until a frame asks for another
  if (type == "image/png" || type == "image/jpeg" || type == "image/x-exr" || type == "image/exr" ||
      type == "image/aces") {
    image = decode_light_texture(data, req.body.size(), "body");
  } else if (type == "video/mp4" || type == "video/quicktime" || type == "video/webm") {
    // The room this scene has left in the budget bounds what the decoder holds.
    VideoLimits limits;
    limits.max_bytes = store_.room(*e);
    std::string error;
    switch (VideoDecoder::open(req.body, limits, video.decoder, first, error)) {
      case VideoResult::ok:
        break;
      case VideoResult::too_large:
        throw ApiError(413, "payload_too_large", error, "body");
      case VideoResult::invalid:
        bad_request("body", error);
    }
  } else {
    throw ApiError(415, "unsupported_media_type",
                   "a light texture is image/png, image/jpeg, image/x-exr, video/mp4, "
                   "video/quicktime or video/webm, not '" +
                       type + "'",
                   "Content-Type");
  }
  json out;
  {
    std::unique_lock lock(e->mu);
    Scene& s = e->edit(lock, store_.room(*e));
    const std::size_t index = find_light(s, p.at("light"));
    // The edited scene alone may not outgrow the budget: what this texture replaces is freed.
    const std::size_t incoming = image ? image_bytes(*image) : image_bytes(first) + video.bytes();
    const std::size_t replaced = light_texture_bytes(*e, index);
    if (incoming > replaced) store_.check_fits(*e, incoming - replaced);
    const int tex = set_light_texture(*e, s, index, image ? std::move(*image) : std::move(first));
    if (image) {
      e->videos.erase(tex);
    } else {
      video.shown = 0;
      e->videos[tex] = std::move(video);
    }
    ++e->content_version;
    e->recount_locked();
    out = light_json(s, e->videos, index);
  }
  store_.enforce_budget(e->id);
  send_json(res, out);
}

}  // namespace arealight::daemon
