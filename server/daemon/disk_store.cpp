#include "server/daemon/disk_store.h"

#include <dirent.h>
#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <set>

#include <nlohmann/json.hpp>

#include "server/daemon/scene_store.h"
#include "server/daemon/store_error.h"

namespace arealight::daemon {

using nlohmann::json;

namespace {

// meta.json is small; an upload part is bounded by --max-upload-mb, but a store shared with a
// daemon of a larger limit may hold more: this only guards against a corrupt size.
constexpr std::size_t kMaxMetaBytes = 64 << 20;

[[noreturn]] void io_error(const std::string& what) {
  if (errno == ENOSPC || errno == EDQUOT) {
    throw StoreError(StoreError::Kind::store_full,
                     "the scene store is full: " + what + ": " + std::strerror(errno));
  }
  throw StoreError(StoreError::Kind::failed,
                   "the scene store failed: " + what + ": " + std::strerror(errno));
}

bool safe_name(const std::string& s) {
  if (s.empty() || s.size() > 128 || s[0] == '.') return false;
  for (unsigned char c : s)
    if (!(std::isalnum(c) || c == '-' || c == '_' || c == '.')) return false;
  return true;
}

void fsync_dir(const std::string& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd < 0) io_error("open " + dir);
  ::fsync(fd);
  ::close(fd);
}

// NAME.tmp, written whole and fsync'ed, then renamed over NAME: readers see all or nothing.
void write_atomic(const std::string& dir, const std::string& name, const std::string& data) {
  const std::string path = dir + "/" + name, tmp = path + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) io_error("create " + tmp);
  std::size_t done = 0;
  while (done < data.size()) {
    const ssize_t n = ::write(fd, data.data() + done, data.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int saved = errno;
      ::close(fd);
      ::unlink(tmp.c_str());
      errno = saved;
      io_error("write " + tmp);
    }
    done += std::size_t(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    ::unlink(tmp.c_str());
    io_error("fsync " + tmp);
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    ::unlink(tmp.c_str());
    io_error("rename " + tmp);
  }
  fsync_dir(dir);
}

bool read_whole(const std::string& path, std::string& out, std::size_t limit) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return false;
  struct stat st {};
  if (::fstat(fd, &st) != 0 || std::size_t(st.st_size) > limit) {
    ::close(fd);
    return false;
  }
  out.resize(std::size_t(st.st_size));
  std::size_t done = 0;
  while (done < out.size()) {
    const ssize_t n = ::read(fd, out.data() + done, out.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    done += std::size_t(n);
  }
  ::close(fd);
  out.resize(done);
  return true;
}

std::vector<std::string> entries(const std::string& dir) {
  std::vector<std::string> out;
  DIR* d = ::opendir(dir.c_str());
  if (!d) return out;
  while (dirent* e = ::readdir(d)) {
    const std::string name = e->d_name;
    if (name != "." && name != "..") out.push_back(name);
  }
  ::closedir(d);
  return out;
}

void remove_tree(const std::string& dir) {
  for (const std::string& name : entries(dir)) ::unlink((dir + "/" + name).c_str());
  ::rmdir(dir.c_str());
}

std::optional<StoredMeta> parse_meta(const std::string& text) {
  const json j = json::parse(text, nullptr, false);
  if (!j.is_object() || !j.contains("id") || !j.contains("etag")) return std::nullopt;
  try {
    StoredMeta m;
    m.id = j.at("id").get<std::string>();
    m.owner = j.value("owner", "");
    m.etag = j.at("etag").get<std::string>();
    m.type = j.at("type").get<std::string>();
    for (const json& p : j.at("parts"))
      m.parts.push_back({p.at("name").get<std::string>(), p.value("filename", ""),
                         p.at("file").get<std::string>()});
    for (const json& o : j.at("ops"))
      m.ops.push_back({o.at("kind").get<std::string>(), o.value("light", -1), o.value("type", ""),
                       o.at("file").get<std::string>(), o.value("path", ""), o.value("node", -1)});
    m.summary = j.value("summary", json::object());
    return m;
  } catch (const json::exception&) {
    return std::nullopt;
  }
}

json meta_json(const StoredMeta& m) {
  json parts = json::array(), ops = json::array();
  for (const StoredPart& p : m.parts)
    parts.push_back({{"name", p.name}, {"filename", p.filename}, {"file", p.file}});
  for (const StoredOp& o : m.ops) {
    json oj = {{"kind", o.kind}, {"file", o.file}};
    if (o.kind == "texture") {
      oj["light"] = o.light;
      oj["type"] = o.type;
    }
    if (o.kind == "path") oj["path"] = o.path;
    if (o.kind == "node") oj["node"] = o.node;
    ops.push_back(oj);
  }
  return {{"id", m.id},     {"owner", m.owner}, {"etag", m.etag},      {"type", m.type},
          {"parts", parts}, {"ops", ops},       {"summary", m.summary}};
}

// The cross-process lock around one write (flock), and this process' threads (the mutex).
class WriteLock {
 public:
  WriteLock(std::mutex& mu, int fd) : lock_(mu), fd_(fd) {
    while (::flock(fd_, LOCK_EX) != 0) {
      if (errno != EINTR) io_error("lock");
    }
  }
  ~WriteLock() { ::flock(fd_, LOCK_UN); }

