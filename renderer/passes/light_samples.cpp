#include "renderer/passes/light_samples.h"

#include <epoxy/gl.h>

#include <algorithm>
#include <cstring>
#include <cstdint>

#include "renderer/gl/gpu_scene.h"
#include "renderer/gl/program.h"

namespace arealight {

LightSamplesPass::~LightSamplesPass() {
  if (buffer_ != 0) glDeleteBuffers(1, &buffer_);
}

void LightSamplesPass::run(gl::ProgramCache& programs, const Scene& scene, const GpuScene& gpu,
                           const LightSampling& sampling) {
  const std::size_t n = std::max<std::size_t>(sampling.vpls.size(), 1);
  if (n > capacity_) {
    if (buffer_ != 0) glDeleteBuffers(1, &buffer_);
    glCreateBuffers(1, &buffer_);
    invalidate();
    glNamedBufferStorage(buffer_, GLsizeiptr(n * sizeof(VplRecord)), nullptr, GL_DYNAMIC_STORAGE_BIT);
    capacity_ = n;
  }
  if (sampling.vpls.empty()) return;
  std::vector<std::uint64_t> key;
  auto bits = [](float f) {
    std::uint32_t u = 0;
    std::memcpy(&u, &f, sizeof u);
    return std::uint64_t(u);
  };
  for (const LightSampling::Range& r : sampling.ranges) {
    const Material& m = light_material(scene, r.light);
    const Texture* t = light_texture(scene, m);
    const glm::vec3 e = m.emissive_factor * m.emissive_strength;
    key.insert(key.end(), {bits(e.r), bits(e.g), bits(e.b), bits(r.cell_s.x), bits(r.cell_s.y), bits(r.cell_t.x),
                           bits(r.cell_t.y), std::uint64_t(r.grid_x),
                           t != nullptr ? gpu.texture_upload(m.emissive_texture) : 0,
                           t != nullptr ? std::uint64_t(int(t->wrap_s) * 3 + int(t->wrap_t)) : 9});
  }
  if (key == last_key_ && sampling.vpls.size() == last_vpls_.size() &&
      std::memcmp(sampling.vpls.data(), last_vpls_.data(), sampling.vpls.size() * sizeof(VplRecord)) == 0) {
    return;
  }
  last_key_ = std::move(key);
  last_vpls_ = sampling.vpls;
  glNamedBufferSubData(buffer_, 0, GLsizeiptr(sampling.vpls.size() * sizeof(VplRecord)),
                       sampling.vpls.data());
  gl::Program& prog = programs.get({"vpl_radiance.comp"});
  prog.use();
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, buffer_);
  for (const LightSampling::Range& r : sampling.ranges) {
    const Material& m = light_material(scene, r.light);
    const GLuint tex = light_texture(scene, m) != nullptr ? gpu.texture(m.emissive_texture) : 0;
    glBindTextureUnit(0, tex);
    glUniform1i(prog.uniform("u_has_texture"), tex != 0);
    const glm::vec3 e = m.emissive_factor * m.emissive_strength;
    glUniform3f(prog.uniform("u_emission"), e.r, e.g, e.b);
    glUniform1ui(prog.uniform("u_first"), r.first);
    glUniform1ui(prog.uniform("u_count"), r.count);
    glUniform2f(prog.uniform("u_cell_s"), r.cell_s.x, r.cell_s.y);
    glUniform2f(prog.uniform("u_cell_t"), r.cell_t.x, r.cell_t.y);
    const Texture* t = light_texture(scene, m);
    const bool grid = r.grid_x > 0 && t != nullptr;
    glUniform1i(prog.uniform("u_grid"), grid);
    glUniform2i(prog.uniform("u_wrap"), grid ? int(t->wrap_s) : 0, grid ? int(t->wrap_t) : 0);
    glDispatchCompute((r.count + 63) / 64, 1, 1);
  }
  glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT);
}

std::vector<VplRecord> read_vpls(const LightSamplesPass& pass, std::size_t count) {
  std::vector<VplRecord> out(std::min(count, pass.capacity()));
  if (!out.empty()) {
    glGetNamedBufferSubData(pass.buffer(), 0, GLsizeiptr(out.size() * sizeof(VplRecord)), out.data());
  }
  return out;
}

}  // namespace arealight
