// --store DIR: every uploaded scene kept on disk as its upload plus the edits made to it since
// (lights added, light textures and videos), so a restarted daemon, or another replica mounting
// the same directory, rebuilds the same scene. The layout:
//   DIR/lock                     flock'ed around every write, by every process sharing DIR
//   DIR/scenes/ID/meta.json      the scene: owner, ETag, its files, a summary for listings
//   DIR/scenes/ID/u-TAG-N        the upload's parts;  DIR/scenes/ID/op-TAG  one edit's body
// A file is written as NAME.tmp, fsync'ed and renamed; meta.json is renamed last, so a scene
// exists only once all of it is on disk: a crash mid-upload leaves no scene behind.
#pragma once

#include <cstddef>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace arealight::daemon {

// One part of an upload: the body of a single-file upload, or a multipart part.
struct UploadPart {
  std::string name;      // multipart field name ("body" for a single-file upload)
  std::string filename;  // multipart file name, may be empty
  std::string content;
};

struct Upload {
  std::string type;  // media type: model/gltf-binary, model/gltf+json or multipart/form-data
  std::vector<UploadPart> parts;
};

// An edit, replayed in order on the upload when the scene is loaded.
struct StoredOp {
  std::string kind;  // "light" (the POST .../lights body), "texture" (a light texture body),
                     // "path" (the POST .../paths body) or "node" (a node's placement)
  int light = -1;    // texture: the light's index
  std::string type;  // texture: the body's media type
  std::string file;
  std::string path;  // path: its id
  int node = -1;     // node: its index
};

struct StoredPart {
  std::string name, filename, file;
};

struct StoredMeta {
  std::string id;
  std::string owner;  // the creating client's token id (SHA-256 of its token); empty: everyone's
  std::string etag;   // changes with every write
  std::string type;
  std::vector<StoredPart> parts;
  std::vector<StoredOp> ops;
  nlohmann::json summary;  // the scene's JSON as last written, for listings of unloaded scenes
};

// Whether an If-Match header value ("*", or a list of quoted tags) matches `current` (nullopt:
// no such scene, which matches nothing).
bool if_match_holds(const std::string& header, const std::optional<std::string>& current);

class DiskStore {
 public:
  // `max_bytes`: the most the directory may hold (0: what the file system has room for); a write
  // past it, or one the file system has no room for, is 507.
  explicit DiskStore(std::string dir, std::size_t max_bytes = 0)
      : dir_(std::move(dir)), max_bytes_(max_bytes) {}
  ~DiskStore();
  DiskStore(const DiskStore&) = delete;
  DiskStore& operator=(const DiskStore&) = delete;

  // Creates the layout if missing and removes what an interrupted write left (scene folders
  // without meta.json, temporary and unreferenced files). False with `error` when unusable.
  bool open(std::string& error);
  const std::string& dir() const { return dir_; }

  // The scene's meta.json; nullopt when there is no such scene.
  std::optional<StoredMeta> meta(const std::string& id) const;
  std::vector<StoredMeta> list() const;
  // A file of the scene (an upload part or an op), whole.
  std::string read(const std::string& id, const std::string& file) const;

  // Writes (or replaces) a scene. `if_match`: the If-Match header, if given (StoreError stale
  // when it fails). Throws StoreError conflict when the id is another owner's. `replaced`: the
  // id existed. Every method throws StoreError (failed, store_full, invalid_id) on what the disk
  // refuses.
  StoredMeta write_scene(const std::string& id, const std::string& owner, const Upload& upload,
                         const std::optional<std::string>& if_match, const nlohmann::json& summary,
                         bool& replaced);
  // Appends an edit; a texture edit replaces an earlier one of the same light. Throws not_found
  // when the scene is gone, stale when `if_match` fails. `base`: the version the edit was made on;
  // `behind` tells whether the disk had moved past it (another replica's edit came first).
  StoredMeta append_op(const std::string& id, StoredOp op, const std::string& content,
                       const std::optional<std::string>& if_match, const nlohmann::json& summary,
                       const std::string& base, bool& behind);
  // False when there is no such scene; throws stale when `if_match` fails.
  bool remove(const std::string& id, const std::optional<std::string>& if_match);

  // Scenes and bytes on disk (every replica's: the directory is shared).
  std::size_t count() const;
  std::size_t bytes() const;

 private:
  std::string scene_dir(const std::string& id) const;
  void write_meta(const StoredMeta& m) const;
  // Removes files of the scene that `m` does not name.
  void sweep(const StoredMeta& m) const;
  // Throws store_full when `incoming` more bytes would pass max_bytes_.
  void check_room(std::size_t incoming) const;
  std::string dir_;
  std::size_t max_bytes_;
  int lock_fd_ = -1;
  mutable std::mutex mu_;  // flock is per open file: threads of this process take this too
};

}  // namespace arealight::daemon
