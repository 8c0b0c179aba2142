#include "renderer/passes/voxelize.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <glm/gtc/type_ptr.hpp>
#include <string>
#include <vector>

#include "renderer/gl/gpu_scene.h"
#include "renderer/gl/program.h"
#include "renderer/gl/bindings.h"
#include "renderer/passes/gbuffer.h"
#include "renderer/scene/pose.h"

namespace arealight {
namespace {

const float kNoDepth = 3.0e38f;  // the reduction's starting minimum when no VPL is in front

// A world grid's bits: R32UI words over res x res x word_layers().
GLuint new_word_grid(const VoxelGrid& grid) {
  GLuint id = 0;
  glCreateTextures(GL_TEXTURE_3D, 1, &id);
  glTextureStorage3D(id, 1, GL_R32UI, grid.res, grid.res, grid.word_layers());
  return id;
}

void allocate(VoxelGrid& grid, VoxelSpace space, int res) {
  if (grid.texture && grid.space == space && grid.res == res) return;
  grid.built_scene.reset();
  grid.built_geometry = grid.built_masks = 0;
  grid.static_scene.reset();
  grid.static_words.reset();
  grid.static_built = false;
  grid.space = space;
  grid.res = res;
  GLuint id = 0;
  if (space == VoxelSpace::frustum) {
    glCreateTextures(GL_TEXTURE_2D_ARRAY, 1, &id);
    glTextureStorage3D(id, 1, GL_RGBA32UI, res, res, grid.layers());
  } else {
    id = new_word_grid(grid);
    // Levels 1 .. 4 (cells up to 16 voxels on a side), each at least 2 cells across.
    grid.occupancy_levels = 0;
    while (grid.occupancy_levels < 4 && (res >> (grid.occupancy_levels + 1)) >= 2) ++grid.occupancy_levels;
    GLuint occ = 0;
    glCreateTextures(GL_TEXTURE_3D, 1, &occ);
    glTextureStorage3D(occ, grid.occupancy_levels, GL_R8UI, res / 2, res / 2, res / 2);
    glTextureParameteri(occ, GL_TEXTURE_MIN_FILTER, GL_NEAREST_MIPMAP_NEAREST);
    glTextureParameteri(occ, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    grid.occupancy = gl::Texture(occ);
    grid.brick_counts = glm::ivec3(grid.word_layers());
    const std::vector<GLuint> dirty(std::size_t(grid.brick_counts.x * grid.brick_counts.y * grid.brick_counts.z), 1u);
    grid.bricks = gl::make_buffer(GLsizeiptr(dirty.size() * sizeof(GLuint)), dirty.data(), GL_DYNAMIC_STORAGE_BIT);
  }
  glTextureParameteri(id, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTextureParameteri(id, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  grid.texture = gl::Texture(id);
  grid.fbo = gl::make_framebuffer();
  if (space == VoxelSpace::frustum) {
    std::vector<GLenum> bufs;
    for (int k = 0; k < grid.layers(); ++k) {
      glNamedFramebufferTextureLayer(grid.fbo.id(), GLenum(GL_COLOR_ATTACHMENT0 + k), id, 0, k);
      bufs.push_back(GLenum(GL_COLOR_ATTACHMENT0 + k));
    }
    glNamedFramebufferDrawBuffers(grid.fbo.id(), GLsizei(bufs.size()), bufs.data());
  } else {
    // Rasterisation with no attachment: the fragments only write the image.
    glNamedFramebufferParameteri(grid.fbo.id(), GL_FRAMEBUFFER_DEFAULT_WIDTH, res);
    glNamedFramebufferParameteri(grid.fbo.id(), GL_FRAMEBUFFER_DEFAULT_HEIGHT, res);
  }
}

// Every brick marked set, so that the next pyramid by bricks rewrites them all (after a pyramid
// built level by level, which keeps no marks).
void mark_every_brick(const VoxelGrid& grid) {
  const GLuint one = 1;
  glClearNamedBufferData(grid.bricks.id(), GL_R32UI, GL_RED_INTEGER, GL_UNSIGNED_INT, &one);
}

// The occupancy pyramid in one dispatch, a workgroup per brick (shaders/voxel_bricks.comp).
void build_occupancy_by_bricks(gl::ProgramCache& programs, const VoxelGrid& grid) {
  gl::Program& prog = programs.get({"voxel_bricks.comp"});
  prog.use();
  glUniform1i(prog.uniform("u_levels"), grid.occupancy_levels);
  glBindImageTexture(bind::IMG_OCCUPANCY_BELOW, grid.texture.id(), 0, GL_TRUE, 0, GL_READ_ONLY, GL_R32UI);
  for (int m = 0; m < 4; ++m) {  // levels past the grid's last bind its last (never stored)
    glBindImageTexture(GLuint(bind::IMG_OCCUPANCY_LEVEL + m), grid.occupancy.id(),
                       std::min(m, grid.occupancy_levels - 1), GL_TRUE, 0, GL_WRITE_ONLY, GL_R8UI);
  }
  // The brick marks sit past the voxelizer's own storage blocks (voxel_bricks.comp).
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, bind::SSBO_VOXEL_DRAW + 1, grid.bricks.id());
  glDispatchCompute(GLuint(grid.brick_counts.x), GLuint(grid.brick_counts.y), GLuint(grid.brick_counts.z));
  glMemoryBarrier(GL_SHADER_IMAGE_ACCESS_BARRIER_BIT | GL_SHADER_STORAGE_BARRIER_BIT);
}

// The occupancy pyramid level by level, one dispatch each (shaders/voxel_mip.comp): the reference
// for the one above.
void build_occupancy(gl::ProgramCache& programs, const VoxelGrid& grid) {
  for (int m = 0; m < grid.occupancy_levels; ++m) {
    gl::Program& prog = programs.get({"voxel_mip.comp"}, m == 0 ? std::vector<std::string>{"FROM_BITS"}
                                                                 : std::vector<std::string>{});
    prog.use();
    if (m == 0) {
      glBindImageTexture(bind::IMG_OCCUPANCY_BELOW, grid.texture.id(), 0, GL_TRUE, 0, GL_READ_ONLY,
                         GL_R32UI);
    } else {
      glBindImageTexture(bind::IMG_OCCUPANCY_BELOW, grid.occupancy.id(), m - 1, GL_TRUE, 0,
                         GL_READ_ONLY, GL_R8UI);
    }
    glBindImageTexture(bind::IMG_OCCUPANCY_LEVEL, grid.occupancy.id(), m, GL_TRUE, 0, GL_WRITE_ONLY,
                       GL_R8UI);
    const GLuint n = GLuint(std::max(1, grid.res >> (m + 1)));
    glDispatchCompute((n + 3) / 4, (n + 3) / 4, (n + 3) / 4);
    glMemoryBarrier(GL_SHADER_IMAGE_ACCESS_BARRIER_BIT);
  }
}

// Every triangle in one draw, unless some material is alpha-masked: then one draw per primitive,
// each with its material's mask (shaders/alpha_mask.glsl).
void draw_scene(unsigned program, const Scene& scene, const GpuScene& gpu) {
  glBindVertexArray(gpu.vertex_array());
  const bool masked = scene.has_alpha_mask();
  const Material kOpaque{};
  set_uv_uniforms(program, kOpaque);
  if (!masked) {
    glDrawElements(GL_TRIANGLES, GLsizei(scene.indices.size()), GL_UNSIGNED_INT, nullptr);
    return;
  }
  for (const Primitive& p : scene.primitives) {
    if (p.index_count == 0) continue;
    const Material& m = (p.material >= 0 && std::size_t(p.material) < scene.materials.size())
                            ? scene.materials[std::size_t(p.material)]
                            : kOpaque;
    set_uv_uniforms(program, m);
    const GLuint base = m.alpha_mask ? gpu.texture(m.base_color_texture) : 0;
    glUniform4fv(glGetUniformLocation(program, "u_base_color"), 1, glm::value_ptr(m.base_color_factor));
    glUniform1i(glGetUniformLocation(program, "u_has_base_tex"), base != 0);
    glBindTextureUnit(bind::TEX_BASE_COLOR, base);
    glDrawElements(GL_TRIANGLES, GLsizei(p.index_count), GL_UNSIGNED_INT,
                   reinterpret_cast<const void*>(std::uintptr_t(p.first_index) * 4));
  }
  glBindTextureUnit(bind::TEX_BASE_COLOR, 0);
}

// Folds the versions of the textures that cut alpha-masked materials (their holes leave the grid).
std::uint64_t mask_versions(const Scene& scene) {
  std::uint64_t h = 1469598103934665603ull;
  for (const Material& m : scene.materials) {
    if (!m.alpha_mask || m.base_color_texture < 0 || std::size_t(m.base_color_texture) >= scene.textures.size())
      continue;
    h = (h ^ std::uint64_t(m.base_color_texture)) * 1099511628211ull;
    h = (h ^ scene.textures[std::size_t(m.base_color_texture)].version) * 1099511628211ull;
  }
  return h;
}

}  // namespace

std::vector<std::string> voxel_defines(const VoxelGrid& grid, March march) {
  std::vector<std::string> d;
  if (grid.space == VoxelSpace::world) d.push_back("VOXEL_WORLD");
  if (march == March::dda) d.push_back("MARCH_DDA");
  return d;
}

namespace {

// The frustum grid: its slices span the depths the frame needs, the surfaces seen (reduced on the
// GPU, so nothing waits for a readback) and the VPLs in front of the camera, where visibility
// segments end.
void reduce_depth_range(gl::ProgramCache& programs, const VoxelizePass::Inputs& in,
                        VoxelGrid& grid) {
  if (!grid.slice_range) grid.slice_range = gl::make_buffer(8, nullptr, GL_DYNAMIC_STORAGE_BIT);
  const float light_near = std::max(in.lights.near, in.draw.cam.znear);
  const float light_far = in.lights.far >= in.draw.cam.znear ? in.lights.far : 0.0f;
  GLuint init[2];
  std::memcpy(&init[0], light_far > 0.0f ? &light_near : &kNoDepth, 4);
  std::memcpy(&init[1], &light_far, 4);
  glNamedBufferSubData(grid.slice_range.id(), 0, 8, init);
  gl::Program& range = programs.get({"depth_range.comp"});
  range.use();
  glBindTextureUnit(bind::TEX_POSITION, in.position);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, bind::SSBO_SLICE_RANGE, grid.slice_range.id());
  GLint pw = 0, ph = 0;
  glGetTextureLevelParameteriv(in.position, 0, GL_TEXTURE_WIDTH, &pw);
  glGetTextureLevelParameteriv(in.position, 0, GL_TEXTURE_HEIGHT, &ph);
  glDispatchCompute(GLuint(pw + 15) / 16, GLuint(ph + 15) / 16, 1);
  glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT);
}

void build_frustum(gl::ProgramCache& programs, const VoxelizePass::Inputs& in, VoxelGrid& grid) {
  grid.view = in.draw.cam.view;
  grid.view_proj = in.draw.cam.view_proj;
  const float tan_y = 1.0f / in.draw.cam.proj[1][1];
  grid.tan_half_fov = std::max(tan_y, tan_y * in.aspect);
  reduce_depth_range(programs, in, grid);
  const GLuint zero[4] = {0, 0, 0, 0};
  for (int k = 0; k < grid.layers(); ++k) glClearBufferuiv(GL_COLOR, k, zero);
  // Two draws into the same slices: XOR of far-going masks fills the inside of closed surfaces
  // (so a few jittered samples along a segment find an occluder, not only its one-voxel shell),
  // then OR adds every surface, open ones included.
  glEnable(GL_COLOR_LOGIC_OP);
  const std::string targets = "VOXEL_TARGETS " + std::to_string(grid.layers());
  for (const bool solid : {true, false}) {
    gl::Program& prog = programs.get(
        {"voxelize_frustum.vert", "voxelize_frustum.frag"},
        solid ? std::vector<std::string>{targets, "SOLID"} : std::vector<std::string>{targets});
    prog.use();
    glUniformMatrix4fv(prog.uniform("u_voxel_view_proj"), 1, GL_FALSE,
                       glm::value_ptr(grid.view_proj));
    glUniformMatrix4fv(prog.uniform("u_voxel_view"), 1, GL_FALSE, glm::value_ptr(grid.view));
    glUniform1i(prog.uniform("u_voxel_res"), in.res);
    glLogicOp(solid ? GL_XOR : GL_OR);
    if (solid) {
      glBindVertexArray(in.draw.gpu.solid_vertex_array());
      glDrawElements(GL_TRIANGLES, in.draw.gpu.solid_index_count(), GL_UNSIGNED_INT, nullptr);
    } else {
      draw_scene(prog.id(), in.draw.scene, in.draw.gpu);
    }
  }
  glDisable(GL_COLOR_LOGIC_OP);
}

// Binds one of the world grid's voxelizing programs (rasterising or compute), with the grid's
// placement: the uniforms both read.
gl::Program& use_world_program(gl::ProgramCache& programs, const std::vector<std::string>& stages,
                               const VoxelGrid& grid, const std::vector<std::string>& defines = {}) {
  gl::Program& prog = programs.get(stages, defines);
  prog.use();
  glUniform3fv(prog.uniform("u_grid_min"), 1, glm::value_ptr(grid.grid_min));
  glUniform3fv(prog.uniform("u_grid_size"), 1, glm::value_ptr(grid.grid_size));
  glUniform1i(prog.uniform("u_voxel_res"), grid.res);
  return prog;
}

// The world grid's rasterising program, bound, with the grid's placement.
gl::Program& use_world_raster(gl::ProgramCache& programs, const VoxelGrid& grid) {
  return use_world_program(programs, {"voxelize_world.vert", "voxelize_world.geom", "voxelize_world.frag"},
                           grid);
}

GLsizeiptr buffer_size(GLuint buffer) {
  GLint64 size = 0;
  glGetNamedBufferParameteri64v(buffer, GL_BUFFER_SIZE, &size);
  return GLsizeiptr(size);
}

gl::Texture make_buffer_texture() {
  GLuint id = 0;
  glCreateTextures(GL_TEXTURE_BUFFER, 1, &id);
  return gl::Texture(id);
}

// A run of the scene's triangles: [first, first + count).
struct TriangleRange {
  std::size_t first = 0, count = 0;
};

// The compute path (shaders/voxelize_world.comp): small triangles of `ranges` set their voxels in
// `target` (an R32UI 3D texture of the grid's size) in a compute pass; the others are appended to
// `large_indices` and drawn by the rasteriser with an indirect draw whose count the compute pass
// wrote, so nothing is read back.
void voxelize_small_triangles(gl::ProgramCache& programs, const VoxelizePass::Inputs& in,
                              VoxelGrid& grid, GLuint target, const std::vector<TriangleRange>& ranges) {
  const GpuScene& gpu = in.draw.gpu;
  const std::size_t triangles = gpu.index_count() / 3;
  glBindImageTexture(bind::IMG_VOXEL_GRID, target, 0, GL_TRUE, 0, GL_READ_WRITE, GL_R32UI);
  if (grid.large_capacity < triangles * 3) {  // bounded by the scene's own index buffer
    grid.large_indices = gl::make_buffer(GLsizeiptr(triangles * 3 * sizeof(std::uint32_t)), nullptr, 0);
    grid.large_capacity = triangles * 3;
  }
  const GLuint command[5] = {0, 1, 0, 0, 0};  // count, instances, first index, base vertex, base instance
  if (!grid.large_draw) grid.large_draw = gl::make_buffer(sizeof command, nullptr, GL_DYNAMIC_STORAGE_BIT);
  glNamedBufferSubData(grid.large_draw.id(), 0, sizeof command, command);
  // A vertex's position is the first RGB32F texel of its record.
  static_assert(offsetof(Vertex, position) == 0 && sizeof(Vertex) % (3 * sizeof(float)) == 0);
  const GLsizeiptr vertex_bytes = buffer_size(gpu.vertex_buffer());
  GLint max_texels = 0;
  glGetIntegerv(GL_MAX_TEXTURE_BUFFER_SIZE, &max_texels);
  const bool texels = in.texel_reads && vertex_bytes / GLsizeiptr(3 * sizeof(float)) <= max_texels &&
                      GLsizeiptr(triangles) <= max_texels;
  const std::vector<std::string> reads = texels ? std::vector<std::string>{} : std::vector<std::string>{"VERTEX_STORAGE"};
  gl::Program& prog = use_world_program(programs, {"voxelize_world.comp"}, grid, reads);
  glUniform1i(prog.uniform("u_max_pixels"), in.compute_pixels);
  glUniform1i(prog.uniform("u_vertex_floats"), GLint(sizeof(Vertex) / sizeof(float)));
  gl::Texture vertex_texels, index_texels;  // deleted when this pass is issued
  if (texels) {
    vertex_texels = make_buffer_texture();
    index_texels = make_buffer_texture();
    glTextureBufferRange(vertex_texels.id(), GL_RGB32F, gpu.vertex_buffer(), 0, vertex_bytes);
    glTextureBufferRange(index_texels.id(), GL_RGB32UI, gpu.index_buffer(), 0,
                         GLsizeiptr(triangles * 3 * sizeof(std::uint32_t)));
    glBindTextureUnit(bind::TEX_VOXEL_VERTICES, vertex_texels.id());
    glBindTextureUnit(bind::TEX_VOXEL_INDICES, index_texels.id());
    ++grid.texel_passes;
  } else {
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, bind::SSBO_VOXEL_VERTICES, gpu.vertex_buffer());
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, bind::SSBO_VOXEL_INDICES, gpu.index_buffer());
  }
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, bind::SSBO_VOXEL_LARGE, grid.large_indices.id());
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, bind::SSBO_VOXEL_DRAW, grid.large_draw.id());
  for (const TriangleRange& r : ranges) {
    const std::size_t first = std::min(r.first, triangles), end = std::min(r.first + r.count, triangles);
    if (end <= first) continue;
    glUniform1ui(prog.uniform("u_first_triangle"), GLuint(first));
    glUniform1ui(prog.uniform("u_triangles"), GLuint(end));
    const std::size_t groups = (end - first + 63) / 64;
    const GLuint gx = GLuint(std::min<std::size_t>(groups, 65535));
    glDispatchCompute(gx, GLuint((groups + gx - 1) / gx), 1);
  }
  glMemoryBarrier(GL_SHADER_IMAGE_ACCESS_BARRIER_BIT | GL_COMMAND_BARRIER_BIT |
                  GL_ELEMENT_ARRAY_BARRIER_BIT);
  if (texels) {
    glBindTextureUnit(bind::TEX_VOXEL_VERTICES, 0);
    glBindTextureUnit(bind::TEX_VOXEL_INDICES, 0);
  }
  set_uv_uniforms(use_world_raster(programs, grid).id(), Material{});  // no alpha mask
  if (!grid.large_vao) grid.large_vao = gpu.make_vertex_array(grid.large_indices.id());
  const GLuint vao = grid.large_vao.id();
  glVertexArrayVertexBuffer(vao, 0, gpu.vertex_buffer(), 0, sizeof(Vertex));
  glVertexArrayElementBuffer(vao, grid.large_indices.id());  // it may have grown
  glBindVertexArray(vao);
  glBindBuffer(GL_DRAW_INDIRECT_BUFFER, grid.large_draw.id());
  glDrawElementsIndirect(GL_TRIANGLES, GL_UNSIGNED_INT, nullptr);
  glBindBuffer(GL_DRAW_INDIRECT_BUFFER, 0);
  glBindVertexArray(0);
  glVertexArrayVertexBuffer(vao, 0, 0, 0, sizeof(Vertex));
}

