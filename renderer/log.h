// A minimal thread-safe log to stderr: one line per call, with a level and a UTC time stamp, as
// text (`TIME LEVEL MESSAGE key=value...`) or as one JSON object per line (set_log_format).
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace arealight {

enum class LogLevel { debug, info, warn, error };
enum class LogFormat { text, json };

// One named value of a line beyond its time, level and message. A number is written bare in JSON.
struct LogField {
  std::string_view key;
  std::string value;
  bool number = false;
};
LogField log_number(std::string_view key, double value);

// Messages below the level AREALIGHT_LOG names (debug|info|warn|error; default info) are dropped.
void log(LogLevel level, std::string_view message);
void log(LogLevel level, std::string_view message, const std::vector<LogField>& fields);
inline void log_info(std::string_view m) { log(LogLevel::info, m); }
inline void log_warn(std::string_view m) { log(LogLevel::warn, m); }
inline void log_error(std::string_view m) { log(LogLevel::error, m); }

// Text (the default) or JSON lines, for every thread from the next line on.
void set_log_format(LogFormat format);
LogFormat log_format();
// The request the calling thread serves: every line it logs carries it as `request_id` until it
// is set to another or cleared (empty).
void set_log_request_id(std::string_view id);
const std::string& log_request_id();

// From now on, what other code writes to stderr itself (libpng, ffmpeg, Mesa) is read back line
// by line and logged as a warn line with `source=stderr` in the log's format (JSON, or text with
// its time and level). The log keeps the real stderr. False (nothing changed) when it cannot.
bool capture_stderr();

// The JSON object of one line, without its newline (what the JSON format writes).
std::string log_json_line(std::string_view time, LogLevel level, std::string_view message,
                          const std::vector<LogField>& fields, std::string_view request_id);

}  // namespace arealight
