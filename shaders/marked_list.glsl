// The compacted list of marked texels, one for all levels: the refinement appends every texel it
// marks (refine.frag), marked_args.comp sets the compute gather's dispatch from the count, and the
// compute gather (gather.comp) shades the listed texels. C++ twin: MarkedCounts in
// renderer/passes/compact.h. A texel is x | y << 15 | level << 28 (x, y in the flattened buffer).
const uint GATHER_GROUP = 64u;   // texels per group of the compute gather
const uint GROUP_ROW = 65535u;   // groups per row of its dispatch (GL's least maximum)
layout(std430, binding = SSBO_MARKED_COUNTS) buffer MarkedCounts {
  uint dispatch_groups[3];  // the compute gather's glDispatchComputeIndirect
  uint marked_count;        // texels listed
  uint level_marked[9];     // of them, at each level
};
layout(std430, binding = SSBO_MARKED_TEXELS) buffer MarkedTexels { uint texels[]; };

uint pack_marked(ivec2 p, int level) {
  return uint(p.x) | (uint(p.y) << 15) | (uint(level) << 28);
}
ivec2 marked_texel(uint entry) { return ivec2(entry & 0x7FFFu, (entry >> 15) & 0x1FFFu); }
int marked_level(uint entry) { return int(entry >> 28); }