// The ranges of the triangles of the primitives `take` selects (adjacent ones merged), or, with
// `complement`, of every triangle outside them (so triangles of no primitive count as taken).
std::vector<TriangleRange> primitive_ranges(const Scene& scene, const std::vector<bool>& take, bool complement) {
  const std::size_t triangles = scene.indices.size() / 3;
  std::vector<TriangleRange> picked;
  for (std::size_t p = 0; p < scene.primitives.size() && p < take.size(); ++p) {
    if (!take[p]) continue;
    const Primitive& prim = scene.primitives[p];
    const std::size_t first = std::min<std::size_t>(prim.first_index / 3, triangles);
    const std::size_t count = std::min<std::size_t>(prim.index_count / 3, triangles - first);
    if (count > 0) picked.push_back({first, count});
  }
  std::sort(picked.begin(), picked.end(),
            [](const TriangleRange& a, const TriangleRange& b) { return a.first < b.first; });
  std::vector<TriangleRange> merged;
  for (const TriangleRange& r : picked) {
    if (!merged.empty() && r.first <= merged.back().first + merged.back().count) {
      merged.back().count = std::max(merged.back().count, r.first + r.count - merged.back().first);
    } else {
      merged.push_back(r);
    }
  }
  if (!complement) return merged;
  std::vector<TriangleRange> rest;
  std::size_t at = 0;
  for (const TriangleRange& r : merged) {
    if (r.first > at) rest.push_back({at, r.first - at});
    at = r.first + r.count;
  }
  if (at < triangles) rest.push_back({at, triangles - at});
  return rest;
}

