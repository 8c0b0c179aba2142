// The daemon's log: a request id on every answer and on the lines logged for it, and with
// --log-format json every line on stderr one JSON object.
#include <gtest/gtest.h>

#include <regex>
#include <set>
#include <sstream>

#include "server/daemon/options.h"
#include "support.h"

namespace arealight::test {
namespace {

std::vector<std::string> log_lines(const DaemonProcess& d) {
  std::istringstream in(read_file(d.log_path()));
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);)
    if (!line.empty()) lines.push_back(line);
  return lines;
}

TEST(HttpLog, EachAnswerCarriesARequestIdItsLogLineRepeats) {
  DaemonProcess d;
  ASSERT_TRUE(d.ok()) << d.log_path();
  auto c = d.client();
  auto a = c->Get("/v1/health");
  auto b = c->Get("/v1/health");
  ASSERT_TRUE(a && b);
  const std::string id_a = a->get_header_value("X-Request-Id");
  const std::string id_b = b->get_header_value("X-Request-Id");
  EXPECT_FALSE(id_a.empty());
  EXPECT_NE(id_a, id_b) << "one id per request";
  // A client's own id is kept, on refusals before any route too.
  auto mine = c->Get("/v1/no/such/route", {{"X-Request-Id", "trace-7f3a.build:42"}});
  ASSERT_TRUE(mine);
  EXPECT_EQ(mine->status, 404);
  EXPECT_EQ(mine->get_header_value("X-Request-Id"), "trace-7f3a.build:42");
  auto refused = c->Get("/v1/scenes", {{"Host", "elsewhere.example"}, {"X-Request-Id", "r-421"}});
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->status, 421);
  EXPECT_EQ(refused->get_header_value("X-Request-Id"), "r-421");
  // Ids that could break a log line or are unbounded are replaced, not echoed.
  const std::string bad[] = {std::string(129, 'a'), "line\x01break", "two words", "quote\"d", ""};
  std::set<std::string> replaced;
  for (const std::string& id : bad) {
    auto r = c->Get("/v1/health", {{"X-Request-Id", id}});
    ASSERT_TRUE(r);
    const std::string got = r->get_header_value("X-Request-Id");
    EXPECT_NE(got, id);
    EXPECT_FALSE(got.empty());
    EXPECT_LE(got.size(), 128u);
    replaced.insert(got);
  }
  EXPECT_EQ(replaced.size(), std::size(bad)) << "each replaced by a fresh id";
  auto ok128 = c->Get("/v1/health", {{"X-Request-Id", std::string(128, 'b')}});
  EXPECT_EQ(ok128->get_header_value("X-Request-Id"), std::string(128, 'b'));
  ASSERT_EQ(d.terminate(), 0);

  const std::vector<std::string> lines = log_lines(d);
  auto line_of = [&](const std::string& id) {
    for (const std::string& l : lines)
      if (l.find("request_id=" + id) != std::string::npos) return l;
    return std::string();
  };
  const std::string la = line_of(id_a);
  EXPECT_NE(la.find("path=/v1/health"), std::string::npos) << la;
  EXPECT_NE(la.find("status=200"), std::string::npos) << la;
  EXPECT_NE(line_of(id_b), la);
  EXPECT_NE(line_of("trace-7f3a.build:42").find("status=404"), std::string::npos);
  EXPECT_NE(line_of("r-421").find("status=421"), std::string::npos);
  for (const std::string& l : lines) EXPECT_EQ(l.find('\x01'), std::string::npos) << l;
}

