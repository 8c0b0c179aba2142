// The settings table (renderer/settings.h) drives the render body, the stream query strings, the
// answers' settings and proto/schemas/settings.json: every setting is reachable by each, and a
// wrong value is refused naming its field.
#include <gtest/gtest.h>
#include <httplib.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>

#include "server/daemon/frame_request.h"
#include "support.h"

namespace arealight::test {
namespace {

using daemon::ApiError;

// A value of the setting other than its default, within its range.
json other_value(const SettingInfo& i) {
  const RenderSettings d;
  if (i.type == SettingInfo::Type::choice) {
    for (const std::string& c : i.choices)
      if (c != i.choice(d)) return c;
    return i.choice(d);
  }
  const double def = i.number(d);
  if (i.type == SettingInfo::Type::integer) return (long long)(def != i.max ? i.max : i.min);
  const double v = i.has_max ? 0.5 * (def + i.max) : def * 2.0 + 0.25;
  return v == def ? i.min : v;
}

// A value its type accepts but its range does not.
json out_of_range(const SettingInfo& i) {
  if (i.type == SettingInfo::Type::choice) return "no-such-" + i.name;
  if (i.type == SettingInfo::Type::integer) return (long long)i.max + 1;
  return i.has_max ? i.max + 1.0 : i.min - 1.0;
}

std::string text(const json& v) { return v.is_string() ? v.get<std::string>() : v.dump(); }

daemon::FrameRequest small_base() {
  daemon::FrameRequest base;
  base.settings.width = base.settings.height = 16;  // keeps every in-range value under the cost limit
  return base;
}

TEST(SettingsTable, RowsAreNamedOnceAndFlagsFollowTheNames) {
  std::set<std::string> names, flags;
  for (const SettingInfo& i : setting_table()) {
    EXPECT_TRUE(names.insert(i.name).second) << i.name;
    EXPECT_TRUE(flags.insert(i.flag).second) << i.flag;
    std::string flag = "--" + i.name;
    for (char& c : flag) c = c == '_' ? '-' : c;
    EXPECT_EQ(i.flag, flag);
    EXPECT_FALSE(i.help.empty()) << i.name;
    EXPECT_TRUE(i.valid(RenderSettings{})) << i.name << " default " << i.default_text();
    EXPECT_EQ(find_setting(i.name), &i);
    EXPECT_EQ(find_setting_flag(i.flag), &i);
  }
  // Every member of the settings object of an answer is a row, and only those.
  const json answer = daemon::settings_json(RenderSettings{});
  EXPECT_EQ(answer.size(), setting_table().size());
  for (const auto& [k, v] : answer.items()) EXPECT_NE(find_setting(k), nullptr) << k;
}

TEST(SettingsTable, SchemaFileIsTheTable) {
  std::ifstream f(AREALIGHT_SOURCE_DIR "/proto/schemas/settings.json");
  ASSERT_TRUE(f.good());
  const json file = json::parse(f);
  const nlohmann::ordered_json table = daemon::settings_schema();
  if (file != json::parse(table.dump())) {
    const std::string out = AREALIGHT_BINARY_DIR "/settings.schema.json";
    std::ofstream(out) << table.dump(2) << "\n";
    ADD_FAILURE() << "proto/schemas/settings.json differs from the settings table; the table's schema is in " << out
                  << " (copy it over the file if the table is right)";
  }
}

// The stream route's query parameters in the OpenAPI document: one per row, and the views.
TEST(SettingsTable, TheStreamQueryInTheContractIsTheTable) {
  std::ifstream f(AREALIGHT_SOURCE_DIR "/proto/openapi.json");
  ASSERT_TRUE(f.good());
  const json spec = json::parse(f);
  const json& params = spec["paths"]["/v1/scenes/{id}/paths/{path}/stream"]["parameters"];
  std::vector<std::string> settings;
  json views;
  for (const json& p : params) {
    if (p.value("description", "") == "render setting, as in settings.json") settings.push_back(p["name"]);
    if (p.value("name", "") == "view") views = p["schema"]["enum"];
  }
  std::vector<std::string> names;
  for (const SettingInfo& i : setting_table()) names.push_back(i.name);
  EXPECT_EQ(settings, names);
  EXPECT_EQ(views, json(view_names()));
}

// The README's table of settings: one row per setting, in the table's order, with its default.
TEST(SettingsTable, TheReadmeListsEverySettingWithItsDefault) {
  std::ifstream f(AREALIGHT_SOURCE_DIR "/README.md");
  ASSERT_TRUE(f.good());
  std::string line;
  bool in_table = false;
  std::vector<std::pair<std::string, std::string>> rows;
  while (std::getline(f, line)) {
    if (line.rfind("| setting | default | meaning |", 0) == 0) in_table = true;
    else if (in_table && line.rfind("| `", 0) == 0) {
      const std::size_t a = 3, b = line.find('`', a);
      const std::size_t c = line.find('|', b) + 1, d = line.find('|', c);
      std::string def = line.substr(c, d - c);
      def.erase(0, def.find_first_not_of(' '));
      def.erase(def.find_last_not_of(' ') + 1);
      rows.emplace_back(line.substr(a, b - a), def);
    } else if (in_table && line.rfind("| ---", 0) != 0) {
      break;
    }
  }
  std::vector<std::pair<std::string, std::string>> want;
  for (const SettingInfo& i : setting_table()) want.emplace_back(i.name, i.default_text());
  std::sort(rows.begin(), rows.end());
  std::sort(want.begin(), want.end());
  EXPECT_EQ(rows, want);
}

TEST(SettingsTable, EverySettingIsReachableByBodyAndQuery) {
  const daemon::Options limits;
  for (const SettingInfo& i : setting_table()) {
    SCOPED_TRACE(i.name);
    const json v = other_value(i);
    // The render body.
    const daemon::FrameRequest body = daemon::parse_frame_request({{"settings", {{i.name, v}}}}, small_base(), limits, nullptr);
    const json got = daemon::settings_json(body.settings)[i.name];
    if (v.is_number_float()) EXPECT_NEAR(got.get<double>(), v.get<double>(), 1e-6);
    else EXPECT_EQ(got, v);
    // The stream query string.
    httplib::Request req;
    req.params.emplace(i.name, text(v));
    const daemon::FrameRequest query = daemon::parse_frame_query(req, small_base(), limits);
    EXPECT_EQ(daemon::settings_json(query.settings), daemon::settings_json(body.settings));
    // Wrong values: out of range, and of the wrong type, each naming the field.
    for (const json& bad : {out_of_range(i), i.type == SettingInfo::Type::choice ? json(3) : json("lots")}) {
      try {
        daemon::parse_frame_request({{"settings", {{i.name, bad}}}}, small_base(), limits, nullptr);
        ADD_FAILURE() << bad << " accepted in the body";
      } catch (const ApiError& e) {
        EXPECT_EQ(e.status, 400);
        EXPECT_EQ(e.field, "settings." + i.name) << e.what();
      }
      httplib::Request q;
      q.params.emplace(i.name, text(bad));
      try {
        daemon::parse_frame_query(q, small_base(), limits);
        ADD_FAILURE() << bad << " accepted in the query";
      } catch (const ApiError& e) {
        EXPECT_EQ(e.field, "settings." + i.name) << e.what();
      }
    }
  }
}

}  // namespace
}  // namespace arealight::test
