// Scene and light routes: uploads in each accepted form, summaries, area lights, light textures.
#include <httplib.h>

#include <algorithm>
#include <cctype>

#include "renderer/scene/gltf.h"
#include "server/daemon/api.h"
#include "server/daemon/daemon.h"
#include "server/daemon/frame_request.h"
#include "server/daemon/nodes.h"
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
  // No leading '.': with --store an id names a folder ("." and ".." must not).
  if (id.empty() || id.size() > 64 || id[0] == '.') return false;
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

// A KHR_lights_punctual light as the scene's JSON lists it (world position and direction).
json punctual_light_json(const PunctualLight& p) {
  const bool spot = p.type == PunctualLight::Type::spot;
  return {{"name", p.name},
          {"type", p.type == PunctualLight::Type::point ? "point" : spot ? "spot" : "directional"},
          {"color", to_json(p.color)},
          {"intensity", p.intensity},
          {"range", p.range > 0.0f ? json(p.range) : json(nullptr)},
          {"inner_cone_angle", spot ? json(p.inner_cone) : json(nullptr)},
          {"outer_cone_angle", spot ? json(p.outer_cone) : json(nullptr)},
          {"position", to_json(p.position)},
          {"direction", to_json(p.direction)}};
}

// The scene's JSON; call with `e.mu` held (shared or exclusive).
json scene_json_locked(const SceneEntry& e) {
  const Scene& s = *e.scene;
  json lights = json::array();
  for (std::size_t i = 0; i < s.lights.size(); ++i) lights.push_back(light_json(s, e.videos, i));
  json punctual = json::array();
  for (const PunctualLight& p : s.punctual_lights) punctual.push_back(punctual_light_json(p));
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
          {"punctual_lights", punctual},
          {"cameras", cameras},
          {"animations", animations},
          {"bounds", {{"min", to_json(s.bounds.min)}, {"max", to_json(s.bounds.max)}}},
          {"warnings", e.warnings},
          {"ignored_extensions", e.ignored_extensions},
          {"bytes", e.cpu_bytes.load()},
          {"gpu_bytes", e.gpu_bytes.load()},
          {"cpu_backend_bytes", e.cpu_backend_bytes.load()}};
}

json scene_json(const SceneEntry& e) { return e.read(scene_json_locked); }

// The If-Match header, if the request has one.
std::optional<std::string> if_match(const httplib::Request& req) {
  if (!req.has_header("If-Match")) return std::nullopt;
  return req.get_header_value("If-Match");
}

void set_etag(httplib::Response& res, const std::string& etag) {
  res.set_header("ETag", "\"" + etag + "\"");
}

// 412 before any work when the version the client names is not the one held.
void precheck_if_match(const std::optional<std::string>& header, const std::string& current) {
  if (header && !if_match_holds(*header, current)) throw stale_version(current);
}

}  // namespace

Upload read_upload(const httplib::Request& req) {
  Upload up;
  up.type = media_type(req);
  if (up.type == "multipart/form-data") {
    for (const auto& [name, part] : req.files)
      up.parts.push_back({name, part.filename, part.content});
  } else {
    up.parts.push_back({"body", "", req.body});
  }
  return up;
}