// A posed scene's world grid in two parts (VoxelGrid::static_words): whether this build may copy
// the primitives that held still and voxelize only `moving`, (re)building the copy first where a
// primitive of it moved. False: build the whole grid (a scene not posed, another scene, shape,
// voxel_res or placement, the first build of one, or every primitive moving); that build's
// motions are recorded, so the next knows which moved.
bool static_part(gl::ProgramCache& programs, const VoxelizePass::Inputs& in, VoxelGrid& grid,
                 std::vector<TriangleRange>& moving) {
  const Scene& scene = in.draw.scene;
  const std::size_t n = scene.primitives.size();
  if (n == 0 || scene.motions.size() != n) {
    grid.static_scene.reset();
    return false;
  }
  const std::uint64_t shape = geometry_shape(scene.geometry_version);
  const bool same = grid.static_scene.lock() == in.draw.gpu.identity() && grid.static_shape == shape &&
                    grid.static_res == grid.res && grid.static_min == grid.grid_min &&
                    grid.static_size == grid.grid_size && grid.static_motions.size() == n;
  if (!same) {
    grid.static_scene = in.draw.gpu.identity();
    grid.static_shape = shape;
    grid.static_res = grid.res;
    grid.static_min = grid.grid_min;
    grid.static_size = grid.grid_size;
    grid.static_motions = scene.motions;
    grid.static_moving.assign(n, false);
    grid.static_built = false;
    return false;
  }
  bool rebuild = !grid.static_built;
  for (std::size_t p = 0; p < n; ++p) {
    if (!grid.static_moving[p] && scene.motions[p] != grid.static_motions[p]) {
      grid.static_moving[p] = true;
      rebuild = true;
    }
  }
  const std::vector<TriangleRange> still = primitive_ranges(scene, grid.static_moving, true);
  if (still.empty()) return false;  // everything moves: nothing to keep
  if (rebuild) {
    // The primitives still at their recorded motions, voxelized from their current vertices.
    if (!grid.static_words) grid.static_words = gl::Texture(new_word_grid(grid));
    const GLuint zero = 0;
    glClearTexImage(grid.static_words.id(), 0, GL_RED_INTEGER, GL_UNSIGNED_INT, &zero);
    voxelize_small_triangles(programs, in, grid, grid.static_words.id(), still);
    glMemoryBarrier(GL_SHADER_IMAGE_ACCESS_BARRIER_BIT | GL_TEXTURE_UPDATE_BARRIER_BIT);
    grid.static_built = true;
    ++grid.static_builds;
  }
  moving = primitive_ranges(scene, grid.static_moving, false);
  return true;
}

