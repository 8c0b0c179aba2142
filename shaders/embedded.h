// Shader sources embedded at build time (includes resolved, checked by glslangValidator).
#pragma once

#include <string_view>

namespace arealight::shaders {

struct Source {
  const char* name;
  const char* text;
};

// The source named like its file in shaders/ (e.g. "gather.frag"), or nullptr.
const Source* find(std::string_view name);

}  // namespace arealight::shaders
