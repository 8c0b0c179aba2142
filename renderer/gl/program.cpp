#include "renderer/gl/program.h"

#include <stdexcept>
#include <utility>
#include <vector>

#include "renderer/gl/bindings.h"
#include "shaders/embedded.h"

namespace arealight::gl {
namespace {

GLenum stage_of(const std::string& name) {
  auto ends = [&](const char* ext) {
    const std::string e(ext);
    return name.size() > e.size() && name.compare(name.size() - e.size(), e.size(), e) == 0;
  };
  if (ends(".vert")) return GL_VERTEX_SHADER;
  if (ends(".frag")) return GL_FRAGMENT_SHADER;
  if (ends(".comp")) return GL_COMPUTE_SHADER;
  if (ends(".geom")) return GL_GEOMETRY_SHADER;
  throw std::runtime_error("shader " + name + ": unknown stage (extension)");
}

std::string with_defines(const std::string& text, const std::vector<std::string>& defines) {
  const std::size_t eol = text.find('\n');
  if (text.rfind("#version", 0) != 0 || eol == std::string::npos) return text;
  std::string out = text.substr(0, eol + 1);
  // The binding points of renderer/gl/bindings.h, then the program's own defines.
  static const std::vector<std::string> kBindings = bind::defines();
  for (const std::string& d : kBindings) out += "#define " + d + "\n";
  for (const std::string& d : defines) out += "#define " + d + "\n";
  out += "#line 2\n";
  out += text.substr(eol + 1);
  return out;
}

}  // namespace

Program::Program(const std::vector<std::string>& stages, const std::vector<std::string>& defines)
    : program_(glCreateProgram()) {
  // Owned, so a shader that does not compile (or a stage that is not embedded) leaks none of
  // the ones compiled before it.
  std::vector<Shader> shaders;
  for (const std::string& name : stages) {
    const shaders::Source* src = shaders::find(name);
    if (src == nullptr) throw std::runtime_error("shader " + name + " is not embedded");
    const std::string text = with_defines(src->text, defines);
    Shader sh(glCreateShader(stage_of(name)));
    const char* p = text.c_str();
    glShaderSource(sh.id(), 1, &p, nullptr);
    glCompileShader(sh.id());
    GLint ok = 0;
    glGetShaderiv(sh.id(), GL_COMPILE_STATUS, &ok);
    if (!ok) {
      char log[4096];
      glGetShaderInfoLog(sh.id(), sizeof log, nullptr, log);
      throw std::runtime_error("shader " + name + " does not compile: " + log);
    }
    glAttachShader(program_.id(), sh.id());
    shaders.push_back(std::move(sh));
  }
  glLinkProgram(program_.id());
  for (const Shader& s : shaders) glDetachShader(program_.id(), s.id());
  GLint ok = 0;
  glGetProgramiv(program_.id(), GL_LINK_STATUS, &ok);
  if (!ok) {
    char log[4096];
    glGetProgramInfoLog(program_.id(), sizeof log, nullptr, log);
    std::string names;
    for (const auto& n : stages) names += n + " ";
    throw std::runtime_error("program " + names + "does not link: " + log);
  }
}

GLint Program::uniform(const char* name) const {
  auto it = uniforms_.find(name);
  if (it != uniforms_.end()) return it->second;
  const GLint loc = glGetUniformLocation(program_.id(), name);
  uniforms_.emplace(name, loc);
  return loc;
}

Program& ProgramCache::get(const std::vector<std::string>& stages,
                           const std::vector<std::string>& defines) {
  std::string key;
  for (const auto& s : stages) key += s + "|";
  key += "#";
  for (const auto& d : defines) key += d + "|";
  auto it = programs_.find(key);
  if (it == programs_.end()) it = programs_.emplace(key, Program(stages, defines)).first;
  return it->second;
}

}  // namespace arealight::gl