void build_world(gl::ProgramCache& programs, const VoxelizePass::Inputs& in, VoxelGrid& grid) {
  // A margin of one voxel keeps surfaces on the bounds inside the grid.
  const glm::vec3 ext = glm::max(in.draw.scene.bounds.extent(), glm::vec3(1e-3f));
  const glm::vec3 margin = ext / float(in.res);
  grid.grid_min = in.draw.scene.bounds.min - margin;
  grid.grid_size = ext + 2.0f * margin;
  const GLuint zero = 0;
  const bool compute = in.compute_pixels > 0 && !in.draw.scene.has_alpha_mask() && in.draw.gpu.index_count() >= 3;
  std::vector<TriangleRange> moving;
  if (compute && in.reuse_world && static_part(programs, in, grid, moving)) {
    // The primitives that held still from the kept copy; only the others are voxelized.
    glCopyImageSubData(grid.static_words.id(), GL_TEXTURE_3D, 0, 0, 0, 0, grid.texture.id(), GL_TEXTURE_3D, 0,
                       0, 0, 0, grid.res, grid.res, grid.word_layers());
    if (!moving.empty()) voxelize_small_triangles(programs, in, grid, grid.texture.id(), moving);
  } else if (compute) {
    glClearTexImage(grid.texture.id(), 0, GL_RED_INTEGER, GL_UNSIGNED_INT, &zero);
    voxelize_small_triangles(programs, in, grid, grid.texture.id(), {{0, in.draw.gpu.index_count() / 3}});
  } else {
    glClearTexImage(grid.texture.id(), 0, GL_RED_INTEGER, GL_UNSIGNED_INT, &zero);
    glBindImageTexture(bind::IMG_VOXEL_GRID, grid.texture.id(), 0, GL_TRUE, 0, GL_READ_WRITE, GL_R32UI);
    draw_scene(use_world_raster(programs, grid).id(), in.draw.scene, in.draw.gpu);
  }
  glMemoryBarrier(GL_SHADER_IMAGE_ACCESS_BARRIER_BIT);
  if (in.by_bricks) {
    build_occupancy_by_bricks(programs, grid);
  } else {
    build_occupancy(programs, grid);
    mark_every_brick(grid);
  }
  glMemoryBarrier(GL_TEXTURE_FETCH_BARRIER_BIT);
}

