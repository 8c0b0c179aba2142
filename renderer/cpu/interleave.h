// Interleaved sampling for the CPU gather (RenderSettings::interleave = k > 1), of the family the
// paper cites: the texels of each aligned k x k block of a level gather one of k^2 subsets of the
// VPLs each, weighted k^2 (so each texel's expected value is unchanged), and a geometry-aware
// filter over the block joins them: a texel's value is the mean of the block's k^2 weighted subset
// sums, each taken from the block texel that gathered it where that texel's surface agrees with
// the texel's own (joinable), else gathered again at the texel itself. So the join never blends
// across a depth or normal discontinuity, and a block that straddles one costs at most the full
// gather.
//
// Marked texels at fine levels lie along discontinuities and are sparse: a block is interleaved
// only where all its k^2 texels are in the gather's list (and the level's image holds the whole
// block); the texels of any other block gather every VPL. So the coarse, dense levels are where
// interleaving pays; with temporal reuse a block with a reused texel gathers in full.
// Internal to renderer/cpu/.
#pragma once

#include <array>
#include <glm/glm.hpp>
#include <vector>

#include "renderer/technique/light_sampling.h"

namespace arealight::cpu {

// The subset of each VPL of `ls` in [0, k^2), or -1 for a punctual light (every texel gathers
// those, unweighted). A visibility cluster's VPLs share one subset, so a texel tests only its
// subset's clusters. Stratified over each light: a grid light's clusters (blocks of its cells, or
// single cells) by their block's position in the grid, subset (bx mod k) + k (by mod k), so every
// subset is a lattice over the whole light; a mesh light's clusters (its samples, stratified by
// area in list order) round-robin through the list.
std::vector<int> interleave_subsets(const LightSampling& ls, int k);

// The VPLs of subset `s` (their radiance times `weight`) followed by the punctual ones (weight
// 1), in their order in `vpls`; `subsets` as interleave_subsets gives.
std::vector<VplRecord> subset_vpls(const std::vector<VplRecord>& vpls,
                                   const std::vector<int>& subsets, int s, float weight);

// The subset texel (x, y) of a level gathers: its place in its k x k block, x mod k + k (y mod k);
// -1 where the block is not interleaved. `listed(x, y)` says whether a texel of the level is in
// the gather's list; the level is w x h.
template <class Listed>
int block_subset(int x, int y, int w, int h, int k, Listed&& listed) {
  const int bx = x - x % k, by = y - y % k;
  if (bx + k > w || by + k > h) return -1;
  for (int dy = 0; dy < k; ++dy)
    for (int dx = 0; dx < k; ++dx)
      if (!listed(bx + dx, by + dy)) return -1;
  return (x - bx) + k * (y - by);
}

// Where the filter at texel (x, y) looks for subset q's sum: the offsets to the four nearest
// texels whose place in their block is q's (two per axis), nearest first; of two as near along an
// axis, the one in (x, y)'s own block first. One of them is always in its own block, so with
// k = 2 the filter joins the aligned block, and with k = 4 a texel at a block's corner takes half
// of its subsets from the neighbouring block, a texel and a half nearer on average. A candidate
// counts only where it gathered q (an interleaved block) and is joinable.
std::array<glm::ivec2, 4> join_candidates(int x, int y, int q, int k);

// The filter's geometry test: whether texel b's subset sum may stand for texel a's. Both covered;
// each lies within depth_threshold (relative to the nearer view depth) of the other's tangent
// plane, the paper's depth test made independent of the surface's slope (neighbours on one plane
// agree at any level); their normals turn by at most normal_threshold (1 - cos), its normal test.
// `pa`, `pb`: world position and view depth; `na`, `nb`: unit normals.
bool joinable(glm::vec4 pa, glm::vec3 na, glm::vec4 pb, glm::vec3 nb, float depth_threshold,
              float normal_threshold);

}  // namespace arealight::cpu
