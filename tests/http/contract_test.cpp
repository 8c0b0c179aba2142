// The wire contract: the routes the daemon registers are exactly the OpenAPI document's, every
// schema it names exists, and its examples validate.
#include <gtest/gtest.h>

#include <set>

#include "server/daemon/daemon.h"
#include "support.h"

namespace arealight::test {
namespace {

const char* kProto = AREALIGHT_SOURCE_DIR "/proto";

std::string lower(std::string s) {
  for (char& ch : s) ch = char(std::tolower((unsigned char)ch));
  return s;
}

TEST(HttpContract, RegisteredRoutesEqualTheDocumentedPaths) {
  SchemaValidator v(kProto);
  const json& doc = v.load("openapi.json");
  ASSERT_FALSE(doc.is_discarded());
  std::set<std::string> documented, registered;
  for (auto p = doc["paths"].begin(); p != doc["paths"].end(); ++p) {
    for (auto m = p->begin(); m != p->end(); ++m) {
      if (m.key() != "parameters") documented.insert(lower(m.key()) + " " + p.key());
    }
  }
  for (const auto& r : daemon::route_table()) registered.insert(lower(r.method) + " " + r.path);
  EXPECT_EQ(registered, documented);
}

TEST(HttpContract, EverySchemaReferenceResolvesAndExamplesValidate) {
  SchemaValidator v(kProto);
  const json& doc = v.load("openapi.json");
  std::vector<std::string> refs;
  std::function<void(const json&)> walk = [&](const json& j) {
    if (j.is_object()) {
      if (j.contains("$ref") && j["$ref"].is_string() &&
          j["$ref"].get<std::string>().rfind("schemas/", 0) == 0) {
        refs.push_back(j["$ref"]);
      }
      for (const auto& [k, x] : j.items()) walk(x);
    } else if (j.is_array()) {
      for (const auto& x : j) walk(x);
    }
  };
  walk(doc);
  EXPECT_GT(refs.size(), 10u);
  for (const auto& r : refs) EXPECT_FALSE(v.load(r).is_discarded()) << r;
  int examples = 0;
  for (const auto& [path, item] : doc["paths"].items()) {
    for (const auto& [method, op] : item.items()) {
      if (!op.is_object() || !op.contains("requestBody")) continue;
      for (const auto& [type, media] : op["requestBody"]["content"].items()) {
        if (!media.contains("example")) continue;
        std::vector<std::string> errors;
        EXPECT_TRUE(v.validate(media["schema"]["$ref"], media["example"], errors))
            << method << " " << path << ": " << testing::PrintToString(errors);
        ++examples;
      }
    }
  }
  EXPECT_GE(examples, 4);
}

TEST(HttpContract, ValidatorRejectsWhatTheSchemasForbid) {
  SchemaValidator v(kProto);
  std::vector<std::string> errors;
  EXPECT_FALSE(v.validate("schemas/error.json", json{{"error", {{"code", "x"}}}}, errors));
  errors.clear();
  EXPECT_FALSE(
      v.validate("schemas/render_request.json", json{{"settings", {{"mode", "magic"}}}}, errors));
  errors.clear();
  EXPECT_FALSE(v.validate("schemas/render_request.json", json{{"unknown", 1}}, errors));
  errors.clear();
  EXPECT_TRUE(
      v.validate("schemas/render_request.json", json{{"camera", "default"}, {"width", 64}}, errors))
      << testing::PrintToString(errors);
}

TEST(HttpContract, EveryRouteAnswersOverHttp) {
  // Not one documented route falls through to the daemon's "no route" 404.
  DaemonProcess& d = shared_daemon();
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  for (const auto& r : daemon::route_table()) {
    std::string path = r.path;
    for (const auto& [k, val] : std::vector<std::pair<std::string, std::string>>{
             {"{id}", "demo"}, {"{light}", "0"}, {"{path}", "p404"}, {"{session}", "v404"},
             {"{node}", "n404"}}) {
      const auto at = path.find(k);
      if (at != std::string::npos) path.replace(at, k.size(), val);
    }
    const std::string m = r.method;
    if (m == "DELETE" && path == "/v1/scenes/demo") continue;  // the shared demo stays
    httplib::Result res = m == "GET"      ? c->Get(path.c_str())
                          : m == "DELETE" ? c->Delete(path.c_str())
                          : m == "PUT"    ? c->Put(path.c_str(), "{", "application/json")
                          : m == "PATCH"  ? c->Patch(path.c_str(), "{", "application/json")
                                          : c->Post(path.c_str(), "{", "application/json");
    ASSERT_TRUE(res) << m << " " << path;
    if (res->status == 404) {
      const json e = json::parse(res->body);
      EXPECT_EQ(e["error"]["message"].get<std::string>().find("no route"), std::string::npos)
          << m << " " << path;
    }
  }
}

}  // namespace
}  // namespace arealight::test
