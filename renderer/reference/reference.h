// The CPU reference: the same VPLs and BRDF as the GPU, with exact visibility (ray-triangle tests
// through Embree) instead of the voxel grid; and a converged mode with many VPLs per light as
// ground truth. Pixels are shaded where primary rays through their centres hit.
#pragma once

#include <functional>
#include <string>

#include "renderer/image/image.h"
#include "renderer/scene/scene.h"
#include "renderer/settings.h"

namespace arealight {

enum class ReferenceMode { exact, converged };
const char* to_string(ReferenceMode m);
bool parse(const std::string& s, ReferenceMode& out);

struct ReferenceOptions {
  ReferenceMode mode = ReferenceMode::exact;
  int converged_vpls_per_light = 64 * 64;
  bool visibility = true;  // false: every VPL facing a point lights it (as --visibility none)
  int threads = 0;         // 0: one per core
  // Called with the share of rows done (0..1), from the worker threads, one call at a time.
  std::function<void(double)> progress;
};

struct ReferenceImage {
  Image radiance;    // RGBA32F linear (alpha: coverage)
  Image image;       // RGBA8 sRGB, tone mapped with the settings' exposure
  Image visibility;  // RGBA32F: share of the unshadowed irradiance (luminance) each pixel gets (r)
  int vpl_count = 0;
  double ms = 0.0;
};

// Uses settings.width/height/vpls/exposure. Throws std::runtime_error if Embree fails.
ReferenceImage render_reference(const Scene& scene, const Camera& camera,
                                const RenderSettings& settings, const ReferenceOptions& options = {});

}  // namespace arealight