// Whether the world grid already holds this scene's current geometry; if not, records that it
// will.
bool world_is_current(const VoxelizePass::Inputs& in, VoxelGrid& grid) {
  const std::uint64_t masks = mask_versions(in.draw.scene);
  if (in.reuse_world && grid.built_scene.lock() == in.draw.gpu.identity() &&
      grid.built_geometry == in.draw.gpu.geometry_version() && grid.built_masks == masks) {
    return true;
  }
  grid.built_scene = in.draw.gpu.identity();
  grid.built_geometry = in.draw.gpu.geometry_version();
  grid.built_masks = masks;
  return false;
}

}  // namespace

void VoxelizePass::run(gl::ProgramCache& programs, const Inputs& in) {
  allocate(grid, in.space, in.res);
  if (in.space == VoxelSpace::world && world_is_current(in, grid)) return;
  ++grid.builds;
  glBindFramebuffer(GL_FRAMEBUFFER, grid.fbo.id());
  glViewport(0, 0, in.res, in.res);
  glDisable(GL_DEPTH_TEST);
  glDisable(GL_CULL_FACE);
  if (in.space == VoxelSpace::frustum) {
    build_frustum(programs, in, grid);
  } else {
    build_world(programs, in, grid);
  }
}

void bind_voxel_grid(unsigned program, const VoxelGrid& grid, int march_samples) {
  glUniform1i(glGetUniformLocation(program, "u_voxel_res"), grid.res);
  glUniform1i(glGetUniformLocation(program, "u_march_samples"), march_samples);
  if (grid.space == VoxelSpace::world) {
    glUniform3fv(glGetUniformLocation(program, "u_grid_min"), 1, glm::value_ptr(grid.grid_min));
    glUniform3fv(glGetUniformLocation(program, "u_grid_size"), 1, glm::value_ptr(grid.grid_size));
    glUniform1i(glGetUniformLocation(program, "u_occupancy_levels"), grid.occupancy_levels);
    glBindTextureUnit(bind::TEX_OCCUPANCY, grid.occupancy.id());
  } else {
    glUniformMatrix4fv(glGetUniformLocation(program, "u_voxel_view"), 1, GL_FALSE, glm::value_ptr(grid.view));
    glUniformMatrix4fv(glGetUniformLocation(program, "u_voxel_view_proj"), 1, GL_FALSE,
                       glm::value_ptr(grid.view_proj));
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, bind::SSBO_SLICE_RANGE, grid.slice_range.id());
    glUniform1f(glGetUniformLocation(program, "u_voxel_tan_half_fov"), grid.tan_half_fov);
  }
  glBindTextureUnit(bind::TEX_VOXELS, grid.texture.id());
}

}  // namespace arealight
