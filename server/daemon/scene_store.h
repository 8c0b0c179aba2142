// Scenes held by the daemon, with the camera paths, live sessions and light videos that hang off
// each, under one memory budget (scene bytes + GPU bytes), least recently used evicted first.
// What it refuses it throws as StoreError; the HTTP layer answers for it (http_error).
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <shared_mutex>
#include <string>
#include <vector>

#include "renderer/image/image.h"
#include "renderer/scene/camera_path.h"
#include "renderer/scene/camera_spec.h"
#include "renderer/scene/scene.h"
#include "renderer/settings.h"
#include "server/daemon/disk_store.h"
#include "server/daemon/store_error.h"
#include "server/daemon/video.h"

namespace arealight::daemon {

// A video playing on a light's emissive texture, frame chosen by scene time. The upload is kept
// and decoded on the render thread, one frame when the frame shown changes.
struct VideoTexture {
  std::shared_ptr<VideoDecoder> decoder;
  int shown = -1;  // frame currently in the texture
  int frames() const { return decoder ? decoder->frames() : 0; }
  double fps() const { return decoder ? decoder->fps() : 30.0; }
  // The frame shown at scene time `t` (looping; a negative time is the start). frames() > 0.
  int frame_at(double t) const;
  std::size_t bytes() const { return decoder ? decoder->bytes() : 0; }
};

// A camera path: keyframes, or a glTF animation moving one of the scene's cameras.
struct PathEntry {
  std::string id;
  std::optional<CameraPath> keys;
  glm::vec3 up{0.0f, 1.0f, 0.0f};
  int animation = -1;
  int camera = -1;  // the scene camera the animation moves
  float start = 0.0f;
  float duration = 0.0f;
};

// How a frame is asked for: the camera and the settings (width/height included).
struct FrameRequest {
  CameraSpec camera;
  RenderSettings settings;
  double time = 0.0;  // scene time (plays light videos)
};

// A live viewer: a frame is rendered whenever its view's version or the scene's content version
// moves. The view is read and changed only through view() and change(), each under the session's
// own lock, which nothing outside Session can take (as SceneEntry's edits take the entry's).
class Session {
 public:
  // What the viewer asks for, read and changed as one.
  struct View {
    FrameRequest request;
    // VPLs of a frame right after a change (0: off); still views then refine up to request's.
    int interactive_vpls = 0;
    // Node animations play by the session's scene time (request.time plus wall time since the
    // stream opened); false holds them at request.time (light videos play on).
    bool animate = true;
    std::uint64_t version = 1;  // moves with every change
  };

  Session() = default;
  explicit Session(View view) : view_(std::move(view)) {}

  std::string id;  // set by SceneEntry::add_session before the session is shared
  std::atomic<bool> closed{false};

  View view() const;
  // Runs `edit` on a copy of the view with the lock held; when it returns, the copy is the view
  // and its version moves (when it throws, nothing changed). Two clients' changes at once are
  // each kept: the second edits what the first left. Returns the view as changed.
  View change(const std::function<void(View&)>& edit);

 private:
  mutable std::mutex mu_;
  View view_;
};

// A rectangular area light to add (POST /v1/scenes/{id}/lights), validated; its texture decoded.
struct LightRequest {
  std::optional<std::string> name;
  glm::vec3 position{0.0f};
  glm::vec3 normal{0.0f, -1.0f, 0.0f};
  glm::vec3 up{0.0f, 0.0f, -1.0f};  // within the light's plane, unit length
  glm::vec2 size{1.0f};
  glm::vec3 color{1.0f};
  float strength = 1.0f;
  std::optional<Image> texture;
};

// A light texture decoded: an image, or a video opened with its first frame (on the texture
// until a frame asks for another).
struct LightTexture {
  std::optional<Image> image;
  VideoTexture video;
  Image first;
};

struct SceneEntry {
  std::string id;
  std::string owner;      // the token that created it (--tokens); empty: everyone's
  std::uint64_t uid = 0;  // unique for the process' life: keys the render thread's GPU copies
  // Guards the scene pointer and the maps below: edits hold it exclusively, metadata answers
  // shared, each for as long as it reads or writes; a frame only while it takes its snapshot.
  // Only this entry's methods (and SceneStore's) lock it.
  mutable std::shared_mutex mu;
  // Copy-on-write: the render thread draws from a snapshot() without the lock, so edits and
  // metadata requests do not wait for a frame. Read with `mu` held (read()); change only through
  // the edit methods.
  std::shared_ptr<Scene> scene = std::make_shared<Scene>();
  // Bytes of the snapshot a frame still draws from after an edit copied the scene (counted in the
  // budget until the frame lets go of it).
  std::atomic<std::size_t> frame_copy_bytes{0};
  mutable std::condition_variable_any frame_done;  // the render thread let go of its snapshot
  // Bumped when geometry or materials change (the GPU copy is rebuilt).
  std::uint64_t geometry_version = 1;
  std::map<int, VideoTexture> videos;  // by texture index
  std::map<std::string, PathEntry> paths;
  std::map<std::string, std::shared_ptr<Session>> sessions;
  // Bumped on every change a frame would show (textures, lights): live sessions re-render.
  std::atomic<std::uint64_t> content_version{1};
  std::atomic<std::size_t> cpu_bytes{0};
  std::atomic<std::size_t> gpu_bytes{0};  // the render thread's GPU copy and posed copy
  std::atomic<std::size_t> posed_bytes{0};  // of gpu_bytes, the posed copy's (moving geometry)
  // The CPU backend's copy (Embree's BVH, the textures' mips: cpu_scene_bytes), from its first
  // frame on the CPU backend; the render thread's.
  std::atomic<std::size_t> cpu_backend_bytes{0};
  std::atomic<bool> dropped{false};  // evicted, deleted or replaced
  std::uint64_t last_used = 0;       // store's clock, under the store's lock
  bool persisted = false;            // kept in --store (set before the entry is shared)
  std::string etag;  // this version's tag; under the store's lock (SceneStore::etag)
  // Edits of this entry being written to the store: its ETag on disk may be ahead meanwhile, and
  // the entry is no older than the disk (SceneStore::get keeps it).
  std::atomic<int> writes{0};
  // What the importer said about the upload (under `mu`): warnings and the extensions it ignored.
  std::vector<std::string> warnings;
  std::vector<std::string> ignored_extensions;

