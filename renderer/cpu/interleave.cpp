#include "renderer/cpu/interleave.h"

#include <algorithm>
#include <cmath>

namespace arealight::cpu {

namespace {

// A grid light's clusters: each VPL's subset from the cell of the cluster's first VPL. Blocks
// start at multiples of the block side, so the side along an axis is the least non-zero start.
void grid_subsets(const LightSampling& ls, const LightSampling::Range& r, int k,
                  std::vector<int>& out) {
  const int gx = r.grid_x, gy = r.grid_y;
  std::vector<glm::ivec2> cell(r.count, glm::ivec2(0));
  for (int j = 0; j < gy; ++j)
    for (int i = 0; i < gx; ++i)
      cell[r.cell_index[std::size_t(j) * std::size_t(gx) + std::size_t(i)]] = {i, j};
  int sx = gx, sy = gy;
  for (std::uint32_t v = 0; v < r.count; ++v) {
    if (cluster_size(ls.vpls[r.first + v]) <= 0) continue;
    if (cell[v].x > 0) sx = std::min(sx, cell[v].x);
    if (cell[v].y > 0) sy = std::min(sy, cell[v].y);
  }
  int current = 0;
  for (std::uint32_t v = 0; v < r.count; ++v) {
    if (cluster_size(ls.vpls[r.first + v]) > 0)
      current = (cell[v].x / std::max(sx, 1)) % k + k * ((cell[v].y / std::max(sy, 1)) % k);
    out[r.first + v] = current;
  }
}

// Along one axis, the offsets from p to the two nearest positions of residue r mod k, nearest
// first; of two as near, the one in p's block (p - p mod k .. + k - 1) first.
std::array<int, 2> nearest_offsets(int p, int r, int k) {
  const int m = p % k;
  const int d = ((r - m) % k + k) % k;  // forward, in [0, k)
  if (d == 0) return {0, -k};
  const int back = d - k;
  if (d < -back) return {d, back};
  if (d > -back) return {back, d};
  return m + d < k ? std::array<int, 2>{d, back} : std::array<int, 2>{back, d};
}

}  // namespace

std::array<glm::ivec2, 4> join_candidates(int x, int y, int q, int k) {
  const std::array<int, 2> ox = nearest_offsets(x, q % k, k), oy = nearest_offsets(y, q / k, k);
  std::array<glm::ivec2, 4> c = {glm::ivec2(ox[0], oy[0]), glm::ivec2(ox[1], oy[0]),
                                 glm::ivec2(ox[0], oy[1]), glm::ivec2(ox[1], oy[1])};
  std::stable_sort(c.begin(), c.end(), [](glm::ivec2 a, glm::ivec2 b) {
    return a.x * a.x + a.y * a.y < b.x * b.x + b.y * b.y;
  });
  return c;
}

std::vector<int> interleave_subsets(const LightSampling& ls, int k) {
  std::vector<int> out(ls.vpls.size(), -1);
  for (const LightSampling::Range& r : ls.ranges) {
    if (r.first + r.count > ls.vpls.size()) continue;
    const bool grid = r.grid_x > 0 && r.grid_y > 0 &&
                      r.cell_index.size() == std::size_t(r.grid_x) * std::size_t(r.grid_y) &&
                      std::size_t(r.count) == r.cell_index.size();
    if (grid) {
      grid_subsets(ls, r, k, out);
      continue;
    }
    int cluster = -1;
    for (std::uint32_t v = 0; v < r.count; ++v) {
      if (cluster_size(ls.vpls[r.first + v]) > 0 || cluster < 0) ++cluster;
      out[r.first + v] = cluster % (k * k);
    }
  }
  return out;
}

std::vector<VplRecord> subset_vpls(const std::vector<VplRecord>& vpls,
                                   const std::vector<int>& subsets, int s, float weight) {
  std::vector<VplRecord> out;
  for (std::size_t i = 0; i < vpls.size(); ++i) {
    if (subsets[i] == s) {
      VplRecord v = vpls[i];
      v.radiance = glm::vec4(glm::vec3(v.radiance) * weight, v.radiance.w);
      out.push_back(v);
    } else if (subsets[i] < 0) {
      out.push_back(vpls[i]);
    }
  }
  return out;
}

bool joinable(glm::vec4 pa, glm::vec3 na, glm::vec4 pb, glm::vec3 nb, float depth_threshold,
              float normal_threshold) {
  if (pa.w <= 0.0f || pb.w <= 0.0f) return false;
  if (1.0f - glm::dot(na, nb) > normal_threshold) return false;
  const glm::vec3 d = glm::vec3(pb) - glm::vec3(pa);
  const float limit = depth_threshold * std::min(pa.w, pb.w);
  return std::abs(glm::dot(na, d)) <= limit && std::abs(glm::dot(nb, d)) <= limit;
}

}  // namespace arealight::cpu
