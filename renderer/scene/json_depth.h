// Nesting depth of a JSON text, measured without building anything: recursive parsers (tinygltf's
// extras and extensions, a JSON dump) run only on text that passed this check.
#pragma once

#include <cstddef>

namespace arealight {

// Deepest nesting of arrays and objects this project accepts in any JSON it is sent.
constexpr int kMaxJsonDepth = 64;

// The deepest nesting of [ and { in `text` (brackets inside strings do not count). Scanning stops
// as soon as `limit` is exceeded, returning limit + 1. Malformed text is measured as far as it goes.
int json_depth(const char* text, std::size_t size, int limit = kMaxJsonDepth);

}  // namespace arealight
