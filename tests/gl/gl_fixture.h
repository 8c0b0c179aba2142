// Shared set-up for tests on a real GL context (llvmpipe here): one context per test process.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <string>

#include "renderer/gl/context.h"
#include "renderer/technique/multires_layout.h"
#include "renderer/pipeline.h"
#include "renderer/scene/build.h"
#include "renderer/scene/gltf.h"
#include "renderer/scene/scene.h"

namespace arealight::testing {

class GlTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (!context_) context_ = gl::Context::create();
    if (!pipeline_) pipeline_ = std::make_unique<Pipeline>(*context_);
  }
  static void TearDownTestSuite() {
    pipeline_.reset();
    context_.reset();
  }
  Pipeline& pipeline() { return *pipeline_; }
  gl::Context& context() { return *context_; }

  static inline std::unique_ptr<gl::Context> context_;
  static inline std::unique_ptr<Pipeline> pipeline_;
};

// The shared Cornell box (../shared/scenes), the scene most GL tests check besides the demo; a
// failed load fails the test that asked for it.
inline Scene cornell_box() {
  Scene s;
  const GltfResult r = load_gltf_file(
      std::string(AREALIGHT_SHARED_SCENES) + "/cornell-box-original/CornellBox-Original.glb", s);
  EXPECT_TRUE(r.ok) << r.error;
  return s;
}

// FidelityTest.AWallInTheGridsLastVoxelsBlocksAtEveryVoxelResolution's scene: a floor 10 x 10
// with a wall across its last x in [9.75, 10], in the world grid's last voxels (and its last brick
// when voxel_res is not a multiple of 32), between a receiver at z = 0.5 and a narrow light at z = 9.
inline Scene wall_in_the_last_voxels() {
  Scene s;
  const int white = add_material(s, "white", {0.8f, 0.8f, 0.8f}, 1.0f);
  add_quad(s, "floor", white, {0, 0, 10}, {10, 0, 10}, {10, 0, 0}, {0, 0, 0});
  add_quad(s, "receiver", white, {9.5f, 0, 0.5f}, {10, 0, 0.5f}, {10, 1, 0.5f}, {9.5f, 1, 0.5f});
  add_quad(s, "wall", white, {9.75f, 0, 5}, {10, 0, 5}, {10, 1.5f, 5}, {9.75f, 1.5f, 5});
  s.add_rect_light("strip", {9.9f, 0.5f, 9.0f}, {0, 0, -1}, {0, 1, 0}, {0.1f, 0.4f}, glm::vec3(1.0f), 400.0f);
  s.finalize();
  return s;
}

// The scene's first camera, or one framing its bounds.
inline Camera first_camera(const Scene& s) { return s.cameras.empty() ? frame_bounds(s.bounds) : s.cameras[0]; }

// RGB of pixel (x, y) (top-left origin) of a float or 8-bit image.
inline glm::vec3 pixel(const Image& im, int x, int y) {
  const std::size_t i = (std::size_t(y) * std::size_t(im.width) + std::size_t(x)) * 4;
  if (im.is_float()) return {im.rgba32f[i], im.rgba32f[i + 1], im.rgba32f[i + 2]};
  return glm::vec3(im.rgba8[i], im.rgba8[i + 1], im.rgba8[i + 2]) / 255.0f;
}

// PSNR of linear radiance over the pixels that show no emitter within `margin` pixels in
// `emission` (emission is added after the gather, the same in both; at emitters' edges
// rasterisation and ray casting differ by a pixel of bright emission, which a margin of 1 leaves
// out); peak: the reference's largest kept value. Infinite when the images agree.
inline double psnr_away_from_emitters(const Image& test, const Image& ref, const Image& emission, int margin) {
  const int w = ref.width, h = ref.height;
  double se = 0.0, peak = 0.0;
  std::size_t n = 0;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      bool near_emitter = false;
      for (int dy = -margin; dy <= margin; ++dy)
        for (int dx = -margin; dx <= margin; ++dx) {
          const glm::vec3 e = pixel(emission, std::clamp(x + dx, 0, w - 1), std::clamp(y + dy, 0, h - 1));
          near_emitter = near_emitter || e.r + e.g + e.b > 0.0f;
        }
      if (near_emitter) continue;
      const glm::vec3 a = pixel(test, x, y), b = pixel(ref, x, y);
      for (int k = 0; k < 3; ++k) {
        se += double(a[k] - b[k]) * double(a[k] - b[k]);
        peak = std::max(peak, double(b[k]));
      }
      n += 3;
    }
  }
  if (se <= 0.0) return std::numeric_limits<double>::infinity();
  return 10.0 * std::log10(peak * peak / (se / double(n)));
}

// Mean RGB over a rectangle.
inline glm::vec3 mean_rgb(const Image& im, int x0, int y0, int x1, int y1) {
  glm::dvec3 s(0.0);
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) s += glm::dvec3(pixel(im, x, y));
  return glm::vec3(s / double((x1 - x0) * (y1 - y0)));
}

// A camera from its eye, target, vertical field of view and up vector.
inline Camera look_at(glm::vec3 eye, glm::vec3 target, float fov_deg, glm::vec3 up = {0.0f, 1.0f, 0.0f}) {
  Camera c;
  c.eye = eye;
  c.target = target;
  c.up = up;
  c.yfov_deg = fov_deg;
  return c;
}

// The level each pixel's lighting came from, read back from the levels view (-1: background).
inline std::vector<int> decode_levels(const Image& view) {
  std::vector<int> out(view.pixel_count(), -1);
  for (std::size_t i = 0; i < view.pixel_count(); ++i) {
    const glm::vec3 c(view.rgba8[i * 4] / 255.0f, view.rgba8[i * 4 + 1] / 255.0f, view.rgba8[i * 4 + 2] / 255.0f);
    if (c == glm::vec3(0.0f)) continue;
    float best = 1e9f;
    for (int L = 0; L < 9; ++L) {
      const float d = glm::length(c - glm::vec3(kLevelPalette[L][0], kLevelPalette[L][1], kLevelPalette[L][2]));
      if (d < best) {
        best = d;
        out[i] = L;
      }
    }
  }
  return out;
}

// Settings for small, fast test frames.
inline RenderSettings small_settings(int size = 128, int vpls = 64) {
  RenderSettings s;
  s.width = size;
  s.height = size;
  s.vpls = vpls;
  // These tests check the GL pipeline (auto would pick the CPU one on llvmpipe); the CPU
  // backend's own tests are in cpu_backend_test.cpp.
  s.backend = Backend::gl;
  return s;
}

}  // namespace arealight::testing
