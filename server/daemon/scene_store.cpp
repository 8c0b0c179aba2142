#include "server/daemon/scene_store.h"

#include <sys/random.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <stdexcept>

#include "server/daemon/store_error.h"

namespace arealight::daemon {

std::string random_id() {
  // 16 bytes from the kernel's CSPRNG, base64url without padding: 22 characters, URL-safe.
  unsigned char bytes[16];
  for (std::size_t got = 0; got < sizeof bytes;) {
    const ssize_t n = getrandom(bytes + got, sizeof bytes - got, 0);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw std::runtime_error("getrandom failed");
    }
    got += std::size_t(n);
  }
  static const char* kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-_";
  std::string id;
  std::uint32_t acc = 0;
  int bits = 0;
  for (unsigned char b : bytes) {
    acc = (acc << 8) | b;
    bits += 8;
    while (bits >= 6) {
      bits -= 6;
      id += kAlphabet[(acc >> bits) & 63];
    }
  }
  if (bits > 0) id += kAlphabet[(acc << (6 - bits)) & 63];
  return id;
}

int VideoTexture::frame_at(double t) const {
  return int(std::fmod(std::floor(std::max(0.0, t) * fps()), double(frames())));
}

namespace {
thread_local std::string tl_principal;

bool visible(const SceneEntry& e) { return e.owner.empty() || e.owner == tl_principal; }

StoreError no_scene(const std::string& id) {
  return StoreError(StoreError::Kind::not_found, "no scene '" + id + "'", "id");
}
}  // namespace

void SceneStore::set_principal(const std::string& owner) { tl_principal = owner; }
const std::string& SceneStore::principal() { return tl_principal; }

std::shared_ptr<SceneEntry> SceneStore::make_entry(const std::string& id, Scene scene) const {
  auto entry = std::make_shared<SceneEntry>();
  entry->id = id;
  entry->owner = tl_principal;
  entry->etag = random_id();
  entry->scene = std::make_shared<Scene>(std::move(scene));
  entry->recount_locked();
  if (entry->cpu_bytes > budget_) {
    throw StoreError(StoreError::Kind::over_budget,
                     "the scene needs " + std::to_string(entry->cpu_bytes / (1024 * 1024)) +
                         " MB, more than the daemon's --max-scenes-mb budget");
  }
  return entry;
}

void SceneStore::insert(const std::shared_ptr<SceneEntry>& entry, bool& replaced,
                        const std::optional<std::string>& if_match) {
  const std::string& id = entry->id;
  std::lock_guard lock(mu_);
  auto it = scenes_.find(id);
  const bool present = it != scenes_.end();
  if (present && !visible(*it->second)) {
    throw StoreError(StoreError::Kind::conflict, "the scene id '" + id + "' is taken", "id");
  }
  if (if_match && !entry->persisted &&
      !if_match_holds(*if_match, present ? std::optional(it->second->etag) : std::nullopt)) {
    throw stale_version(present ? std::optional(it->second->etag) : std::nullopt);
  }
  replaced = replaced || present;  // with --store, the disk may have said so already
  entry->uid = next_uid_++;
  entry->last_used = ++clock_;
  if (present) {
    it->second->dropped = true;
    it->second = entry;
  } else {
    scenes_.emplace(id, entry);
  }
  evicted_.erase(id);
  evict_locked(id);
}

std::shared_ptr<SceneEntry> SceneStore::put(const std::string& id, Scene scene, bool& replaced) {
  auto entry = make_entry(id, std::move(scene));
  insert(entry, replaced);
  return entry;
}

void SceneStore::attach(DiskStore* disk, Loader loader) {
  std::lock_guard lock(mu_);
  disk_ = disk;
  loader_ = std::move(loader);
}

std::string SceneStore::new_id() {
  std::lock_guard lock(mu_);
  for (;;) {
    std::string id = random_id();
    if (!scenes_.count(id) && !evicted_.count(id) && !(disk_ && disk_->meta(id))) return id;
  }
}

std::shared_ptr<SceneEntry> SceneStore::get(const std::string& id) {
  std::optional<StoredMeta> stored;
  if (disk_) {
    // --store: the disk says which version is current (another replica may have written it).
    try {
      stored = disk_->meta(id);
    } catch (const StoreError&) {
      stored.reset();  // not a name the store can hold: no such scene there
    }
  }
  {
    std::lock_guard lock(mu_);
    auto it = scenes_.find(id);
    // Only in memory (the built-in demo, unless a stored scene took its id): as without a store.
    const bool memory_only = it != scenes_.end() && !it->second->persisted && !stored;
    if (!disk_ || memory_only) {
      if (it == scenes_.end() || !visible(*it->second)) {
        if (it == scenes_.end() && evicted_.count(id)) {
          throw StoreError(StoreError::Kind::evicted,
                           "scene '" + id +
                               "' was evicted to keep within the daemon's memory budget; upload "
                               "it again",
                           "id");
        }
        throw no_scene(id);
      }
      it->second->last_used = ++clock_;
      return it->second;
    }
  }
  if (!stored || (!stored->owner.empty() && stored->owner != tl_principal)) {
    std::lock_guard lock(mu_);
    auto it = scenes_.find(id);
    if (!stored && it != scenes_.end()) {  // deleted through another replica
      it->second->dropped = true;
      scenes_.erase(it);
    }
    throw no_scene(id);
  }
  {
    std::lock_guard lock(mu_);
    auto it = scenes_.find(id);
    if (it != scenes_.end() && (it->second->etag == stored->etag || it->second->writes > 0)) {
      it->second->last_used = ++clock_;
      return it->second;
    }
  }
  // Not in memory (a restart, an eviction, another replica's upload) or an older version.
  std::shared_ptr<SceneEntry> e = loader_(*stored);
  e->persisted = true;
  e->etag = stored->etag;
  e->owner = stored->owner;
  std::lock_guard lock(mu_);
  auto it = scenes_.find(id);
  if (it != scenes_.end() && it->second->etag == stored->etag) {  // another thread loaded it
    it->second->last_used = ++clock_;
    return it->second;
  }
  e->uid = next_uid_++;
  e->last_used = ++clock_;
  if (it != scenes_.end()) {
    it->second->dropped = true;
    it->second = e;
  } else {
    scenes_.emplace(id, e);
  }
  evict_locked(id);
  return e;
}

