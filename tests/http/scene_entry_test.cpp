// A stored scene's own edits (SceneEntry) and the store's domain errors, without HTTP: each edit
// moves the versions a frame goes by, refuses what does not fit with a StoreError, and the HTTP
// layer's http_error gives each kind the status and code the API documents.
#include <gtest/gtest.h>

#include <stdexcept>
#include <thread>
#include <vector>

#include "renderer/scene/demo.h"
#include "server/daemon/api.h"
#include "server/daemon/scene_store.h"

namespace arealight::test {
namespace {

using daemon::SceneEntry;
using daemon::SceneStore;
using daemon::StoreError;

StoreError::Kind kind_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const StoreError& e) {
    return e.kind;
  }
  ADD_FAILURE() << "no StoreError";
  return StoreError::Kind::failed;
}

TEST(DaemonStore, LightEditsMoveTheVersionsAndRunThenUnderTheLock) {
  SceneStore store(std::size_t(512) << 20);
  auto e = store.make_entry("edits", make_demo_scene());
  const std::uint64_t geometry = e->geometry_version, content = e->content_version;
  const std::size_t lights = e->read([](const SceneEntry& x) { return x.scene->lights.size(); });
  std::size_t added = 0;
  daemon::LightRequest light;
  light.name = "panel";
  e->add_light(light, 64, store.budget(), [&](const SceneEntry& x, std::size_t index) {
    added = index;
    EXPECT_EQ(x.scene->lights[index].name, "panel");
  });
  EXPECT_EQ(added, lights);
  EXPECT_GT(e->geometry_version, geometry);
  EXPECT_GT(e->content_version, content);
  EXPECT_EQ(e->light_index("panel"), added);
  EXPECT_EQ(e->light_index(std::to_string(added)), added);

  // A texture on the new light: the content moves (live sessions render again).
  const std::uint64_t before = e->content_version;
  daemon::LightTexture texture;
  texture.image = Image::make_u8(8, 8);
  e->set_light_texture("panel", std::move(texture), store.budget(), nullptr);
  EXPECT_GT(e->content_version, before);

  EXPECT_EQ(kind_of([&] { e->light_index("no such light"); }), StoreError::Kind::not_found);
  EXPECT_EQ(kind_of([&] { e->add_light({}, int(lights) + 1, store.budget(), nullptr); }),
            StoreError::Kind::too_many_lights);
  daemon::LightRequest big;
  big.texture = Image::make_u8(1024, 1024);  // 4 MB of texture
  EXPECT_EQ(kind_of([&] { e->add_light(big, 64, std::size_t(1) << 20, nullptr); }),
            StoreError::Kind::over_budget);
  EXPECT_EQ(e->read([](const SceneEntry& x) { return x.scene->lights.size(); }), lights + 1)
      << "a refused edit changes nothing";
}

TEST(DaemonStore, PathsAndSessionsAreCountedAndFoundByTheEntry) {
  SceneStore store(std::size_t(512) << 20);
  auto e = store.make_entry("lists", make_demo_scene());
  auto parse = [](const Scene&) {
    daemon::PathEntry p;
    p.duration = 1.0f;
    return p;
  };
  std::string id;
  e->add_path(parse, 1, [&](const daemon::PathEntry& p) { id = p.id; });
  EXPECT_FALSE(id.empty());
  EXPECT_EQ(e->path(id).duration, 1.0f);
  EXPECT_EQ(kind_of([&] { e->add_path(parse, 1, nullptr); }), StoreError::Kind::too_many_paths);
  EXPECT_EQ(kind_of([&] { e->path("other"); }), StoreError::Kind::not_found);
  auto s = std::make_shared<daemon::Session>();
  e->add_session(s, 1);
  EXPECT_EQ(e->session(s->id), s);
  EXPECT_EQ(kind_of([&] { e->add_session(std::make_shared<daemon::Session>(), 1); }),
            StoreError::Kind::too_many_sessions);
  e->remove_session(s->id);
  EXPECT_EQ(kind_of([&] { e->session(s->id); }), StoreError::Kind::not_found);
}

// Nothing outside Session can lock it: its lock is no member a handler can name.
template <typename T>
concept LockableFromOutside = requires(T& t) { t.mu; } || requires(T& t) { t.mu_; };
static_assert(!LockableFromOutside<daemon::Session>, "only Session's own methods lock it");

