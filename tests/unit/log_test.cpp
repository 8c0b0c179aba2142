// renderer/log's JSON lines: whatever bytes a message or field holds, the line parses and keeps
// what can be kept.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <thread>

#include "renderer/log.h"

namespace arealight {
namespace {

using nlohmann::json;

TEST(Log, JsonLineParsesWithItsFieldsWhateverTheBytes) {
  const std::string odd = std::string("a\nb\"c\\d\x01\x7f") + "\xff\xfe" + "\xc3\xa9" +  // é
                          "\xed\xa0\x80" +                                             // surrogate
                          "\xe2\x82";                                                  // cut short
  const std::string line = log_json_line("2026-01-01T00:00:00.000Z", LogLevel::warn, odd,
                                         {{"path", odd}, log_number("status", 404),
                                          log_number("ms", 1.25), log_number("bad", std::nan(""))},
                                         "id-1");
  EXPECT_EQ(line.find('\n'), std::string::npos);
  const json j = json::parse(line, nullptr, false);
  ASSERT_TRUE(j.is_object()) << line;
  EXPECT_EQ(j["level"], "warn");
  EXPECT_EQ(j["request_id"], "id-1");
  const std::string kept = j["message"].get<std::string>();
  const std::string ascii = "a\nb\"c\\d\x01\x7f";
  EXPECT_EQ(kept.substr(0, ascii.size()), ascii) << "escaped, not lost";
  EXPECT_NE(kept.find("\xc3\xa9"), std::string::npos) << "valid UTF-8 is kept";
  EXPECT_EQ(kept.find("\xff"), std::string::npos) << "invalid bytes are replaced";
  EXPECT_NE(kept.find("\xef\xbf\xbd"), std::string::npos) << "by U+FFFD";
  EXPECT_EQ(j["path"], j["message"]);
  EXPECT_EQ(j["status"], 404);
  EXPECT_DOUBLE_EQ(j["ms"].get<double>(), 1.25);
  EXPECT_EQ(j["bad"], "nan") << "a non-finite number stays valid JSON";
  EXPECT_FALSE(json::parse(log_json_line("t", LogLevel::info, "m", {}, ""), nullptr, false)
                   .contains("request_id"));
}

TEST(Log, RequestIdAndFormatAreTheCallersToSet) {
  EXPECT_EQ(log_format(), LogFormat::text);
  set_log_request_id("abc");
  EXPECT_EQ(log_request_id(), "abc");
  std::string other;
  std::thread([&] { other = log_request_id(); }).join();
  EXPECT_EQ(other, "") << "each thread serves its own request";
  set_log_request_id("");
  EXPECT_EQ(log_request_id(), "");
  set_log_format(LogFormat::json);
  EXPECT_EQ(log_format(), LogFormat::json);
  set_log_format(LogFormat::text);
}

}  // namespace
}  // namespace arealight