bool SceneStore::remove(const std::string& id, const std::optional<std::string>& if_match) {
  std::unique_lock lock(mu_);
  auto it = scenes_.find(id);
  if (it != scenes_.end() && !visible(*it->second)) return false;
  const bool memory_only = it != scenes_.end() && !it->second->persisted;
  if (!disk_ || memory_only) {
    if (it == scenes_.end()) return false;
    if (if_match && !if_match_holds(*if_match, it->second->etag)) {
      throw stale_version(it->second->etag);
    }
    it->second->dropped = true;
    scenes_.erase(it);
    return true;
  }
  lock.unlock();
  std::optional<StoredMeta> stored;
  try {
    stored = disk_->meta(id);
  } catch (const StoreError&) {
    return false;
  }
  if (!stored || (!stored->owner.empty() && stored->owner != tl_principal)) return false;
  const bool removed = disk_->remove(id, if_match);
  lock.lock();
  it = scenes_.find(id);
  if (it != scenes_.end()) {
    it->second->dropped = true;
    scenes_.erase(it);
  }
  return removed;
}

void SceneStore::forget(const std::shared_ptr<SceneEntry>& e) {
  std::lock_guard lock(mu_);
  auto it = scenes_.find(e->id);
  if (it != scenes_.end() && it->second == e) {
    e->dropped = true;
    scenes_.erase(it);
  }
}

std::string SceneStore::etag(const SceneEntry& e) const {
  std::lock_guard lock(mu_);
  return e.etag;
}

void SceneStore::set_etag(SceneEntry& e, const std::string& etag) {
  std::lock_guard lock(mu_);
  e.etag = etag;
}

std::vector<SceneStore::Listed> SceneStore::list_all() const {
  std::vector<Listed> out;
  std::vector<StoredMeta> stored;
  if (disk_) stored = disk_->list();
  std::lock_guard lock(mu_);
  std::set<std::string> listed;
  for (StoredMeta& m : stored) {
    if (!m.owner.empty() && m.owner != tl_principal) continue;
    std::shared_ptr<SceneEntry> e;
    auto it = scenes_.find(m.id);
    if (it != scenes_.end() && it->second->persisted && it->second->etag == m.etag) e = it->second;
    listed.insert(m.id);
    out.push_back({std::move(m), e});
  }
  for (const auto& [id, e] : scenes_) {
    if (!visible(*e) || listed.count(id) || (disk_ && e->persisted)) continue;
    out.push_back({std::nullopt, e});
  }
  return out;
}

std::vector<std::shared_ptr<SceneEntry>> SceneStore::list() const {
  std::lock_guard lock(mu_);
  std::vector<std::shared_ptr<SceneEntry>> out;
  for (const auto& [id, e] : scenes_)
    if (visible(*e)) out.push_back(e);
  return out;
}

void SceneStore::enforce_budget(const std::string& keep) {
  std::lock_guard lock(mu_);
  evict_locked(keep);
}

void SceneStore::evict_locked(const std::string& keep) {
  auto total = [&] {
    std::size_t n = 0;
    for (const auto& [id, e] : scenes_) n += e->held();
    return n;
  };
  while (total() > budget_) {
    auto victim = scenes_.end();
    for (auto it = scenes_.begin(); it != scenes_.end(); ++it) {
      if (it->first == keep) continue;
      if (victim == scenes_.end() || it->second->last_used < victim->second->last_used) victim = it;
    }
    if (victim == scenes_.end()) return;  // only `keep` is left: it fits alone (checked on put)
    victim->second->dropped = true;
    // A stored scene leaves memory only: its next use loads it again.
    if (!(disk_ && victim->second->persisted)) evicted_.insert(victim->first);
    scenes_.erase(victim);
    ++evictions_;
  }
}

std::size_t SceneStore::room(const SceneEntry& e) const {
  const std::size_t held = e.held();
  return budget_ > held ? budget_ - held : 0;
}

std::size_t SceneStore::bytes_held() const {
  std::lock_guard lock(mu_);
  std::size_t n = 0;
  for (const auto& [id, e] : scenes_) n += e->held();
  return n;
}

SceneStore::Held SceneStore::held_by() const {
  std::lock_guard lock(mu_);
  Held h;
  for (const auto& [id, e] : scenes_) {
    const std::size_t gpu = e->gpu_bytes, posed = std::min<std::size_t>(e->posed_bytes, gpu);
    h.scene += e->cpu_bytes;
    h.gpu += gpu - posed;
    h.posed += posed;
    h.cpu_backend += e->cpu_backend_bytes;
    h.frame_copies += e->frame_copy_bytes;
  }
  return h;
}

std::size_t SceneStore::count() const {
  std::lock_guard lock(mu_);
  return scenes_.size();
}

}  // namespace arealight::daemon
