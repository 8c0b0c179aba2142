// Light samples: N virtual point lights spread over the scene's area lights in proportion to their
// power, stratified over each light. Placement is geometry only; the radiance of each VPL is its
// cell's mean over the light texture, computed here on the CPU (fill_vpl_radiance_cpu) or on the
// GPU (renderer/passes/light_samples_pass.h, shaders/vpl_radiance.comp).
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include <glm/glm.hpp>

#include "renderer/scene/scene.h"
#include "renderer/technique/vpl.h"

namespace arealight {

// A texture's mean (linear RGB) over the parallelogram centred on uv `c` with edges `cell_s` and
// `cell_t` (uv units), as the texture's wrap modes repeat it. An axis-aligned cell (a scale, offset
// or quarter-turn transform) is integrated exactly: each texel weighted by the part of it the
// cell covers (up to 128 texels a side; beyond, the middle texel of each of 128 blocks). A rotated
// one averages 16 x 16 nearest-texel taps over it.
glm::vec3 texture_cell_mean(const Texture& t, glm::vec2 c, glm::vec2 cell_s, glm::vec2 cell_t);

struct LightSampling {
  std::vector<VplRecord> vpls;
  struct Range {
    int light = -1;
    std::uint32_t first = 0;
    std::uint32_t count = 0;
    int grid_x = 0, grid_y = 0;  // for lights sampled on a grid (quads), else 0
    // Grid lights: the VPL of cell (x, y) is vpls[first + cell_index[y * grid_x + x]]. Their VPLs
    // are stored by square blocks of cells, so a block is one run of consecutive VPLs.
    std::vector<std::uint32_t> cell_index;
    // Grid lights: one cell's extent in the light texture's uv (after its transform) along the
    // grid's two axes; a VPL's radiance is the texture's mean over the parallelogram they span
    // around its uv. Zero for other lights (their VPLs read the mip level of their share).
    glm::vec2 cell_s{0.0f}, cell_t{0.0f};
  };
  std::vector<Range> ranges;
};

// Splits [0, vpls) into runs (first, count) that start where clusters start, each within
// `loop_budget` loop iterations of the gather: a VPL costs one, a cluster's start its size more
// plus `march_bound` (its visibility test). A cluster over the budget is a run of its own.
std::vector<std::pair<int, int>> vpl_runs(const LightSampling& sampling, long long loop_budget, int march_bound);

// Mean linear emitted radiance of a light per unit area (factor x strength x texture mean).
glm::vec3 light_mean_radiance(const Scene& scene, int light);

// Places `total` VPLs (at least one per light with power) over the area lights, then one per
// punctual light. Quads (two triangles forming a
// parallelogram) get a grid in texture space (16x16 for 256 over a square texture); other meshes
// get area-stratified samples. Radiance is the light's mean radiance until the GPU fills it.
// `visibility_samples` (0: every VPL) sets the visibility clusters (see cluster_size).
LightSampling place_vpls(const Scene& scene, int total, int visibility_samples = 0);

// The VPLs whose visibility the refinement compares between neighbouring texels: up to `n`
// indices, shared among the lights by VPL count, and stratified over each light: a quad's grid in
// both of its axes (a sub-grid of cell centres), a mesh's samples evenly through its list.
std::vector<int> refinement_subset(const LightSampling& sampling, int n = 32);

// Fills each VPL's radiance on the CPU by box-averaging its texture cell: the same values the
// GPU's mip lookup gives for power-of-two textures (the CPU reference uses it).
void fill_vpl_radiance_cpu(const Scene& scene, LightSampling& sampling);

// The material of area light `light` (a default one when its primitive has none), and the
// emissive texture of material `m` (null when it has none or its image is empty).
const Material& light_material(const Scene& scene, int light);
const Texture* light_texture(const Scene& scene, const Material& m);

}  // namespace arealight
