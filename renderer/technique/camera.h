// The camera's matrices for a frame: view, projection and their product, with near and far planes
// fitted to the scene. The G-buffer pass rasterises with them; the CPU paths cast their primary
// rays through their inverse.
#pragma once

#include <glm/glm.hpp>

#include "renderer/scene/scene.h"

namespace arealight {

struct CameraMatrices {
  glm::mat4 view{1.0f};
  glm::mat4 proj{1.0f};
  glm::mat4 view_proj{1.0f};
  glm::vec3 eye{0.0f};
  float znear = 0.01f, zfar = 100.0f;
};

// Near and far planes fitted to the scene's bounds.
CameraMatrices camera_matrices(const Camera& camera, const Bounds& bounds, float aspect);

// Anti-aliasing sample k of `samples`: its sub-pixel offset, in pixels from the centre, the same
// on both backends (one sample: none). The pixel filter is a Blackman-Harris window 3 px wide:
// each axis maps a Halton (2, 3) point through the window's inverse CDF, so the samples' plain
// mean is the filtered pixel. The width was measured against Cycles' default filter
// (Blackman-Harris, "width 1.5"): on the Cornell box at 16 samples, windows of 1.5, 2, 2.5, 3 and
// 3.5 px scored 37.4, 37.7, 37.9, 38.1 and 38.1 dB, a box 37.8 (docs/validation.md). The points
// are the same every frame, so edges do not crawl as the camera moves.
glm::vec2 aa_sample_offset(int k, int samples);

// The camera's projection moved by `offset` pixels on a w x h image (a shear of clip x, y by a
// constant NDC step): the rasteriser and the primary rays see the same sub-pixel shift.
CameraMatrices jittered(CameraMatrices cam, glm::vec2 offset, int w, int h);

}  // namespace arealight
