// Light samples on the GPU: uploads the frame's VPLs (placed by renderer/technique/light_sampling.h)
// and fills their radiance, each its cell's mean over the light texture, in vpl_radiance.comp.
#pragma once

#include <cstdint>
#include <vector>

#include "renderer/technique/light_sampling.h"
#include "renderer/technique/vpl.h"
#include "renderer/technique/vpl_cache.h"

namespace arealight {

class GpuScene;
namespace gl {
class ProgramCache;
}

// Uploads the VPLs and runs the radiance compute pass; returns the buffer (binding 0 for gathers).
// Uploads the VPLs and fills their radiance on the GPU. A frame whose VPLs, light textures (their
// uploads: GpuScene::texture_upload) and emission are those of the previous run keeps the buffer: the
// cell means are computed again only when something they depend on changed.
class LightSamplesPass {
 public:
  void run(gl::ProgramCache& programs, const Scene& scene, const GpuScene& gpu,
           const LightSampling& sampling);
  unsigned buffer() const { return buffer_; }
  std::size_t capacity() const { return capacity_; }
  // Forgets the previous run, so the next one computes (benchmarks of the pass itself).
  void invalidate() { last_vpls_.clear(), last_key_.clear(); }
  ~LightSamplesPass();

 private:
  unsigned buffer_ = 0;
  std::size_t capacity_ = 0;
  std::vector<VplRecord> last_vpls_;
  std::vector<std::uint64_t> last_key_;  // per range: what its radiance depends on besides the VPLs
};

// Reads the GPU-filled VPLs back (tests, the reference).
std::vector<VplRecord> read_vpls(const LightSamplesPass& pass, std::size_t count);

}  // namespace arealight
