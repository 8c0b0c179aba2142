#include "renderer/passes/light_samples_pass.h"

#include <algorithm>
#include <cstring>

#include "renderer/gl/gpu_scene.h"
#include "renderer/gl/program.h"
#include "renderer/gl/bindings.h"

namespace arealight {
namespace {

// What light `light` emits: factor x strength, and its emissive texture (null: none, or empty).
struct Emitter {
  glm::vec3 emission{0.0f};
  int texture = -1;
  const Texture* image = nullptr;
};

Emitter emitter(const Scene& scene, int light) {
  Emitter e;
  const int mi = scene.primitives[std::size_t(scene.lights[std::size_t(light)].primitive)].material;
  if (mi < 0 || std::size_t(mi) >= scene.materials.size()) return e;
  const Material& m = scene.materials[std::size_t(mi)];
  e.emission = m.emissive_factor * m.emissive_strength;
  const bool textured = m.emissive_texture >= 0 &&
                        std::size_t(m.emissive_texture) < scene.textures.size() &&
                        !scene.textures[std::size_t(m.emissive_texture)].image.empty();
  if (textured) {
    e.texture = m.emissive_texture;
    e.image = &scene.textures[std::size_t(m.emissive_texture)];
  }
  return e;
}

// Per range: what its radiance depends on besides the VPLs themselves.
std::vector<std::uint64_t> radiance_key(const Scene& scene, const GpuScene& gpu,
                                        const LightSampling& sampling) {
  std::vector<std::uint64_t> key;
  auto bits = [](float f) {
    std::uint32_t u = 0;
    std::memcpy(&u, &f, sizeof u);
    return std::uint64_t(u);
  };
  for (const LightSampling::Range& r : sampling.ranges) {
    const Emitter em = emitter(scene, r.light);
    const glm::vec3 e = em.emission;
    key.insert(key.end(), {bits(e.r), bits(e.g), bits(e.b), bits(r.cell_s.x), bits(r.cell_s.y),
                           bits(r.cell_t.x), bits(r.cell_t.y), std::uint64_t(r.grid_x),
                           em.image != nullptr ? gpu.texture_upload(em.texture) : 0,
                           em.image != nullptr
                               ? std::uint64_t(int(em.image->wrap_s) * 3 + int(em.image->wrap_t))
                               : 9});
  }
  return key;
}

}  // namespace

void LightSamplesPass::run(gl::ProgramCache& programs, const Inputs& in) {
  const LightSampling& sampling = in.sampling;
  const std::size_t n = std::max<std::size_t>(sampling.vpls.size(), 1);
  if (n > capacity_) {
    vpls_ = gl::make_buffer(GLsizeiptr(n * sizeof(VplRecord)), nullptr, GL_DYNAMIC_STORAGE_BIT);
    invalidate();
    capacity_ = n;
  }
  if (sampling.vpls.empty()) return;
  std::vector<std::uint64_t> key = radiance_key(in.scene, in.gpu, sampling);
  if (key == last_key_ && sampling.vpls.size() == last_vpls_.size() &&
      std::memcmp(sampling.vpls.data(), last_vpls_.data(),
                  sampling.vpls.size() * sizeof(VplRecord)) == 0) {
    return;
  }
  last_key_ = std::move(key);
  last_vpls_ = sampling.vpls;
  glNamedBufferSubData(vpls_.id(), 0, GLsizeiptr(sampling.vpls.size() * sizeof(VplRecord)),
                       sampling.vpls.data());
  gl::Program& prog = programs.get({"vpl_radiance.comp"});
  prog.use();
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, bind::SSBO_VPLS, vpls_.id());
  for (const LightSampling::Range& r : sampling.ranges) {
    const Emitter em = emitter(in.scene, r.light);
    const GLuint tex = em.image != nullptr ? in.gpu.texture(em.texture) : 0;
    glBindTextureUnit(bind::TEX_LIGHT, tex);
    glUniform1i(prog.uniform("u_has_texture"), tex != 0);
    glUniform3f(prog.uniform("u_emission"), em.emission.r, em.emission.g, em.emission.b);
    glUniform1ui(prog.uniform("u_first"), r.first);
    glUniform1ui(prog.uniform("u_count"), r.count);
    glUniform2f(prog.uniform("u_cell_s"), r.cell_s.x, r.cell_s.y);
    glUniform2f(prog.uniform("u_cell_t"), r.cell_t.x, r.cell_t.y);
    const bool grid = r.grid_x > 0 && em.image != nullptr;
    glUniform1i(prog.uniform("u_grid"), grid);
    glUniform2i(prog.uniform("u_wrap"), grid ? int(em.image->wrap_s) : 0,
                grid ? int(em.image->wrap_t) : 0);
    glDispatchCompute((r.count + 63) / 64, 1, 1);
  }
  glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT);
}

std::vector<VplRecord> read_vpls(const LightSamplesPass& pass, std::size_t count) {
  std::vector<VplRecord> out(std::min(count, pass.capacity()));
  if (!out.empty()) {
    glGetNamedBufferSubData(pass.buffer(), 0, GLsizeiptr(out.size() * sizeof(VplRecord)),
                            out.data());
  }
  return out;
}

}  // namespace arealight
