// Light samples: N virtual point lights spread over the scene's area lights in proportion to their
// power, stratified over each light. Placement is geometry only (CPU); the radiance of each VPL
// is read on the GPU from the light texture's mip level that matches its cell.
#pragma once

#include <cstdint>
#include <map>
#include <utility>
#include <vector>

#include <glm/glm.hpp>

#include "renderer/scene/scene.h"

namespace arealight {

// One VPL as the shaders read it (std430 `Vpl` in shaders/common.glsl).
struct VplRecord {
  glm::vec4 position_area;  // world position, patch area
  glm::vec4 normal_lod;     // unit normal (emitting side), light-texture mip level
  glm::vec4 radiance;       // rgb radiance of the patch
  glm::vec4 uv_light;       // texture coordinate, light index, 0
};
static_assert(sizeof(VplRecord) == 64);

struct LightSampling {
  std::vector<VplRecord> vpls;
  struct Range {
    int light = -1;
    std::uint32_t first = 0;
    std::uint32_t count = 0;
    int grid_x = 0, grid_y = 0;  // for lights sampled on a grid (quads), else 0
  };
  std::vector<Range> ranges;
};

// Mean linear emitted radiance of a light per unit area (factor x strength x texture mean).
glm::vec3 light_mean_radiance(const Scene& scene, int light);

// Places `total` VPLs (at least one per light with power). Quads (two triangles forming a
// parallelogram) get a grid in texture space (16x16 for 256 over a square texture); other meshes
// get area-stratified samples. Radiance is the light's mean radiance until the GPU fills it.
LightSampling place_vpls(const Scene& scene, int total);

// Fills each VPL's radiance on the CPU by box-averaging its texture cell: the same values the
// GPU's mip lookup gives for power-of-two textures (the CPU reference uses it).
void fill_vpl_radiance_cpu(const Scene& scene, LightSampling& sampling);

class GpuScene;
namespace gl {
class ProgramCache;
}

// Uploads the VPLs and runs the radiance compute pass; returns the buffer (binding 0 for gathers).
class LightSamplesPass {
 public:
  void run(gl::ProgramCache& programs, const Scene& scene, const GpuScene& gpu,
           const LightSampling& sampling);
  unsigned buffer() const { return buffer_; }
  std::size_t capacity() const { return capacity_; }
  ~LightSamplesPass();

 private:
  unsigned buffer_ = 0;
  std::size_t capacity_ = 0;
};

// Reads the GPU-filled VPLs back (tests, the reference).
std::vector<VplRecord> read_vpls(const LightSamplesPass& pass, std::size_t count);

}  // namespace arealight
