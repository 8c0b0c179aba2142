#include "renderer/log.h"

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <mutex>
#include <string>
#include <thread>

namespace arealight {
namespace {

LogLevel initial_level() {
  const char* env = std::getenv("AREALIGHT_LOG");
  if (env == nullptr) return LogLevel::info;
  if (std::strcmp(env, "debug") == 0) return LogLevel::debug;
  if (std::strcmp(env, "warn") == 0) return LogLevel::warn;
  if (std::strcmp(env, "error") == 0) return LogLevel::error;
  return LogLevel::info;
}

std::atomic<LogLevel> g_level{initial_level()};
std::atomic<LogFormat> g_format{LogFormat::text};
std::mutex g_mutex;
FILE* g_out = nullptr;  // the real stderr once capture_stderr() took fd 2; else stderr
thread_local std::string tl_request_id;

const char* level_name(LogLevel l) {
  switch (l) {
    case LogLevel::debug: return "debug";
    case LogLevel::info: return "info";
    case LogLevel::warn: return "warn";
    case LogLevel::error: return "error";
  }
  return "?";
}

// The length of the well-formed UTF-8 sequence at s[i], or 0 when it is not one.
std::size_t utf8_length(std::string_view s, std::size_t i) {
  const auto c = static_cast<unsigned char>(s[i]);
  std::size_t n = 0;
  unsigned lo = 0x80, hi = 0xbf;  // the second byte's range (narrower after E0, ED, F0, F4)
  if (c >= 0xc2 && c <= 0xdf) {
    n = 2;
  } else if (c >= 0xe0 && c <= 0xef) {
    n = 3;
    if (c == 0xe0) lo = 0xa0;  // overlong
    if (c == 0xed) hi = 0x9f;  // surrogates
  } else if (c >= 0xf0 && c <= 0xf4) {
    n = 4;
    if (c == 0xf0) lo = 0x90;  // overlong
    if (c == 0xf4) hi = 0x8f;  // past U+10FFFF
  } else {
    return 0;
  }
  if (i + n > s.size()) return 0;
  for (std::size_t k = 1; k < n; ++k) {
    const auto b = static_cast<unsigned char>(s[i + k]);
    if (b < (k == 1 ? lo : 0x80) || b > (k == 1 ? hi : 0xbf)) return 0;
  }
  return n;
}

// A JSON string: control characters escaped, bytes that are not UTF-8 replaced by U+FFFD, so any
// client's bytes (a path, a header) give a line that parses.
void append_json_string(std::string& out, std::string_view s) {
  out += '"';
  for (std::size_t i = 0; i < s.size();) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += char(c);
    } else if (c < 0x20 || c == 0x7f) {
      char esc[8];
      std::snprintf(esc, sizeof esc, "\\u%04x", c);
      out += esc;
    } else if (c >= 0x80) {
      const std::size_t n = utf8_length(s, i);
      if (n == 0) {
        out += "\\ufffd";
        ++i;
        continue;
      }
      out.append(s.substr(i, n));
      i += n;
      continue;
    } else {
      out += char(c);
    }
    ++i;
  }
  out += '"';
}

// Text: control characters as \xNN (one call stays one line), a value quoted when it has blanks.
void append_text(std::string& out, std::string_view s, bool value) {
  const bool quote = value && (s.empty() || s.find_first_of(" \"=") != std::string_view::npos);
  if (quote) out += '"';
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (c < 0x20 || c == 0x7f || (quote && (c == '"' || c == '\\'))) {
      char esc[8];
      std::snprintf(esc, sizeof esc, "\\x%02x", c);
      out += esc;
    } else {
      out += ch;
    }
  }
  if (quote) out += '"';
}

std::string text_line(std::string_view time, LogLevel level, std::string_view message,
                      const std::vector<LogField>& fields, std::string_view request_id) {
  char head[48];
  std::snprintf(head, sizeof head, "%.*s %-5s ", int(time.size()), time.data(), level_name(level));
  std::string out = head;
  append_text(out, message, false);
  for (const LogField& f : fields) {
    out += ' ';
    out.append(f.key);
    out += '=';
    append_text(out, f.value, !f.number);
  }
  if (!request_id.empty()) {
    out += " request_id=";
    append_text(out, request_id, true);
  }
  return out;
}

