// G-buffer: the scene rasterised from the camera into world position + linear depth, normal +
// roughness, base colour + metallic, and emission. Targets have a full mip chain so the
// multiresolution levels can read their own resolution.
#pragma once

#include <glm/glm.hpp>

#include "renderer/gl/objects.h"
#include "renderer/passes/pass.h"
#include "renderer/scene/scene.h"
#include "renderer/stages.h"
#include "renderer/technique/camera.h"

namespace arealight {

class GpuScene;
namespace gl {
class ProgramCache;
}

struct GBuffer {
  int width = 0, height = 0, levels = 1;
  gl::Texture position;  // RGBA32F
  gl::Texture normal;    // RGBA16F
  gl::Texture albedo;    // RGBA16F
  gl::Texture emission;  // RGBA16F: emitted radiance, dielectric specular F0
  gl::Texture depth;     // DEPTH24_STENCIL8
  gl::Framebuffer fbo;

  void resize(int w, int h);
};

// Sets a material's per-texture uv sets and transforms (u_uv_transform[5], u_uv_set[5]: base,
// metallic-roughness, emissive, normal, occlusion) and its alpha mask (u_alpha_mask,
// u_alpha_cutoff) on the bound program. The voxelization reads the same uniforms.
void set_uv_uniforms(unsigned program, const Material& m);

// What a pass that rasterises the scene draws: the scene, its GPU copy, and the camera.
struct SceneDraw {
  const Scene& scene;
  const GpuScene& gpu;
  const CameraMatrices& cam;
};

// Rasterises the scene from the camera into `gbuffer` (sized to the frame); with `mips`, also
// downsamples it into its mips (for the coarse levels of the multiresolution buffer).
struct GBufferPass {
  static constexpr const char* name = stage::gbuffer;
  struct Inputs {
    SceneDraw draw;
    int width = 0, height = 0;
    bool mips = false;
  };
  GBuffer gbuffer;  // outputs: position, normal, albedo, emission

  void run(gl::ProgramCache& programs, const Inputs& in);
  NamedOutputs outputs() const;
};

}  // namespace arealight