 private:
  std::lock_guard<std::mutex> lock_;
  int fd_;
};

void check_if_match(const std::optional<std::string>& if_match,
                    const std::optional<StoredMeta>& current) {
  if (if_match &&
      !if_match_holds(*if_match, current ? std::optional(current->etag) : std::nullopt)) {
    throw stale_version(current ? std::optional(current->etag) : std::nullopt);
  }
}

}  // namespace

bool if_match_holds(const std::string& header, const std::optional<std::string>& current) {
  if (!current) return false;
  std::size_t i = 0;
  while (i < header.size()) {
    while (i < header.size() && (header[i] == ' ' || header[i] == ',' || header[i] == '\t')) ++i;
    if (i >= header.size()) break;
    if (header[i] == '*') return true;
    // Weak tags (W/"...") never match: If-Match compares strongly.
    const bool weak = header.compare(i, 2, "W/") == 0;
    if (weak) i += 2;
    if (i >= header.size() || header[i] != '"') return false;
    const std::size_t end = header.find('"', i + 1);
    if (end == std::string::npos) return false;
    if (!weak && header.compare(i + 1, end - i - 1, *current) == 0) return true;
    i = end + 1;
  }
  return false;
}

DiskStore::~DiskStore() {
  if (lock_fd_ >= 0) ::close(lock_fd_);
}

std::string DiskStore::scene_dir(const std::string& id) const {
  if (!safe_name(id))
    throw StoreError(StoreError::Kind::invalid_id,
                     "a stored scene id is 1-64 of A-Z a-z 0-9 . _ - (no leading .)", "id");
  return dir_ + "/scenes/" + id;
}