std::shared_ptr<SceneEntry> Daemon::import_upload(const std::string& id, const Upload& up) {
  const std::string& type = up.type;
  Scene scene;
  GltfResult result;
  try {
    if (type == "model/gltf-binary" || type == "model/gltf+json") {
      const std::string& body = up.parts.at(0).content;
      if (body.empty()) bad_request("body", "the body is empty");
      result =
          load_gltf(reinterpret_cast<const std::uint8_t*>(body.data()), body.size(), {}, id, scene);
    } else if (type == "multipart/form-data") {
      const UploadPart* main = nullptr;
      for (const UploadPart& part : up.parts) {
        const bool is_scene = part.name == "scene" || part.name == "gltf" ||
                              ends_with(part.filename, ".gltf") || ends_with(part.filename, ".glb");
        if (is_scene && !main) main = &part;
      }
      if (!main) {
        bad_request("scene",
                    "the multipart upload needs a part named 'scene' (or a file *.gltf/*.glb)");
      }
      FileMap files;
      for (const UploadPart& part : up.parts) {
        if (&part == main) continue;
        // A .gltf names its files by URI: key each part by its file name and its field name.
        if (!part.filename.empty())
          files[part.filename].assign(part.content.begin(), part.content.end());
        if (!part.name.empty() && !files.count(part.name))
          files[part.name].assign(part.content.begin(), part.content.end());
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
  auto entry = store_.make_entry(id, std::move(scene));
  entry->warnings = std::move(result.warnings);
  entry->ignored_extensions = std::move(result.ignored_extensions);
  return entry;
}

std::shared_ptr<SceneEntry> Daemon::store_scene(const std::string& id, const httplib::Request& req,
                                                bool& replaced) {
  const std::optional<std::string> match = if_match(req);
  if (match) {
    // Refuse a stale upload before importing it (the write checks again, atomically).
    std::optional<std::string> current;
    if (disk_) {
      if (auto m = disk_->meta(id)) current = m->etag;
    } else {
      try {
        current = store_.etag(*store_.get(id));
      } catch (const StoreError& e) {
        if (e.kind != StoreError::Kind::not_found && e.kind != StoreError::Kind::evicted) throw;
      }
    }
    if (!if_match_holds(*match, current)) throw stale_version(current);
  }
  const Upload up = read_upload(req);
  auto entry = import_upload(id, up);
  if (disk_) {
    // On disk first: the scene exists once its files are, and then everywhere at once.
    const StoredMeta m = disk_->write_scene(id, SceneStore::principal(), up, match,
                                            scene_json_locked(*entry), replaced);
    entry->persisted = true;
    entry->etag = m.etag;
  }
  store_.insert(entry, replaced, match);
  return entry;
}

std::shared_ptr<SceneEntry> Daemon::load_stored(const StoredMeta& m) {
  Upload up;
  up.type = m.type;
  for (const StoredPart& p : m.parts)
    up.parts.push_back({p.name, p.filename, disk_->read(m.id, p.file)});
  auto e = import_upload(m.id, up);
  up = {};
  // The entry is new: no frame holds its scene yet, so each edit is made in place.
  for (const StoredOp& op : m.ops) replay_op(*e, op);
  return e;
}

void Daemon::replay_op(SceneEntry& e, const StoredOp& op) {
  const std::string content = disk_->read(e.id, op.file);
  const std::size_t budget = store_.budget();
  if (op.kind == "light") {
    e.add_light(parse_light(parse_json_object(content)), options_.max_vpls, budget, nullptr);
  } else if (op.kind == "texture") {
    const std::size_t lights = e.read([](const SceneEntry& x) { return x.scene->lights.size(); });
    if (op.light < 0 || std::size_t(op.light) >= lights) {
      throw StoreError(StoreError::Kind::failed,
                       "the stored scene '" + e.id + "' names a missing light");
    }
    e.set_light_texture(std::to_string(op.light), read_light_texture(e, op.type, content), budget,
                        nullptr);
  } else if (op.kind == "node") {
    replay_placement(e, parse_json_object(content), budget);
  } else if (op.kind == "path" &&
             e.read([](const SceneEntry& x) { return int(x.paths.size()); }) < options_.max_paths) {
    const json body = parse_json_object(content);
    e.add_path([&](const Scene& s) { return parse_path(body, s); }, options_.max_paths, nullptr,
               op.path);
  }
}

void Daemon::persist_op(const std::shared_ptr<SceneEntry>& e, StoredOp op,
                        const std::string& content, const std::optional<std::string>& match) {
  if (!disk_ || !e->persisted) {
    store_.set_etag(*e, random_id());
    return;
  }
  // Until its new ETag is set, the entry must not be taken for older than the disk.
  ++e->writes;
  try {
    bool behind = false;
    const StoredMeta m = disk_->append_op(e->id, std::move(op), content, match,
                                          scene_json_locked(*e), store_.etag(*e), behind);
    store_.set_etag(*e, m.etag);
    --e->writes;
    // Another replica's edit landed first: this copy lacks it, the next use loads both.
    if (behind) store_.forget(e);
  } catch (...) {
    --e->writes;
    // Memory is ahead of the disk now: drop it, so the next use loads what the disk holds.
    store_.forget(e);
    throw;
  }
}

void Daemon::list_scenes(const httplib::Request&, httplib::Response& res, const PathParams&) {
  json list = json::array();
  for (auto& l : store_.list_all()) {
    if (l.entry) {
      list.push_back(scene_json(*l.entry));
    } else if (l.meta) {
      json j = l.meta->summary;  // not loaded here yet: as it was written
      j["id"] = l.meta->id;
      j["gpu_bytes"] = 0;
      j["cpu_backend_bytes"] = 0;
      list.push_back(j);
    }
  }
  send_json(res, {{"scenes", list}});
}

void Daemon::create_scene(const httplib::Request& req, httplib::Response& res, const PathParams&) {
  bool replaced = false;
  auto e = store_scene(store_.new_id(), req, replaced);
  res.set_header("Location", "/v1/scenes/" + e->id);
  set_etag(res, store_.etag(*e));
  send_json(res, scene_json(*e), 201);
}

void Daemon::put_scene(const httplib::Request& req, httplib::Response& res, const PathParams& p) {
  const std::string& id = p.at("id");
  if (!valid_id(id))
    bad_request("id", "a scene id is 1-64 of A-Z a-z 0-9 . _ -, not starting with .");
  bool replaced = false;
  auto e = store_scene(id, req, replaced);
  if (!replaced) res.set_header("Location", "/v1/scenes/" + e->id);
  set_etag(res, store_.etag(*e));
  send_json(res, scene_json(*e), replaced ? 200 : 201);
}

void Daemon::get_scene(const httplib::Request&, httplib::Response& res, const PathParams& p) {
  auto e = store_.get(p.at("id"));
  set_etag(res, store_.etag(*e));
  send_json(res, scene_json(*e));
}

void Daemon::delete_scene(const httplib::Request& req, httplib::Response& res,
                          const PathParams& p) {
  if (!store_.remove(p.at("id"), if_match(req))) store_.get(p.at("id"));  // throws the right 404
  res.status = 204;
}

void Daemon::list_lights(const httplib::Request&, httplib::Response& res, const PathParams& p) {
  auto e = store_.get(p.at("id"));
  json lights = e->read([](const SceneEntry& x) {
    json list = json::array();
    for (std::size_t i = 0; i < x.scene->lights.size(); ++i)
      list.push_back(light_json(*x.scene, x.videos, i));
    return list;
  });
  send_json(res, {{"lights", lights}});
}

void Daemon::add_light(const httplib::Request& req, httplib::Response& res, const PathParams& p) {
  auto e = store_.get(p.at("id"));
  const std::optional<std::string> match = if_match(req);
  precheck_if_match(match, store_.etag(*e));
  const json body = parse_json_body(req);
  json out;
  e->add_light(parse_light(body), options_.max_vpls, store_.budget(),
               [&](const SceneEntry& x, std::size_t index) {
                 persist_op(e, {"light", -1, "", "", ""}, body.dump(), match);
                 out = light_json(*x.scene, x.videos, index);
               });
  store_.enforce_budget(e->id);
  set_etag(res, store_.etag(*e));
  send_json(res, out, 201);
}

LightTexture Daemon::read_light_texture(const SceneEntry& e, const std::string& type,
                                        const std::string& body) const {
  const auto* data = reinterpret_cast<const std::uint8_t*>(body.data());
  if (body.empty()) bad_request("body", "the body is empty");
  LightTexture t;
  if (type == "image/png" || type == "image/jpeg" || type == "image/x-exr" || type == "image/exr" ||
      type == "image/aces") {
    t.image = decode_light_texture(data, body.size(), "body");
  } else if (type == "video/mp4" || type == "video/quicktime" || type == "video/webm") {
    // The room this scene has left in the budget bounds what the decoder holds.
    VideoLimits limits;
    limits.max_bytes = store_.room(e);
    std::string error;
    switch (VideoDecoder::open(body, limits, t.video.decoder, t.first, error)) {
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
  return t;
}

void Daemon::put_light_texture(const httplib::Request& req, httplib::Response& res,
                               const PathParams& p) {
  auto e = store_.get(p.at("id"));
  const std::optional<std::string> match = if_match(req);
  precheck_if_match(match, store_.etag(*e));
  e->light_index(p.at("light"));  // 404 before decoding anything
  const std::string type = media_type(req);
  json out;
  e->set_light_texture(p.at("light"), read_light_texture(*e, type, req.body), store_.budget(),
                       [&](const SceneEntry& x, std::size_t index) {
                         persist_op(e, {"texture", int(index), type, "", ""}, req.body, match);
                         out = light_json(*x.scene, x.videos, index);
                       });
  store_.enforce_budget(e->id);
  set_etag(res, store_.etag(*e));
  send_json(res, out);
}

}  // namespace arealight::daemon
