// A minimal thread-safe log to stderr: one line per call, with a level and a UTC time stamp.
#pragma once

#include <string_view>

namespace arealight {

enum class LogLevel { debug, info, warn, error };

// Messages below the level AREALIGHT_LOG names (debug|info|warn|error; default info) are dropped.
void log(LogLevel level, std::string_view message);
inline void log_info(std::string_view m) { log(LogLevel::info, m); }
inline void log_warn(std::string_view m) { log(LogLevel::warn, m); }
inline void log_error(std::string_view m) { log(LogLevel::error, m); }

}  // namespace arealight