bool DiskStore::open(std::string& error) {
  for (const std::string& d : {dir_, dir_ + "/scenes"}) {
    if (::mkdir(d.c_str(), 0755) != 0 && errno != EEXIST) {
      error = "--store: cannot create " + d + ": " + std::strerror(errno);
      return false;
    }
  }
  lock_fd_ = ::open((dir_ + "/lock").c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (lock_fd_ < 0) {
    error = "--store: cannot open " + dir_ + "/lock: " + std::strerror(errno);
    return false;
  }
  try {
    WriteLock lock(mu_, lock_fd_);
    for (const std::string& id : entries(dir_ + "/scenes")) {
      const std::string sd = dir_ + "/scenes/" + id;
      std::string text;
      std::optional<StoredMeta> m;
      if (read_whole(sd + "/meta.json", text, kMaxMetaBytes)) m = parse_meta(text);
      if (!m || m->id != id) {
        // Nothing names these files: an upload that did not finish, or a removal cut short.
        if (!read_whole(sd + "/meta.json", text, kMaxMetaBytes)) remove_tree(sd);
        continue;
      }
      sweep(*m);
    }
  } catch (const StoreError& e) {
    error = e.message;
    return false;
  }
  return true;
}

std::optional<StoredMeta> DiskStore::meta(const std::string& id) const {
  std::string text;
  if (!read_whole(scene_dir(id) + "/meta.json", text, kMaxMetaBytes)) return std::nullopt;
  auto m = parse_meta(text);
  if (m && m->id != id) return std::nullopt;
  return m;
}

std::vector<StoredMeta> DiskStore::list() const {
  std::vector<StoredMeta> out;
  for (const std::string& id : entries(dir_ + "/scenes")) {
    if (!safe_name(id)) continue;
    if (auto m = meta(id)) out.push_back(std::move(*m));
  }
  return out;
}

std::string DiskStore::read(const std::string& id, const std::string& file) const {
  if (!safe_name(file)) throw StoreError(StoreError::Kind::failed, "the scene store names a bad file");
  std::string out;
  if (!read_whole(scene_dir(id) + "/" + file, out, std::size_t(1) << 40)) {
    throw StoreError(StoreError::Kind::failed,
                     "the scene store lacks " + id + "/" + file + ": " + std::strerror(errno));
  }
  return out;
}

void DiskStore::write_meta(const StoredMeta& m) const {
  write_atomic(scene_dir(m.id), "meta.json",
               meta_json(m).dump(-1, ' ', false, json::error_handler_t::replace));
}

void DiskStore::sweep(const StoredMeta& m) const {
  std::set<std::string> keep = {"meta.json"};
  for (const StoredPart& p : m.parts) keep.insert(p.file);
  for (const StoredOp& o : m.ops) keep.insert(o.file);
  const std::string sd = scene_dir(m.id);
  for (const std::string& name : entries(sd))
    if (!keep.count(name)) ::unlink((sd + "/" + name).c_str());
}

void DiskStore::check_room(std::size_t incoming) const {
  if (max_bytes_ == 0) return;
  const std::size_t held = bytes();
  if (held + incoming > max_bytes_) {
    throw StoreError(StoreError::Kind::store_full,
                     "the scene store holds " + std::to_string(held >> 20) + " MB; " +
                       std::to_string((incoming + (1 << 20) - 1) >> 20) +
                       " MB more would pass its --max-store-mb " +
                       std::to_string(max_bytes_ >> 20));
  }
}

StoredMeta DiskStore::write_scene(const std::string& id, const std::string& owner,
                                  const Upload& upload, const std::optional<std::string>& if_match,
                                  const json& summary, bool& replaced) {
  const std::string sd = scene_dir(id);
  WriteLock lock(mu_, lock_fd_);
  const std::optional<StoredMeta> current = meta(id);
  replaced = current.has_value();
  if (current && !current->owner.empty() && current->owner != owner) {
    throw StoreError(StoreError::Kind::conflict, "the scene id '" + id + "' is taken", "id");
  }
  check_if_match(if_match, current);
  std::size_t incoming = 0;
  for (const UploadPart& p : upload.parts) incoming += p.content.size();
  check_room(incoming);
  if (::mkdir(sd.c_str(), 0755) != 0 && errno != EEXIST) io_error("mkdir " + sd);
  StoredMeta m;
  m.id = id;
  m.owner = owner;
  m.etag = random_id();
  m.type = upload.type;
  m.summary = summary;
  try {
    for (std::size_t i = 0; i < upload.parts.size(); ++i) {
      const UploadPart& p = upload.parts[i];
      StoredPart sp{p.name, p.filename, "u-" + m.etag + "-" + std::to_string(i)};
      write_atomic(sd, sp.file, p.content);
      m.parts.push_back(std::move(sp));
    }
    write_meta(m);  // the moment the new scene exists
  } catch (...) {
    // The scene as it was stays; of a new one nothing stays (open() would clear it anyway).
    if (current) {
      sweep(*current);
    } else {
      remove_tree(sd);
    }
    throw;
  }
  sweep(m);
  return m;
}

StoredMeta DiskStore::append_op(const std::string& id, StoredOp op, const std::string& content,
                                const std::optional<std::string>& if_match, const json& summary,
                                const std::string& base, bool& behind) {
  const std::string sd = scene_dir(id);
  WriteLock lock(mu_, lock_fd_);
  std::optional<StoredMeta> current = meta(id);
  if (!current) throw StoreError(StoreError::Kind::not_found, "no scene '" + id + "'", "id");
  check_if_match(if_match, current);
  check_room(content.size());
  behind = current->etag != base;
  StoredMeta m = std::move(*current);
  m.etag = random_id();
  m.summary = summary;
  op.file = "op-" + m.etag;
  write_atomic(sd, op.file, content);
  if (op.kind == "texture") {
    // Only the last texture of a light shows: the earlier ones need not be kept or replayed.
    std::erase_if(m.ops,
                  [&](const StoredOp& o) { return o.kind == "texture" && o.light == op.light; });
  }
  if (op.kind == "node") {
    // A node op holds the node's whole placement: only its last one counts.
    std::erase_if(m.ops, [&](const StoredOp& o) { return o.kind == "node" && o.node == op.node; });
  }
  m.ops.push_back(std::move(op));
  write_meta(m);
  sweep(m);
  return m;
}

bool DiskStore::remove(const std::string& id, const std::optional<std::string>& if_match) {
  const std::string sd = scene_dir(id);
  WriteLock lock(mu_, lock_fd_);
  const std::optional<StoredMeta> current = meta(id);
  if (!current) return false;
  check_if_match(if_match, current);
  // Without meta.json the scene is gone, whatever of the rest a crash leaves (open() clears it).
  if (::unlink((sd + "/meta.json").c_str()) != 0) io_error("unlink " + sd + "/meta.json");
  fsync_dir(sd);
  remove_tree(sd);
  return true;
}

std::size_t DiskStore::count() const { return list().size(); }

std::size_t DiskStore::bytes() const {
  std::size_t n = 0;
  for (const std::string& id : entries(dir_ + "/scenes")) {
    const std::string sd = dir_ + "/scenes/" + id;
    for (const std::string& name : entries(sd)) {
      struct stat st {};
      if (::stat((sd + "/" + name).c_str(), &st) == 0) n += std::size_t(st.st_size);
    }
  }
  return n;
}

}  // namespace arealight::daemon
