// What the scene store (in memory and on disk) and a scene's own edits refuse, in their own
// terms. The HTTP layer gives each kind its status and error code in one place (http_error).
#pragma once

#include <optional>
#include <stdexcept>
#include <string>

namespace arealight::daemon {

struct StoreError : std::runtime_error {
  enum class Kind {
    not_found,          // no such scene, light, node, path or session (for this client)
    evicted,            // the scene was dropped to keep within the memory budget
    conflict,           // the id is another client's, or the edit does not apply to the scene
    stale,              // If-Match names another version than the one held
    over_budget,        // the scene would outgrow the memory budget on its own
    too_many_lights,    // the scene holds as many lights as one frame has VPLs
    too_many_paths,     // --max-paths
    too_many_sessions,  // --max-sessions
    invalid_id,         // not a name the store can hold
    store_full,         // --store is out of room (or of disk)
    failed,             // --store could not be read or written
  };
  StoreError(Kind kind_, const std::string& message_, std::string field_ = {})
      : std::runtime_error(message_), kind(kind_), message(message_), field(std::move(field_)) {}
  Kind kind;
  std::string message;
  std::string field;  // the request field at fault, if one is
};

// If-Match failed: `current` is the ETag held (none: there is no such scene to match).
inline StoreError stale_version(const std::optional<std::string>& current) {
  return StoreError(StoreError::Kind::stale,
                    current ? "the scene changed since that version (its ETag is now \"" +
                                  *current + "\")"
                            : "there is no such scene to match",
                    "If-Match");
}

}  // namespace arealight::daemon