TEST(HttpLog, JsonFormatWritesOnlyJsonLinesWithTheDocumentedFields) {
  DaemonProcess d({"--log-format", "json"});
  ASSERT_TRUE(d.ok()) << d.log_path();
  auto c = d.client();
  httplib::Headers id = {{"X-Request-Id", "json-render-1"}};
  auto r = c->Post("/v1/scenes/demo/render", id,
                   R"({"width":32,"height":32,"settings":{"vpls":16}})", "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200) << r->body;
  EXPECT_EQ(r->get_header_value("X-Request-Id"), "json-render-1");
  // A path of bytes that are not UTF-8 and a newline still give one line that parses.
  auto odd = c->Get("/v1/scenes/%ff%fe%0a%22x/lights", {{"X-Request-Id", "json-odd-2"}});
  ASSERT_TRUE(odd);
  EXPECT_EQ(odd->status, 404);
  auto bad = c->Post("/v1/scenes/demo/render", {{"X-Request-Id", "json-bad-3"}}, "{",
                     "application/json");
  ASSERT_TRUE(bad);
  EXPECT_EQ(bad->status, 400);
  // libpng prints its own error for this PNG (width out of range) straight to stderr.
  std::string png = solid_png(4, 4, 255, 0, 0);
  png.replace(16, 4, std::string("\x80\0\0\0", 4));
  auto broken = c->Put("/v1/scenes/demo/lights/0/texture", png, "image/png");
  ASSERT_TRUE(broken);
  EXPECT_EQ(broken->status, 400);
  ASSERT_EQ(d.terminate(), 0);

  const std::vector<std::string> lines = log_lines(d);
  ASSERT_GE(lines.size(), 4u);
  std::map<std::string, json> by_id;
  bool stopped = false, foreign = false;
  for (const std::string& l : lines) {
    const json j = json::parse(l, nullptr, false);
    ASSERT_TRUE(j.is_object()) << "not a JSON line: " << l;
    ASSERT_TRUE(j["time"].is_string()) << l;
    EXPECT_EQ(j["time"].get<std::string>().back(), 'Z') << l;
    ASSERT_TRUE(j["level"].is_string()) << l;
    EXPECT_TRUE(std::set<std::string>({"debug", "info", "warn", "error"}).count(j["level"]));
    ASSERT_TRUE(j["message"].is_string()) << l;
    if (j.contains("request_id") && j["message"] == "request") by_id[j["request_id"]] = j;
    stopped = stopped || j["message"] == "arealightd: stopped";
    foreign = foreign || (j.value("source", "") == "stderr" &&
                          j["message"].get<std::string>().find("libpng") != std::string::npos);
  }
  EXPECT_TRUE(stopped) << "the daemon's own lines are JSON too";
  EXPECT_TRUE(foreign) << "a library's own stderr line comes back as a JSON line";
  ASSERT_TRUE(by_id.count("json-render-1"));
  const json& render = by_id["json-render-1"];
  EXPECT_EQ(render["method"], "POST");
  EXPECT_EQ(render["path"], "/v1/scenes/demo/render");
  EXPECT_EQ(render["status"], 200);
  EXPECT_TRUE(render["bytes"].is_number());
  EXPECT_GT(render["bytes"].get<double>(), 0.0);
  EXPECT_TRUE(render["ms"].is_number());
  EXPECT_TRUE(render["remote"].is_string());
  ASSERT_TRUE(by_id.count("json-odd-2"));
  EXPECT_EQ(by_id["json-odd-2"]["status"], 404);
  EXPECT_NE(by_id["json-odd-2"]["path"].get<std::string>().find('\n'), std::string::npos)
      << "the newline is kept, escaped in the line";
  ASSERT_TRUE(by_id.count("json-bad-3"));
  EXPECT_EQ(by_id["json-bad-3"]["status"], 400);
}

// In the text format too, what a library prints to stderr itself (libpng here) comes back as a
// line of the log: the time, the level, then its text, marked source=stderr.
TEST(HttpLog, TextFormatGivesLibraryLinesTheTimeAndLevel) {
  DaemonProcess d({"--quiet"});
  ASSERT_TRUE(d.ok()) << d.log_path();
  auto c = d.client();
  std::string png = solid_png(4, 4, 255, 0, 0);
  png.replace(16, 4, std::string("\x80\0\0\0", 4));  // width out of range: libpng says so
  auto broken = c->Put("/v1/scenes/demo/lights/0/texture", png, "image/png");
  ASSERT_TRUE(broken);
  EXPECT_EQ(broken->status, 400);
  ASSERT_EQ(d.terminate(), 0);
  const std::regex head(R"(^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d{3}Z (debug|info |warn |error) \S)");
  bool foreign = false;
  for (const std::string& l : log_lines(d)) {
    EXPECT_TRUE(std::regex_search(l, head)) << "a line without the text format's time and level: " << l;
    if (l.find("libpng") != std::string::npos) {
      foreign = true;
      EXPECT_NE(l.find(" warn  "), std::string::npos) << l;
      EXPECT_NE(l.find("source=stderr"), std::string::npos) << l;
    }
  }
  EXPECT_TRUE(foreign) << "libpng's own line is in the log";
}

TEST(HttpLog, LogFormatComesFromTheFlagOrTheEnvironment) {
  auto parse = [](std::vector<std::string> args, daemon::Options& o, std::string& error) {
    args.insert(args.begin(), "arealightd");
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    bool help = false;
    return daemon::parse_options(int(argv.size()), argv.data(), o, error, help);
  };
  std::string error;
  daemon::Options plain;
  ASSERT_TRUE(parse({}, plain, error)) << error;
  EXPECT_EQ(plain.log_format, LogFormat::text);
  daemon::Options flag;
  ASSERT_TRUE(parse({"--log-format", "json"}, flag, error)) << error;
  EXPECT_EQ(flag.log_format, LogFormat::json);
  setenv("AREALIGHT_LOG_FORMAT", "json", 1);
  daemon::Options env;
  ASSERT_TRUE(parse({}, env, error)) << error;
  EXPECT_EQ(env.log_format, LogFormat::json);
  daemon::Options wins;
  ASSERT_TRUE(parse({"--log-format", "text"}, wins, error)) << error;
  EXPECT_EQ(wins.log_format, LogFormat::text) << "the flag wins over its variable";
  setenv("AREALIGHT_LOG_FORMAT", "yaml", 1);
  daemon::Options bad;
  EXPECT_FALSE(parse({}, bad, error));
  EXPECT_NE(error.find("AREALIGHT_LOG_FORMAT"), std::string::npos) << error;
  unsetenv("AREALIGHT_LOG_FORMAT");
  EXPECT_NE(daemon::usage().find("--log-format"), std::string::npos);
}

TEST(HttpLog, ABadLogFormatIsRefusedNamingTheFlag) {
  DaemonProcess d({"--log-format", "xml"});
  EXPECT_FALSE(d.ok());
  d.terminate(5);
  const std::string log = read_file(d.log_path());
  EXPECT_NE(log.find("--log-format"), std::string::npos) << log;
  EXPECT_NE(log.find("xml"), std::string::npos) << log;
}

}  // namespace
}  // namespace arealight::test
