#include "server/daemon/api.h"

#include <httplib.h>

#include <cctype>
#include <cmath>

#include "renderer/scene/json_depth.h"

namespace arealight::daemon {

json error_json(const std::string& code, const std::string& message, const std::string& field) {
  json e = {{"code", code}, {"message", message}};
  e["field"] = field.empty() ? json(nullptr) : json(field);
  return {{"error", e}};
}

ApiError http_error(const StoreError& e) {
  using Kind = StoreError::Kind;
  switch (e.kind) {
    case Kind::not_found: return ApiError(404, "not_found", e.message, e.field);
    case Kind::evicted: return ApiError(404, "evicted", e.message, e.field);
    case Kind::conflict: return ApiError(409, "conflict", e.message, e.field);
    case Kind::stale: return ApiError(412, "precondition_failed", e.message, e.field);
    case Kind::over_budget: return ApiError(413, "payload_too_large", e.message, e.field);
    case Kind::too_many_lights: return ApiError(429, "too_many_lights", e.message, e.field);
    case Kind::too_many_paths: return ApiError(429, "too_many_paths", e.message, e.field);
    case Kind::too_many_sessions: return ApiError(429, "too_many_sessions", e.message, e.field);
    case Kind::invalid_id: return ApiError(400, "invalid_argument", e.message, e.field);
    case Kind::store_full: return ApiError(507, "insufficient_storage", e.message, e.field);
    case Kind::failed: break;
  }
  return ApiError(500, "store_failed", e.message, e.field);
}

void send_json(httplib::Response& res, const json& body, int status) {
  res.status = status;
  // Replace invalid UTF-8 (a client's own bytes echoed back) instead of throwing.
  res.set_content(body.dump(-1, ' ', false, json::error_handler_t::replace), "application/json");
}

void send_error(httplib::Response& res, const ApiError& e) {
  send_json(res, error_json(e.code, e.message, e.field), e.status);
}

const char* default_error_code(int status) {
  switch (status) {
    case 400:
      return "invalid_argument";
    case 401:
      return "unauthenticated";
    case 404:
      return "not_found";
    case 405:
      return "method_not_allowed";
    case 409:
      return "conflict";
    case 413:
      return "payload_too_large";
    case 415:
      return "unsupported_media_type";
    case 429:
      return "queue_full";
    case 503:
      return "unavailable";
    default:
      return status >= 500 ? "internal" : "error";
  }
}

json parse_json_object(const std::string& body) {
  if (body.find_first_not_of(" \t\r\n") == std::string::npos) return json::object();
  if (json_depth(body.data(), body.size()) > kMaxJsonDepth) {
    bad_request("", "the body nests JSON deeper than " + std::to_string(kMaxJsonDepth) + " levels");
  }
  json j = json::parse(body, nullptr, false);
  if (j.is_discarded()) bad_request("", "the body is not valid JSON");
  if (!j.is_object()) bad_request("", "the body must be a JSON object");
  return j;
}

json parse_json_body(const httplib::Request& req) {
  if (req.body.find_first_not_of(" \t\r\n") != std::string::npos) {
    // A cross-site page may send text/plain (or no type) without a preflight: JSON must say so.
    std::string type = req.get_header_value("Content-Type");
    type = type.substr(0, type.find(';'));
    while (!type.empty() && type.back() == ' ') type.pop_back();
    for (char& c : type) c = char(std::tolower((unsigned char)c));
    if (type != "application/json") {
      throw ApiError(415, "unsupported_media_type",
                     "a JSON body needs Content-Type: application/json, not '" + type + "'",
                     "Content-Type");
    }
  }
  return parse_json_object(req.body);
}

namespace {

std::string join(const std::string& prefix, const std::string& key) {
  return prefix.empty() ? key : prefix + "." + key;
}

float finite(const json& v, const std::string& path) {
  if (!v.is_number()) bad_request(path, path + " must be a number");
  const double d = v.get<double>();
  if (!std::isfinite(d) || std::abs(d) > 1e30) bad_request(path, path + " must be a finite number");
  return float(d);
}

}  // namespace

void reject_unknown(const json& obj, std::initializer_list<const char*> known,
                    const std::string& prefix) {
  reject_unknown(obj, std::vector<const char*>(known), prefix);
}

void reject_unknown(const json& obj, const std::vector<const char*>& known, const std::string& prefix) {
  for (auto it = obj.begin(); it != obj.end(); ++it) {
    bool ok = false;
    for (const char* k : known) ok = ok || it.key() == k;
    if (!ok) bad_request(join(prefix, it.key()), "unknown field '" + join(prefix, it.key()) + "'");
  }
}

std::optional<double> opt_number(const json& obj, const char* key, const std::string& path) {
  auto it = obj.find(key);
  if (it == obj.end() || it->is_null()) return std::nullopt;
  return double(finite(*it, path));
}

std::optional<long long> opt_integer(const json& obj, const char* key, const std::string& path) {
  auto it = obj.find(key);
  if (it == obj.end() || it->is_null()) return std::nullopt;
  if (it->is_number_integer()) return it->get<long long>();
  if (it->is_number_float()) {
    const double d = it->get<double>();
    if (std::isfinite(d) && d == std::floor(d) && std::abs(d) < 1e15) return (long long)d;
  }
  bad_request(path, path + " must be an integer");
}

std::optional<std::string> opt_string(const json& obj, const char* key, const std::string& path) {
  auto it = obj.find(key);
  if (it == obj.end() || it->is_null()) return std::nullopt;
  if (!it->is_string()) bad_request(path, path + " must be a string");
  return it->get<std::string>();
}

namespace {
template <int N>
std::optional<glm::vec<N, float>> opt_vec(const json& obj, const char* key,
                                          const std::string& path) {
  auto it = obj.find(key);
  if (it == obj.end() || it->is_null()) return std::nullopt;
  if (!it->is_array() || it->size() != N) {
    bad_request(path, path + " must be an array of " + std::to_string(N) + " numbers");
  }
  glm::vec<N, float> v;
  for (int i = 0; i < N; ++i) v[i] = finite((*it)[std::size_t(i)], path);
  return v;
}
}  // namespace

std::optional<glm::vec3> opt_vec3(const json& obj, const char* key, const std::string& path) {
  return opt_vec<3>(obj, key, path);
}
std::optional<glm::vec2> opt_vec2(const json& obj, const char* key, const std::string& path) {
  return opt_vec<2>(obj, key, path);
}
std::optional<glm::quat> opt_quat(const json& obj, const char* key, const std::string& path) {
  auto v = opt_vec<4>(obj, key, path);
  if (!v) return std::nullopt;
  if (glm::length(*v) < 1e-6f) bad_request(path, path + " must be a non-zero quaternion");
  return glm::normalize(glm::quat((*v).w, (*v).x, (*v).y, (*v).z));
}

json to_json(const glm::vec3& v) { return json::array({v.x, v.y, v.z}); }

}  // namespace arealight::daemon
