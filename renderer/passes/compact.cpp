#include "renderer/passes/compact.h"

#include <algorithm>

#include "renderer/gl/bindings.h"
#include "renderer/gl/program.h"
#include "renderer/technique/multires_layout.h"

namespace arealight {

namespace {

// The packing of a listed texel (shaders/marked_list.glsl): 15 bits of x, 13 of y, 4 of level.
constexpr int kMaxListedWidth = 1 << 15, kMaxListedHeight = 1 << 13, kMaxListedLevels = 9;

}  // namespace

std::size_t level_texels(const MultiresLayout& layout) {
  std::size_t n = 0;
  for (const glm::ivec4& r : layout.rects) n += std::size_t(r.z) * std::size_t(r.w);
  return n;
}

bool MarkedList::fits(const MultiresLayout& layout) {
  if (layout.width > kMaxListedWidth || layout.height > kMaxListedHeight ||
      layout.levels() > kMaxListedLevels) {
    return false;
  }
  GLint64 max_block = 0;
  glGetInteger64v(GL_MAX_SHADER_STORAGE_BLOCK_SIZE, &max_block);
  return max_block > 0 && level_texels(layout) * sizeof(std::uint32_t) <= std::size_t(max_block);
}

void MarkedList::begin(const MultiresLayout& layout) {
  const std::size_t need = level_texels(layout);
  if (need != capacity || !texels) {
    texels = gl::make_buffer(GLsizeiptr(need * sizeof(std::uint32_t)), nullptr, 0);
    capacity = need;
  }
  if (!counts) counts = gl::make_buffer(sizeof(MarkedCounts), nullptr, GL_DYNAMIC_STORAGE_BIT);
  const MarkedCounts zero{{0, 1, 1}, 0, {}};
  glNamedBufferSubData(counts.id(), 0, sizeof(zero), &zero);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, bind::SSBO_MARKED_TEXELS, texels.id());
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, bind::SSBO_MARKED_COUNTS, counts.id());
}

void MarkedList::end(gl::ProgramCache& programs) {
  glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT);
  programs.get({"marked_args.comp"}).use();
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, bind::SSBO_MARKED_COUNTS, counts.id());
  glDispatchCompute(1, 1, 1);
  glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT | GL_COMMAND_BARRIER_BIT |
                  GL_BUFFER_UPDATE_BARRIER_BIT);
}

MarkedCounts MarkedList::read_counts() const {
  MarkedCounts c{};
  glGetNamedBufferSubData(counts.id(), 0, sizeof(c), &c);
  return c;
}

std::vector<MarkedTexel> MarkedList::read_texels() const {
  const MarkedCounts c = read_counts();
  const std::size_t n = std::min<std::size_t>(c.count, capacity);
  std::vector<std::uint32_t> raw(n);
  if (n > 0) {
    glGetNamedBufferSubData(texels.id(), 0, GLsizeiptr(n * sizeof(std::uint32_t)), raw.data());
  }
  std::vector<MarkedTexel> out;
  out.reserve(n);
  for (std::uint32_t e : raw) {
    out.push_back({int(e & 0x7FFFu), int((e >> 15) & 0x1FFFu), int(e >> 28)});
  }
  return out;
}

}  // namespace arealight
