// Shared set-up for tests on a real GL context (llvmpipe here): one context per test process.
#pragma once

#include <gtest/gtest.h>

#include <memory>

#include "renderer/gl/context.h"
#include "renderer/pipeline.h"
#include "renderer/scene/build.h"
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

// RGB of pixel (x, y) (top-left origin) of a float or 8-bit image.
inline glm::vec3 pixel(const Image& im, int x, int y) {
  const std::size_t i = (std::size_t(y) * std::size_t(im.width) + std::size_t(x)) * 4;
  if (im.is_float()) return {im.rgba32f[i], im.rgba32f[i + 1], im.rgba32f[i + 2]};
  return glm::vec3(im.rgba8[i], im.rgba8[i + 1], im.rgba8[i + 2]) / 255.0f;
}

// Mean RGB over a rectangle.
inline glm::vec3 mean_rgb(const Image& im, int x0, int y0, int x1, int y1) {
  glm::dvec3 s(0.0);
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) s += glm::dvec3(pixel(im, x, y));
  return glm::vec3(s / double((x1 - x0) * (y1 - y0)));
}

// Settings for small, fast test frames.
inline RenderSettings small_settings(int size = 128, int vpls = 64) {
  RenderSettings s;
  s.width = size;
  s.height = size;
  s.vpls = vpls;
  return s;
}

}  // namespace arealight::testing
