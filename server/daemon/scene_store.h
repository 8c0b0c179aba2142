// Scenes held by the daemon, with the camera paths, live sessions and light videos that hang off
// each, under one memory budget (scene bytes + GPU bytes), least recently used evicted first.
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

// A live viewer: a frame is rendered whenever `version` or the scene's content version moves.
struct Session {
  std::string id;
  std::mutex mu;
  FrameRequest request;
  // VPLs of a frame right after a change (0: off); still views then refine up to request's.
  int interactive_vpls = 0;
  // Node animations play by the session's scene time (request.time plus wall time since the
  // stream opened); false holds them at request.time (light videos play on).
  bool animate = true;
  std::uint64_t version = 1;
  std::atomic<bool> closed{false};
};

struct SceneEntry {
  std::string id;
  std::string owner;      // the token that created it (--tokens); empty: everyone's
  std::uint64_t uid = 0;  // unique for the process' life: keys the render thread's GPU copies
  // Guards the scene pointer and the maps below: edits hold it exclusively, metadata answers
  // shared, each for as long as it reads or writes; a frame only while it takes its snapshot.
  std::shared_mutex mu;
  // Copy-on-write: the render thread draws from a snapshot (share()) without the lock, so edits
  // and metadata requests do not wait for a frame. Read with `mu` held; change only through
  // edit(), with `mu` held exclusively.
  std::shared_ptr<Scene> scene = std::make_shared<Scene>();
  // Bytes of the snapshot a frame still draws from after an edit copied the scene (counted in the
  // budget until the frame lets go of it).
  std::atomic<std::size_t> frame_copy_bytes{0};
  std::condition_variable_any frame_done;  // the render thread let go of its snapshot
  // Bumped when geometry or materials change (the GPU copy is rebuilt).
  std::uint64_t geometry_version = 1;
  std::map<int, VideoTexture> videos;  // by texture index
  std::map<std::string, PathEntry> paths;
  std::map<std::string, std::shared_ptr<Session>> sessions;
  // Bumped on every change a frame would show (textures, lights): live sessions re-render.
  std::atomic<std::uint64_t> content_version{1};
  std::atomic<std::size_t> cpu_bytes{0};
  std::atomic<std::size_t> gpu_bytes{0};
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

  // Recounts cpu_bytes from the scene and videos; call with `mu` held.
  void recount_locked();
  // The scene to change, with `lock` (on `mu`) held exclusively. When a frame is drawing from it,
  // it is copied first if the copy fits in `room` bytes; else this waits (releasing `lock`) for
  // the frame to let go of it.
  Scene& edit(std::unique_lock<std::shared_mutex>& lock, std::size_t room);
  // A snapshot for a frame: call with `mu` held; release() it with `mu` not held.
  std::shared_ptr<const Scene> share() const { return scene; }
  void release(std::shared_ptr<const Scene>& snapshot);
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

  // Builds a scene to store: the calling client owns it, a fresh ETag. Throws ApiError 413 when
  // the scene alone exceeds the budget.
  std::shared_ptr<SceneEntry> make_entry(const std::string& id, Scene scene) const;
  // Adds or replaces `e->id`; sets `replaced` when it was in memory (leaves it set otherwise).
  // Without --store, `if_match` (an If-Match header) is checked here (412); with it, DiskStore
  // checked it. Throws 409 when the id is another client's.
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
  // Throws ApiError 404 (saying so when it was evicted). Marks it used.
  std::shared_ptr<SceneEntry> get(const std::string& id);
  // Throws 412 when `if_match` fails.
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

  // Throws ApiError 413 when `e` with `extra` more bytes would exceed the budget on its own.
  void check_fits(const SceneEntry& e, std::size_t extra) const;
  // The bytes `e` may still grow by within the budget on its own.
  std::size_t room(const SceneEntry& e) const;
  std::size_t budget() const { return budget_; }
  std::size_t bytes_held() const;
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