std::string now_utc() {
  const auto now = std::chrono::system_clock::now();
  const std::time_t t = std::chrono::system_clock::to_time_t(now);
  const int ms = int(std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() % 1000);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char stamp[32];
  std::strftime(stamp, sizeof stamp, "%Y-%m-%dT%H:%M:%S", &tm);
  char out[40];
  std::snprintf(out, sizeof out, "%s.%03dZ", stamp, ms);
  return out;
}

}  // namespace

LogField log_number(std::string_view key, double value) {
  if (!std::isfinite(value)) return {key, std::isnan(value) ? "nan" : "inf", false};
  char buf[32];
  if (value == std::floor(value) && std::abs(value) < 1e15) {
    std::snprintf(buf, sizeof buf, "%.0f", value);
  } else {
    std::snprintf(buf, sizeof buf, "%.6g", value);
  }
  return {key, buf, true};
}

std::string log_json_line(std::string_view time, LogLevel level, std::string_view message,
                          const std::vector<LogField>& fields, std::string_view request_id) {
  std::string out = "{\"time\":";
  append_json_string(out, time);
  out += ",\"level\":";
  append_json_string(out, level_name(level));
  out += ",\"message\":";
  append_json_string(out, message);
  if (!request_id.empty()) {
    out += ",\"request_id\":";
    append_json_string(out, request_id);
  }
  for (const LogField& f : fields) {
    out += ',';
    append_json_string(out, f.key);
    out += ':';
    if (f.number) {
      out += f.value;
    } else {
      append_json_string(out, f.value);
    }
  }
  out += '}';
  return out;
}

void log(LogLevel level, std::string_view message) { log(level, message, {}); }

void log(LogLevel level, std::string_view message, const std::vector<LogField>& fields) {
  if (level < g_level.load()) return;
  const std::string time = now_utc();
  const std::string line = g_format.load() == LogFormat::json
                               ? log_json_line(time, level, message, fields, tl_request_id)
                               : text_line(time, level, message, fields, tl_request_id);
  std::lock_guard<std::mutex> lock(g_mutex);
  FILE* out = g_out ? g_out : stderr;
  std::fprintf(out, "%s\n", line.c_str());
  std::fflush(out);
}

bool capture_stderr() {
  std::lock_guard<std::mutex> lock(g_mutex);
  if (g_out) return true;
  int p[2];
  if (pipe(p) != 0) return false;
  const int real = dup(STDERR_FILENO);
  FILE* out = real >= 0 ? fdopen(real, "w") : nullptr;
  if (!out || dup2(p[1], STDERR_FILENO) < 0) {
    if (out) std::fclose(out);
    close(p[0]);
    close(p[1]);
    return false;
  }
  close(p[1]);
  std::fflush(stderr);
  g_out = out;
  // Lives as long as the process: a line is logged once its newline arrives (bounded at 4 KB).
  std::thread([fd = p[0]] {
    std::string line;
    char buf[4096];
    for (;;) {
      const ssize_t n = read(fd, buf, sizeof buf);
      if (n <= 0) break;
      for (ssize_t i = 0; i < n; ++i) {
        if (buf[i] != '\n' && line.size() < 4096) line += buf[i];
        if (buf[i] == '\n' || line.size() >= 4096) {
          if (!line.empty()) log(LogLevel::warn, line, {{"source", "stderr"}});
          line.clear();
        }
      }
    }
  }).detach();
  return true;
}

void set_log_format(LogFormat format) { g_format = format; }
LogFormat log_format() { return g_format.load(); }
void set_log_request_id(std::string_view id) { tl_request_id.assign(id); }
const std::string& log_request_id() { return tl_request_id; }

}  // namespace arealight
