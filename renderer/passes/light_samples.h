// Light samples: N virtual point lights spread over the scene's area lights in proportion to their
// power, stratified over each light. Placement is geometry only (CPU); the radiance of each VPL
// is its cell's mean over the light texture, computed on the GPU (vpl_radiance.comp) or the CPU.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <utility>
#include <vector>

#include <glm/glm.hpp>

#include "renderer/scene/scene.h"

namespace arealight {

// One VPL as the shaders read it (std430 `Vpl` in shaders/common.glsl).
struct VplRecord {
  glm::vec4 position_area;  // world position, patch area
  glm::vec4 normal_lod;     // unit normal (emitting side), light-texture mip level
  glm::vec4 radiance;       // rgb radiance of the patch; w: the kind (below)
  glm::vec4 uv_light;       // texture coordinate, light index, cluster size (see below)
};
static_assert(sizeof(VplRecord) == 64);

// radiance.w. Punctual lights (KHR_lights_punctual) are VPLs of their own after the area lights'
// ones, each a visibility cluster of one, outside LightSampling::ranges (their values are final):
// - kVplPoint: position_area = (position, range or 0 for infinite), normal_lod = (spot axis, the
//   way it shines; 0 for a point light), uv_light = (cone scale, cone offset, -1, 1), rgb the
//   intensity (candela x colour).
// - kVplDirectional: position_area = (the way it travels, length of its visibility segment),
//   rgb the illuminance (lux x colour).
inline constexpr float kVplArea = 1.0f;
inline constexpr float kVplPoint = 2.0f;
inline constexpr float kVplDirectional = 3.0f;
inline bool is_punctual(const VplRecord& v) { return v.radiance.w > 1.5f; }

// What a VPL gives a surface at x with normal n: irradiance (0 when it does not reach), and the
// unit direction l towards it. The same terms as vpl_irradiance in shaders/common.glsl.
glm::vec3 vpl_irradiance(const VplRecord& v, glm::vec3 x, glm::vec3 n, glm::vec3& l);
// The point a VPL's visibility test aims at from x (for a directional light, far along its
// reverse direction).
glm::vec3 vpl_target(const VplRecord& v, glm::vec3 x);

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

// Visibility clusters: a VPL whose uv_light.w is k > 0 starts a run of k consecutive VPLs (a block
// of a grid light's cells, or one VPL of a mesh light) that share one visibility test, towards the
// block's centre. place_vpls sizes the blocks so that each light has about `visibility_samples`
// of them, with sides a power of two: on a grid that doubles with the VPL count the blocks' centres
// are the same visibility directions whatever the count, so light converges as VPLs are added
// while the visibility cost stays put.
inline int cluster_size(const VplRecord& v) { return int(v.uv_light.w); }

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

// The frame's VPL set kept from frame to frame (placement, and on the CPU the light textures' cell
// means) while nothing it is made from changes. Its key: the owner (the scene's GPU or Embree copy,
// held weakly: a new copy, even at a freed one's address, is another owner), the geometry version
// and arrays, the bounds, every area light (primitive, area, its material's emission, texture and
// uv transform, the texture's version and size), every punctual light, the VPL count and the
// visibility clusters. A texture edit bumps its version; a light edit changes the lights' values.
class VplCache {
 public:
  // The VPLs of `scene` for `total` and `visibility_samples`, placed anew (and `fill` run on them)
  // only when the key changed; `reused` says which. A null owner never reuses.
  template <class Fill>
  const LightSampling& get(const std::shared_ptr<const void>& owner, const Scene& scene, int total,
                           int visibility_samples, Fill fill, bool& reused) {
    std::vector<std::uint64_t> key = make_key(scene, total, visibility_samples);
    reused = valid_ && owner && owner_.lock() == owner && key == key_;
    if (!reused) {
      valid_ = false;
      sampling_ = place_vpls(scene, total, visibility_samples);
      fill(sampling_);
      key_ = std::move(key);
      owner_ = owner;
      valid_ = true;
      ++builds_;
    }
    return sampling_;
  }
  std::uint64_t builds() const { return builds_; }  // sets placed so far

 private:
  static std::vector<std::uint64_t> make_key(const Scene& scene, int total, int visibility_samples);
  std::weak_ptr<const void> owner_;
  std::vector<std::uint64_t> key_;
  LightSampling sampling_;
  bool valid_ = false;
  std::uint64_t builds_ = 0;
};

}  // namespace arealight
