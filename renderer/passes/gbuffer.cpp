#include "renderer/passes/gbuffer.h"

#include <algorithm>
#include <cmath>
#include <glm/gtc/type_ptr.hpp>

#include "renderer/gl/gpu_scene.h"
#include "renderer/gl/program.h"
#include "renderer/gl/bindings.h"

namespace arealight {

void GBuffer::resize(int w, int h) {
  if (w == width && h == height && fbo) return;
  width = w;
  height = h;
  levels = 1;
  while ((w >> levels) > 0 || (h >> levels) > 0) ++levels;
  position = gl::make_texture_2d(GL_RGBA32F, w, h, levels);
  normal = gl::make_texture_2d(GL_RGBA16F, w, h, levels);
  albedo = gl::make_texture_2d(GL_RGBA16F, w, h, levels);
  emission = gl::make_texture_2d(GL_RGBA16F, w, h, levels);
  depth = gl::make_texture_2d(GL_DEPTH24_STENCIL8, w, h, 1);
  for (GLuint t : {position.id(), normal.id(), albedo.id(), emission.id()}) {
    glTextureParameteri(t, GL_TEXTURE_MIN_FILTER, GL_NEAREST_MIPMAP_NEAREST);
  }
  fbo = gl::make_framebuffer({position.id(), normal.id(), albedo.id(), emission.id()}, depth.id());
}

void set_uv_uniforms(unsigned program, const Material& m) {
  const UvTransform* uv[5] = {&m.base_color_uv, &m.metallic_roughness_uv, &m.emissive_uv, &m.normal_uv,
                              &m.occlusion_uv};
  glm::mat3 matrices[5];
  GLint sets[5];
  for (int k = 0; k < 5; ++k) {
    matrices[k] = uv[k]->matrix();
    sets[k] = uv[k]->tex_coord;
  }
  glUniformMatrix3fv(glGetUniformLocation(program, "u_uv_transform"), 5, GL_FALSE, glm::value_ptr(matrices[0]));
  glUniform1iv(glGetUniformLocation(program, "u_uv_set"), 5, sets);
  glUniform1i(glGetUniformLocation(program, "u_alpha_mask"), m.alpha_mask);
  glUniform1f(glGetUniformLocation(program, "u_alpha_cutoff"), m.alpha_cutoff);
}

namespace {

// One primitive's material: its factors, textures and uv sets on `prog`, textures bound.
void set_material(const gl::Program& prog, const GpuScene& gpu, const Material& m) {
  if (m.double_sided) {
    glDisable(GL_CULL_FACE);
  } else {
    glEnable(GL_CULL_FACE);
    glCullFace(GL_BACK);
  }
  glUniform4fv(prog.uniform("u_base_color"), 1, glm::value_ptr(m.base_color_factor));
  glUniform1f(prog.uniform("u_metallic"), m.metallic);
  glUniform1f(prog.uniform("u_roughness"), m.roughness);
  glUniform1f(prog.uniform("u_dielectric_f0"), m.dielectric_f0);
  const glm::vec3 e = m.emissive_factor * m.emissive_strength;
  glUniform3f(prog.uniform("u_emission"), e.r, e.g, e.b);
  glUniform1i(prog.uniform("u_double_sided"), m.double_sided);
  const GLuint base = gpu.texture(m.base_color_texture);
  const GLuint mr = gpu.texture(m.metallic_roughness_texture);
  const GLuint em = gpu.texture(m.emissive_texture);
  const GLuint nt = gpu.texture(m.normal_texture);
  const GLuint occ = gpu.texture(m.occlusion_texture);
  glUniform1i(prog.uniform("u_has_base_tex"), base != 0);
  glUniform1i(prog.uniform("u_has_mr_tex"), mr != 0);
  glUniform1i(prog.uniform("u_has_emissive_tex"), em != 0);
  glUniform1i(prog.uniform("u_has_normal_tex"), nt != 0);
  glUniform1i(prog.uniform("u_has_occlusion_tex"), occ != 0);
  glUniform1f(prog.uniform("u_normal_scale"), m.normal_scale);
  glUniform1f(prog.uniform("u_occlusion_strength"), m.occlusion_strength);
  set_uv_uniforms(prog.id(), m);
  glBindTextureUnit(bind::TEX_BASE_COLOR, base);
  glBindTextureUnit(bind::TEX_METALLIC_ROUGHNESS, mr);
  glBindTextureUnit(bind::TEX_EMISSIVE, em);
  glBindTextureUnit(bind::TEX_NORMAL_MAP, nt);
  glBindTextureUnit(bind::TEX_OCCLUSION, occ);
}

}  // namespace

void GBufferPass::run(gl::ProgramCache& programs, const Inputs& in) {
  GBuffer& gb = gbuffer;
  gb.resize(in.width, in.height);
  glBindFramebuffer(GL_FRAMEBUFFER, gb.fbo.id());
  glViewport(0, 0, gb.width, gb.height);
  const float zero[4] = {0, 0, 0, 0};
  for (int i = 0; i < 4; ++i) glClearBufferfv(GL_COLOR, i, zero);
  glClearBufferfi(GL_DEPTH_STENCIL, 0, 1.0f, 0);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  gl::Program& prog = programs.get({"gbuffer.vert", "gbuffer.frag"});
  prog.use();
  glUniformMatrix4fv(prog.uniform("u_view_proj"), 1, GL_FALSE,
                     glm::value_ptr(in.draw.cam.view_proj));
  glUniformMatrix4fv(prog.uniform("u_view"), 1, GL_FALSE, glm::value_ptr(in.draw.cam.view));
  glBindVertexArray(in.draw.gpu.vertex_array());
  const Material kDefault{};
  for (const Primitive& p : in.draw.scene.primitives) {
    if (p.index_count == 0) continue;
    const Material& m =
        (p.material >= 0 && std::size_t(p.material) < in.draw.scene.materials.size())
            ? in.draw.scene.materials[std::size_t(p.material)]
            : kDefault;
    set_material(prog, in.draw.gpu, m);
    glDrawElements(GL_TRIANGLES, GLsizei(p.index_count), GL_UNSIGNED_INT,
                   reinterpret_cast<const void*>(std::uintptr_t(p.first_index) * 4));
  }
  glDisable(GL_CULL_FACE);
  glDisable(GL_DEPTH_TEST);
  glBindVertexArray(0);
  if (in.mips) {
    for (GLuint t : {gb.position.id(), gb.normal.id(), gb.albedo.id(), gb.emission.id()})
      glGenerateTextureMipmap(t);
  }
}

NamedOutputs GBufferPass::outputs() const {
  const GBuffer& gb = gbuffer;
  return {{"position", gb.position.id(), gb.width, gb.height},
          {"normal", gb.normal.id(), gb.width, gb.height},
          {"albedo", gb.albedo.id(), gb.width, gb.height},
          {"emission", gb.emission.id(), gb.width, gb.height}};
}

}  // namespace arealight
