// The compacted list of marked texels: every texel of the flattened buffer that the refinement
// marks, appended by the refinement itself (shaders/refine.frag) to one list for all levels,
// counted per level, with the indirect dispatch of the compute gather over them
// (GatherPath::compacted). The refinement's stencil marks the same texels.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "renderer/gl/objects.h"

namespace arealight {

struct MultiresLayout;
namespace gl {
class ProgramCache;
}

// The list's counts as the shaders hold them (shaders/marked_list.glsl).
struct MarkedCounts {
  std::uint32_t dispatch_groups[3];  // the compute gather's glDispatchComputeIndirect
  std::uint32_t count;               // texels listed
  std::uint32_t level[9];            // of them, at each level
};

// One listed texel, decoded: its place in the flattened buffer and its level.
struct MarkedTexel {
  int x = 0, y = 0, level = 0;
};

struct MarkedList {
  gl::Buffer texels;         // one uint per listed texel: x | y << 15 | level << 28
  gl::Buffer counts;         // MarkedCounts
  std::size_t capacity = 0;  // texels the list holds: every texel of every level
  bool valid = false;        // it holds the last refinement's texels

  // Whether `layout` can be listed: its coordinates within the packing, and its texels within GL's
  // storage block size (llvmpipe's is 128 MiB: frames past about 5000^2 are not listed, and the
  // gather falls back to the stencil).
  static bool fits(const MultiresLayout& layout);
  // Empties the list, sized for `layout`, which must fit (allocated when the size changes), and
  // binds it for the refinement's draws to append to.
  void begin(const MultiresLayout& layout);
  // After the draws: sets the compute gather's dispatch from the count.
  void end(gl::ProgramCache& programs);
  // Read back (after the frame: these stall until the GPU is done).
  MarkedCounts read_counts() const;
  std::vector<MarkedTexel> read_texels() const;
};

// The texels of every level of `layout`, which bounds how many can be marked.
std::size_t level_texels(const MultiresLayout& layout);

}  // namespace arealight