// Clients changing one session at once (PUT .../camera from several viewers): each change reads
// the view as the one before left it, so none is lost, and each moves the version once.
TEST(DaemonStore, ConcurrentChangesOfOneSessionAreEachKept) {
  daemon::Session s;
  constexpr int kThreads = 4, kChanges = 300;
  std::vector<std::thread> clients;
  for (int i = 0; i < kThreads; ++i) {
    clients.emplace_back([&, i] {
      for (int k = 0; k < kChanges; ++k) {
        s.change([&](daemon::Session::View& v) {
          const int vpls = v.interactive_vpls;
          const double time = v.request.time;
          std::this_thread::yield();  // a read and its write far apart: a race would show
          if (i % 2 == 0) {
            v.interactive_vpls = vpls + 1;
          } else {
            v.request.time = time + 1.0;
          }
        });
        const daemon::Session::View seen = s.view();
        EXPECT_GE(seen.version, std::uint64_t(k + 2));
      }
    });
  }
  for (std::thread& t : clients) t.join();
  const daemon::Session::View v = s.view();
  EXPECT_EQ(v.interactive_vpls, kThreads / 2 * kChanges);
  EXPECT_EQ(v.request.time, double(kThreads / 2 * kChanges));
  EXPECT_EQ(v.version, std::uint64_t(1 + kThreads * kChanges));
  // A change that fails (a body the parser refuses) leaves the view as it was.
  EXPECT_THROW(s.change([](daemon::Session::View& w) {
    w.interactive_vpls = -1;
    throw std::invalid_argument("refused");
  }),
               std::invalid_argument);
  EXPECT_EQ(s.view().interactive_vpls, v.interactive_vpls);
  EXPECT_EQ(s.view().version, v.version);
}

TEST(DaemonStore, TheStoreSaysNotFoundEvictedConflictAndStaleInItsOwnTerms) {
  SceneStore store(std::size_t(512) << 20);
  EXPECT_EQ(kind_of([&] { store.get("absent"); }), StoreError::Kind::not_found);
  bool replaced = false;
  SceneStore::set_principal("alice");  // alice's scene: bob does not see it
  store.put("mine", make_demo_scene(), replaced);
  EXPECT_EQ(kind_of([&] { store.remove("mine", std::string("\"not-its-etag\"")); }),
            StoreError::Kind::stale);
  SceneStore::set_principal("bob");
  EXPECT_EQ(kind_of([&] { store.get("mine"); }), StoreError::Kind::not_found);
  EXPECT_EQ(kind_of([&] { store.put("mine", make_demo_scene(), replaced); }),
            StoreError::Kind::conflict);
  SceneStore::set_principal("");
  // Room for one demo scene, not two: the older one is evicted, and said so.
  const std::size_t one = store.make_entry("probe", make_demo_scene())->cpu_bytes;
  SceneStore small(one + one / 2);
  small.put("first", make_demo_scene(), replaced);
  small.put("second", make_demo_scene(), replaced);
  EXPECT_EQ(kind_of([&] { small.get("first"); }), StoreError::Kind::evicted);
  EXPECT_EQ(small.get("second")->id, "second");
  SceneStore tiny(std::size_t(1) << 10);
  EXPECT_EQ(kind_of([&] { tiny.make_entry("big", make_demo_scene()); }),
            StoreError::Kind::over_budget);
}

TEST(DaemonStore, HttpErrorGivesEachKindItsStatusAndCode) {
  using Kind = StoreError::Kind;
  const struct {
    Kind kind;
    int status;
    const char* code;
  } table[] = {
      {Kind::not_found, 404, "not_found"},
      {Kind::evicted, 404, "evicted"},
      {Kind::conflict, 409, "conflict"},
      {Kind::stale, 412, "precondition_failed"},
      {Kind::over_budget, 413, "payload_too_large"},
      {Kind::too_many_lights, 429, "too_many_lights"},
      {Kind::too_many_paths, 429, "too_many_paths"},
      {Kind::too_many_sessions, 429, "too_many_sessions"},
      {Kind::invalid_id, 400, "invalid_argument"},
      {Kind::store_full, 507, "insufficient_storage"},
      {Kind::failed, 500, "store_failed"},
  };
  for (const auto& row : table) {
    const daemon::ApiError a = daemon::http_error(StoreError(row.kind, "what went wrong", "field"));
    EXPECT_EQ(a.status, row.status) << row.code;
    EXPECT_EQ(a.code, row.code);
    EXPECT_EQ(a.message, "what went wrong");
    EXPECT_EQ(a.field, "field");
  }
  const StoreError stale = daemon::stale_version(std::string("abc"));
  EXPECT_EQ(stale.field, "If-Match");
  EXPECT_NE(stale.message.find("its ETag is now \"abc\""), std::string::npos);
  EXPECT_EQ(daemon::stale_version(std::nullopt).message, "there is no such scene to match");
}

}  // namespace
}  // namespace arealight::test
