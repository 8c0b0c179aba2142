// GLSL programs built from the sources embedded in the binary (shaders/), with #defines injected
// after the #version line: the binding points (renderer/gl/bindings.h), then the program's
// own. Link errors name the shader files.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "renderer/gl/objects.h"

namespace arealight::gl {

class Program {
 public:
  // `stages` are embedded shader names ("fullscreen.vert", "gather.frag", "vpl_radiance.comp"); the stage
  // is taken from the extension. Throws std::runtime_error with the compile/link log.
  Program(const std::vector<std::string>& stages, const std::vector<std::string>& defines = {});

  GLuint id() const { return program_.id(); }
  void use() const { glUseProgram(program_.id()); }
  GLint uniform(const char* name) const;

 private:
  ProgramHandle program_;
  mutable std::map<std::string, GLint> uniforms_;
};

// Programs built once per distinct (stages, defines), kept for the context's lifetime.
class ProgramCache {
 public:
  Program& get(const std::vector<std::string>& stages, const std::vector<std::string>& defines = {});

 private:
  std::map<std::string, Program> programs_;
};

}  // namespace arealight::gl
