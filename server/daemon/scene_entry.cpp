// A stored scene's own edits and reads (SceneEntry, scene_store.h): each takes the entry's lock,
// and the edits move its versions, so no caller locks it by hand.
#include <algorithm>
#include <cctype>

#include "server/daemon/scene_store.h"
#include "server/daemon/store_error.h"

namespace arealight::daemon {

namespace {

std::size_t image_bytes(const Image& im) {
  return im.rgba8.size() + im.rgba32f.size() * sizeof(float);
}

// An item of `items` (the scene's lights or nodes) by its index ("0", at most `max_digits`
// digits) or its name (the first of that name). Throws not_found naming `what`.
template <typename Items>
std::size_t find_item(const Items& items, const std::string& key, std::size_t max_digits,
                      const char* what) {
  if (!key.empty() && key.size() <= max_digits &&
      std::all_of(key.begin(), key.end(), [](unsigned char c) { return std::isdigit(c); })) {
    const std::size_t i = std::stoul(key);
    if (i < items.size()) return i;
  }
  for (std::size_t i = 0; i < items.size(); ++i)
    if (items[i].name == key) return i;
  throw StoreError(StoreError::Kind::not_found,
                   std::string("the scene has no ") + what + " '" + key + "'", what);
}

std::size_t find_light(const Scene& scene, const std::string& key) {
  return find_item(scene.lights, key, 8, "light");
}

// The emissive texture index of light `index`'s material, or -1.
int light_texture(const Scene& s, std::size_t index) {
  const AreaLight& l = s.lights[index];
  if (l.primitive < 0 || l.primitive >= int(s.primitives.size())) return -1;
  const int mi = s.primitives[std::size_t(l.primitive)].material;
  if (mi < 0 || mi >= int(s.materials.size())) return -1;
  const int t = s.materials[std::size_t(mi)].emissive_texture;
  return t >= 0 && t < int(s.textures.size()) ? t : -1;
}

// Sets `image` as the emissive texture of light `index`'s material; returns the texture index.
// `geometry_version` moves when the material gains a texture (the GPU copy is rebuilt).
int put_light_texture(Scene& s, std::size_t index, Image image, std::uint64_t& geometry_version) {
  const AreaLight& l = s.lights[index];
  if (l.primitive < 0 || l.primitive >= int(s.primitives.size())) {
    throw StoreError(StoreError::Kind::conflict, "the light has no primitive to texture", "light");
  }
  Primitive& prim = s.primitives[std::size_t(l.primitive)];
  if (prim.material < 0 || prim.material >= int(s.materials.size())) {
    throw StoreError(StoreError::Kind::conflict, "the light has no material to texture", "light");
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
  ++geometry_version;
  return m.emissive_texture;
}

}  // namespace

Scene& SceneEntry::edit(std::unique_lock<std::shared_mutex>& lock, std::size_t room) {
  // Only the render thread shares the scene, one frame at a time.
  while (scene.use_count() > 1) {
    const std::size_t bytes = scene->byte_size();
    if (bytes <= room && frame_copy_bytes == 0) {
      frame_copy_bytes = bytes;
      scene = std::make_shared<Scene>(*scene);
      break;
    }
    frame_done.wait(lock);
  }
  return *scene;
}

SceneEntry::Snapshot SceneEntry::snapshot() const {
  std::shared_lock lock(mu);
  return {scene, geometry_version};
}

void SceneEntry::release(std::shared_ptr<const Scene>& snapshot) {
  {
    std::unique_lock lock(mu);
    snapshot.reset();  // the last holder of a copied-away scene frees it here
    if (scene.use_count() == 1) frame_copy_bytes = 0;
  }
  frame_done.notify_all();
}

void SceneEntry::recount_locked() {
  std::size_t n = scene->byte_size();
  for (const auto& [index, video] : videos) n += video.bytes();
  for (const auto& [pid, path] : paths) {
    n += sizeof(PathEntry) + pid.size();
    if (path.keys) n += path.keys->keys().size() * sizeof(CameraKeyframe);
  }
  n += sessions.size() * (sizeof(Session) + 64);
  cpu_bytes = n;
}

void SceneEntry::check_fits_locked(std::size_t extra, std::size_t budget) const {
  const std::size_t need = held() + extra;
  if (need > budget) {
    throw StoreError(StoreError::Kind::over_budget,
                     "the scene would need " + std::to_string(need >> 20) +
                         " MB, more than the daemon's --max-scenes-mb budget of " +
                         std::to_string(budget >> 20) + " MB");
  }
}

namespace {
std::size_t room_in(const SceneEntry& e, std::size_t budget) {
  const std::size_t held = e.held();
  return budget > held ? budget - held : 0;
}
}  // namespace

void SceneEntry::add_light(LightRequest l, int max_lights, std::size_t budget, const Then& then) {
  std::unique_lock lock(mu);
  Scene& s = edit(lock, room_in(*this, budget));
  // Every light takes at least one VPL of a frame: more lights than --max-vpls never render.
  if (int(s.lights.size()) >= max_lights) {
    throw StoreError(StoreError::Kind::too_many_lights,
                     "the scene has " + std::to_string(s.lights.size()) +
                         " lights; each needs a VPL and this daemon's --max-vpls is " +
                         std::to_string(max_lights));
  }
  check_fits_locked(l.texture ? image_bytes(*l.texture) + sizeof(AreaLight) : sizeof(AreaLight),
                    budget);
  const std::string name = l.name.value_or("light" + std::to_string(s.lights.size()));
  int tex = -1;
  if (l.texture) {
    Texture t;
    t.name = name + "/texture";
    t.image = std::move(*l.texture);
    s.textures.push_back(std::move(t));
    tex = int(s.textures.size()) - 1;
  }
  const int index =
      s.add_rect_light(name, l.position, l.normal, l.up, l.size, l.color, l.strength, tex);
  ++geometry_version;
  ++content_version;
  recount_locked();
  if (then) then(*this, std::size_t(index));
}

std::size_t SceneEntry::light_index(const std::string& key) const {
  std::shared_lock lock(mu);
  return find_light(*scene, key);
}

void SceneEntry::set_light_texture(const std::string& key, LightTexture t, std::size_t budget,
                                   const Then& then) {
  std::unique_lock lock(mu);
  Scene& s = edit(lock, room_in(*this, budget));
  const std::size_t index = find_light(s, key);
  // The edited scene alone may not outgrow the budget: what this texture replaces is freed.
  const std::size_t incoming =
      t.image ? image_bytes(*t.image) : image_bytes(t.first) + t.video.bytes();
  std::size_t replaced = 0;
  if (const int old = light_texture(s, index); old >= 0) {
    replaced = image_bytes(s.textures[std::size_t(old)].image);
    if (auto v = videos.find(old); v != videos.end()) replaced += v->second.bytes();
  }
  if (incoming > replaced) check_fits_locked(incoming - replaced, budget);
  const int tex = put_light_texture(s, index, t.image ? std::move(*t.image) : std::move(t.first),
                                    geometry_version);
  if (t.image) {
    videos.erase(tex);
  } else {
    t.video.shown = 0;
    videos[tex] = std::move(t.video);
  }
  ++content_version;
  recount_locked();
  if (then) then(*this, index);
}

void SceneEntry::place_node(const std::string& key, const Placement& placement,
                            std::size_t budget, const Then& then) {
  std::unique_lock lock(mu);
  // Found and read before the scene is copied for the edit.
  const std::size_t index = find_item(scene->nodes, key, 9, "node");
  const std::optional<NodeTransform> placed = placement(*scene, index);
  Scene& s = edit(lock, room_in(*this, budget));
  s.nodes[index].placed = placed;
  ++content_version;  // live sessions render again
  if (then) then(*this, index);
}

void SceneEntry::add_path(const std::function<PathEntry(const Scene&)>& parse, int max_paths,
                          const std::function<void(const PathEntry&)>& then,
                          const std::string& id) {
  std::unique_lock lock(mu);
  if (int(paths.size()) >= max_paths) {
    throw StoreError(StoreError::Kind::too_many_paths,
                     "the scene has " + std::to_string(paths.size()) +
                         " camera paths, this daemon's --max-paths");
  }
  PathEntry path = parse(*scene);
  path.id = id.empty() ? random_id() : id;
  const PathEntry& added = paths[path.id] = std::move(path);
  recount_locked();
  if (then) then(added);
}

PathEntry SceneEntry::path(const std::string& id) const {
  std::shared_lock lock(mu);
  auto it = paths.find(id);
  if (it == paths.end())
    throw StoreError(StoreError::Kind::not_found, "no camera path '" + id + "'", "path");
  return it->second;
}

void SceneEntry::add_session(const std::shared_ptr<Session>& s, int max_sessions) {
  std::unique_lock lock(mu);
  if (int(sessions.size()) >= max_sessions) {
    throw StoreError(StoreError::Kind::too_many_sessions,
                     "the scene has " + std::to_string(sessions.size()) +
                         " sessions, this daemon's --max-sessions");
  }
  s->id = random_id();
  sessions[s->id] = s;
  recount_locked();
}

std::shared_ptr<Session> SceneEntry::session(const std::string& id) const {
  std::shared_lock lock(mu);
  auto it = sessions.find(id);
  if (it == sessions.end())
    throw StoreError(StoreError::Kind::not_found, "no session '" + id + "'", "session");
  return it->second;
}

Session::View Session::view() const {
  std::lock_guard lock(mu_);
  return view_;
}

Session::View Session::change(const std::function<void(View&)>& edit) {
  std::lock_guard lock(mu_);
  View next = view_;
  edit(next);
  ++next.version;
  view_ = std::move(next);
  return view_;
}

void SceneEntry::remove_session(const std::string& id) {
  std::unique_lock lock(mu);
  sessions.erase(id);
}

std::vector<SceneEntry::DueFrame> SceneEntry::due_video_frames(double t) const {
  std::vector<DueFrame> due;
  std::shared_lock lock(mu);
  for (const auto& [texture, video] : videos) {
    if (video.frames() <= 0 || texture < 0 || texture >= int(scene->textures.size())) continue;
    const int frame = video.frame_at(t);
    if (frame != video.shown) due.push_back({texture, video.decoder, frame});
  }
  return due;
}

void SceneEntry::show_video_frame(const DueFrame& d, Image image) {
  std::unique_lock lock(mu);
  auto v = videos.find(d.texture);
  // Replaced or removed meanwhile: this frame is of a video no longer shown.
  if (v == videos.end() || v->second.decoder != d.decoder) return;
  // No frame holds the scene now (frames are drawn one at a time, on the render thread): no copy
  // is made.
  if (scene.use_count() > 1) return;
  Scene& s = edit(lock, 0);
  if (d.texture >= int(s.textures.size())) return;
  Texture& tex = s.textures[std::size_t(d.texture)];
  tex.image = std::move(image);
  ++tex.version;
  v->second.shown = d.frame;
}

}  // namespace arealight::daemon
