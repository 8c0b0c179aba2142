#version 450 core
// Refinement: drawn once per level over its block of the flattened buffer; fragments that are not
// discarded set the stencil to 1 and (MARKED_LIST) append their texel to the list of marked texels
// (one list for all levels, which the compute gather reads). A texel of level L is used when its footprint holds
// no discontinuity but its parent's does; the coarsest level wherever it has none; level 0 at the
// discontinuities themselves. Texels seeing only background are never used.
#include "multires.glsl"
#ifdef MARKED_LIST
#include "marked_list.glsl"
#endif
uniform int u_level;

void main() {
  ivec2 t = ivec2(gl_FragCoord.xy) - u_level_rect[u_level].xy;
  if (!footprint_covered(t, u_level)) discard;
  int coarsest = u_level_count - 1;
  bool parent_discontinuous = u_level == coarsest || discontinuous(t / 2, u_level + 1);
  bool used = parent_discontinuous && (u_level == 0 || !discontinuous(t, u_level));
  if (!used) discard;
#ifdef MARKED_LIST
  uint at = atomicAdd(marked_count, 1u);
  atomicAdd(level_marked[u_level], 1u);
  if (at < uint(texels.length())) texels[at] = pack_marked(ivec2(gl_FragCoord.xy), u_level);
#endif
}
