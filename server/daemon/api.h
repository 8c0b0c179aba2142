// The wire conventions shared by every handler: JSON error bodies and strict JSON readers that
// fail with a 400 naming the offending field.
#pragma once

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>

#include "server/daemon/store_error.h"

namespace httplib {
struct Request;
struct Response;
}

namespace arealight::daemon {

using nlohmann::json;

// Thrown by handlers and readers; the route wrapper turns it into the JSON error answer.
struct ApiError : std::runtime_error {
  ApiError(int status_, std::string code_, std::string message_, std::string field_ = {})
      : std::runtime_error(message_),
        status(status_),
        code(std::move(code_)),
        message(std::move(message_)),
        field(std::move(field_)) {}
  int status;
  std::string code;
  std::string message;
  std::string field;
};

// 503: the daemon is stopping and takes no more work.
[[noreturn]] inline void shutting_down() {
  throw ApiError(503, "unavailable", "the daemon is shutting down");
}

[[noreturn]] inline void bad_request(const std::string& field, const std::string& message) {
  throw ApiError(400, "invalid_argument", message, field);
}

// The answer to what the store refused: each kind's status and code.
ApiError http_error(const StoreError& e);

json error_json(const std::string& code, const std::string& message, const std::string& field);
void send_error(httplib::Response& res, const ApiError& e);
void send_json(httplib::Response& res, const json& body, int status = 200);
// The code used in error bodies for a status without a more specific one.
const char* default_error_code(int status);

// Parses a request body as a JSON object; an empty body is an empty object.
// Refuses JSON nested deeper than kMaxJsonDepth before parsing it.
json parse_json_object(const std::string& body);
// The request's body as a JSON object: 415 unless a non-empty body says application/json.
json parse_json_body(const httplib::Request& req);

// Strict readers: absent -> default / nullopt; present with the wrong type or range -> 400 naming
// `path` (the field as the client spelt it, e.g. "settings.vpls").
void reject_unknown(const json& obj, std::initializer_list<const char*> known,
                    const std::string& prefix = {});
void reject_unknown(const json& obj, const std::vector<const char*>& known, const std::string& prefix = {});
std::optional<double> opt_number(const json& obj, const char* key, const std::string& path);
std::optional<long long> opt_integer(const json& obj, const char* key, const std::string& path);
std::optional<std::string> opt_string(const json& obj, const char* key, const std::string& path);
std::optional<glm::vec3> opt_vec3(const json& obj, const char* key, const std::string& path);
std::optional<glm::vec2> opt_vec2(const json& obj, const char* key, const std::string& path);
// A quaternion as [x, y, z, w] (the glTF order).
std::optional<glm::quat> opt_quat(const json& obj, const char* key, const std::string& path);

json to_json(const glm::vec3& v);

}  // namespace arealight::daemon