  // What the entry holds in the budget: the scene, its copies (GPU, posed, CPU backend) and the
  // snapshot a frame still draws from after an edit copied the scene.
  std::size_t held() const {
    return cpu_bytes + gpu_bytes + cpu_backend_bytes + frame_copy_bytes;
  }
  // Recounts cpu_bytes from the scene and videos; call with `mu` held.
  void recount_locked();

  // Reads: `f(*this)` with `mu` held shared, for as long as it runs (metadata answers).
  template <typename F>
  auto read(F&& f) const {
    std::shared_lock lock(mu);
    return f(*this);
  }
  // What a frame draws: a snapshot of the scene (release() it with `mu` not held) and the
  // geometry version it has.
  struct Snapshot {
    std::shared_ptr<const Scene> scene;
    std::uint64_t geometry_version = 0;
  };
  Snapshot snapshot() const;
  void release(std::shared_ptr<const Scene>& snapshot);

  // Edits of the scene. Each takes `mu` exclusively; copies the scene first when a frame draws
  // from it (if the copy fits in `budget`, else waits for the frame); moves the versions a frame
  // and the GPU copy go by; recounts the bytes; then calls `then` (the edit's record in --store,
  // the answer) with `mu` still held. The index is the light's or node's. Throws StoreError.
  using Then = std::function<void(const SceneEntry&, std::size_t index)>;
  // Throws too_many_lights at `max_lights`, over_budget past `budget`.
  void add_light(LightRequest light, int max_lights, std::size_t budget, const Then& then);
  // Light `key` (an index or a name) shows `texture`. Throws not_found, conflict (a light with no
  // material to texture), over_budget.
  void set_light_texture(const std::string& key, LightTexture texture, std::size_t budget,
                         const Then& then);
  // Node `key` (an index or a name) gets what `placement` reads against the scene as it is
  // (nullopt: its file's transform again). Throws not_found.
  using Placement = std::function<std::optional<NodeTransform>(const Scene&, std::size_t node)>;
  void place_node(const std::string& key, const Placement& placement, std::size_t budget,
                  const Then& then);
  // The index of light `key`, as set_light_texture finds it. Throws not_found.
  std::size_t light_index(const std::string& key) const;

  // Paths and sessions are the entry's, not the scene's: they edit it without a copy.
  // `parse` reads the path against the scene; it gets `id` (empty: a fresh one). Throws
  // too_many_paths.
  void add_path(const std::function<PathEntry(const Scene&)>& parse, int max_paths,
                const std::function<void(const PathEntry&)>& then, const std::string& id = {});
  PathEntry path(const std::string& id) const;  // throws not_found
  // Gives `s` a fresh id. Throws too_many_sessions.
  void add_session(const std::shared_ptr<Session>& s, int max_sessions);
  std::shared_ptr<Session> session(const std::string& id) const;  // throws not_found
  void remove_session(const std::string& id);

  // Light videos (the render thread): the frames due at scene time `t`, each decoded with no
  // lock held, then shown (unless the video was replaced meanwhile or a frame holds the scene).
  struct DueFrame {
    int texture;
    std::shared_ptr<VideoDecoder> decoder;
    int frame;
  };
  std::vector<DueFrame> due_video_frames(double t) const;
  void show_video_frame(const DueFrame& due, Image image);

