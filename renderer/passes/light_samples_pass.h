// The light samples' GL pass: uploads the frame's VPLs (placed on the CPU: technique/light_sampling.h) and
// fills their radiance on the GPU (vpl_radiance.comp), into the buffer the gathers read.
#pragma once

#include <cstdint>
#include <vector>

#include "renderer/gl/objects.h"
#include "renderer/technique/light_sampling.h"
#include "renderer/passes/pass.h"
#include "renderer/stages.h"

namespace arealight {

class GpuScene;
namespace gl {
class ProgramCache;
}

// A frame whose VPLs, light textures (their uploads: GpuScene::texture_upload) and emission are
// those of the previous run keeps the buffer: the cell means are computed again only when
// something they depend on changed.
class LightSamplesPass {
 public:
  static constexpr const char* name = stage::light_samples;
  struct Inputs {
    const Scene& scene;
    const GpuScene& gpu;
    const LightSampling& sampling;
  };

  void run(gl::ProgramCache& programs, const Inputs& in);
  // The output: the VPLs (std430 VplRecord), bound at SSBO_VPLS by the passes that read them.
  unsigned buffer() const { return vpls_.id(); }
  std::size_t capacity() const { return capacity_; }
  NamedOutputs outputs() const { return {}; }  // a buffer, no texture
  // Forgets the previous run, so the next one computes (benchmarks of the pass itself).
  void invalidate() { last_vpls_.clear(), last_key_.clear(); }

 private:
  gl::Buffer vpls_;
  std::size_t capacity_ = 0;
  std::vector<VplRecord> last_vpls_;
  std::vector<std::uint64_t> last_key_;  // per range: what its radiance depends on besides the VPLs
};

// Reads the GPU-filled VPLs back (tests, the reference).
std::vector<VplRecord> read_vpls(const LightSamplesPass& pass, std::size_t count);

}  // namespace arealight
