// Discontinuities: per-pixel depth/normal/coverage marks from the G-buffer, and their pyramid
// (max of marks, per-component min/max of normals) so a coarse texel knows whether any
// discontinuity lies in its footprint.
#pragma once

#include "renderer/gl/objects.h"

namespace arealight {

struct GBuffer;
namespace gl {
class ProgramCache;
}

struct DiscontinuityPyramid {
  int width = 0, height = 0, levels = 0;
  gl::Texture marks;       // RGBA8: depth edge, normal edge, coverage
  gl::Texture normal_min;  // RGBA16F
  gl::Texture normal_max;  // RGBA16F
  void resize(int w, int h, int levels);
};

struct DiscontinuitySettings {
  float depth_threshold = 0.1f;
  float normal_threshold = 0.1f;
};

void run_discontinuity(gl::ProgramCache& programs, const GBuffer& gb, const DiscontinuitySettings& s,
                       DiscontinuityPyramid& out);

}  // namespace arealight