 private:
  // The scene to change, with `lock` (on `mu`) held exclusively. When a frame is drawing from it,
  // it is copied first if the copy fits in `room` bytes; else this waits (releasing `lock`) for
  // the frame to let go of it.
  Scene& edit(std::unique_lock<std::shared_mutex>& lock, std::size_t room);
  // Throws over_budget when `extra` more bytes would take the entry past `budget`.
  void check_fits_locked(std::size_t extra, std::size_t budget) const;
};

// 22 URL-safe characters from 16 random bytes (getrandom): scene, path and session ids.
std::string random_id();

class SceneStore {
 public:
  // The client the calling thread serves (its --tokens token; empty without --tokens). Scenes
  // owned by another client are invisible to it: 404 as if absent.
  static void set_principal(const std::string& owner);
  static const std::string& principal();

  explicit SceneStore(std::size_t budget_bytes) : budget_(budget_bytes) {}

  // Builds a scene to store: the calling client owns it, a fresh ETag. Throws StoreError
  // over_budget when the scene alone exceeds the budget.
  std::shared_ptr<SceneEntry> make_entry(const std::string& id, Scene scene) const;
  // Adds or replaces `e->id`; sets `replaced` when it was in memory (leaves it set otherwise).
  // Without --store, `if_match` (an If-Match header) is checked here (stale); with it, DiskStore
  // checked it. Throws conflict when the id is another client's.
  void insert(const std::shared_ptr<SceneEntry>& e, bool& replaced,
              const std::optional<std::string>& if_match = std::nullopt);
  // make_entry + insert.
  std::shared_ptr<SceneEntry> put(const std::string& id, Scene scene, bool& replaced);
  // --store: scenes not in memory are loaded from `disk` by `loader` on first use, and a scene
  // another replica changed (its ETag on disk moved) is loaded again.
  using Loader = std::function<std::shared_ptr<SceneEntry>(const StoredMeta&)>;
  void attach(DiskStore* disk, Loader loader);
  DiskStore* disk() const { return disk_; }
  // A fresh id the server picks.
  std::string new_id();
  // Throws StoreError not_found (evicted when it was). Marks it used.
  std::shared_ptr<SceneEntry> get(const std::string& id);
  // Throws stale when `if_match` fails.
  bool remove(const std::string& id, const std::optional<std::string>& if_match = std::nullopt);
  // Drops `e` from memory only (a write to the store failed: the next use reloads it).
  void forget(const std::shared_ptr<SceneEntry>& e);
  // In memory, visible to the calling client.
  std::vector<std::shared_ptr<SceneEntry>> list() const;
  // With --store: every stored scene the calling client sees, with its entry when loaded at that
  // version (else null: answer from the summary), then the scenes only in memory (demo).
  struct Listed {
    std::optional<StoredMeta> meta;
    std::shared_ptr<SceneEntry> entry;
  };
  std::vector<Listed> list_all() const;
  std::string etag(const SceneEntry& e) const;
  void set_etag(SceneEntry& e, const std::string& etag);
  // Evicts least recently used scenes (never `keep`) until the budget holds.
  void enforce_budget(const std::string& keep);

  // The bytes `e` may still grow by within the budget on its own.
  std::size_t room(const SceneEntry& e) const;
  std::size_t budget() const { return budget_; }
  std::size_t bytes_held() const;
  // bytes_held by what holds them (SceneEntry's counts summed over the scenes in memory).
  struct Held {
    std::size_t scene = 0;         // the scenes (cpu_bytes): geometry, textures, videos, paths
    std::size_t gpu = 0;           // their GPU copies (gpu_bytes less the posed copies)
    std::size_t posed = 0;         // their posed copies (posed_bytes)
    std::size_t cpu_backend = 0;   // the CPU backend's Embree copies (cpu_backend_bytes)
    std::size_t frame_copies = 0;  // snapshots frames still draw from after an edit
    std::size_t total() const { return scene + gpu + posed + cpu_backend + frame_copies; }
  };
  Held held_by() const;
  std::size_t count() const;
  std::size_t evictions() const { return evictions_.load(); }

 private:
  void evict_locked(const std::string& keep);
  DiskStore* disk_ = nullptr;
  Loader loader_;
  mutable std::mutex mu_;
  std::size_t budget_;
  std::map<std::string, std::shared_ptr<SceneEntry>> scenes_;
  std::set<std::string> evicted_;
  std::uint64_t clock_ = 0;
  std::uint64_t next_uid_ = 1;
  std::atomic<std::size_t> evictions_{0};
};

}  // namespace arealight::daemon
