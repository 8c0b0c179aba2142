#include "renderer/technique/camera.h"

#include <algorithm>
#include <cmath>
#include <glm/gtc/matrix_transform.hpp>

namespace arealight {

CameraMatrices camera_matrices(const Camera& camera, const Bounds& bounds, float aspect) {
  CameraMatrices m;
  m.eye = camera.eye;
  glm::vec3 up = camera.up;
  const glm::vec3 fwd = camera.target - camera.eye;
  if (glm::length(glm::cross(glm::normalize(fwd), glm::normalize(up))) < 1e-4f) up = {0, 0, 1};
  m.view = glm::lookAt(camera.eye, camera.target, up);
  // Fit the depth range to the scene: the farthest corner of the bounds, and a near plane a
  // small fraction of it (never beyond what the camera asked for).
  float far_d = 0.0f;
  for (int i = 0; i < 8; ++i) {
    const glm::vec3 c((i & 1) ? bounds.max.x : bounds.min.x, (i & 2) ? bounds.max.y : bounds.min.y,
                      (i & 4) ? bounds.max.z : bounds.min.z);
    far_d = std::max(far_d, glm::length(c - camera.eye));
  }
  m.zfar = std::max(far_d * 1.05f, 1e-3f);
  m.znear = std::clamp(m.zfar * 1e-4f, 1e-4f, std::max(camera.znear, 1e-4f));
  m.proj = glm::perspective(glm::radians(camera.yfov_deg), aspect, m.znear, m.zfar);
  m.view_proj = m.proj * m.view;
  return m;
}

namespace {

// aa_sample_offset's filter width, in pixels.
constexpr float kFilterWidth = 3.0f;

// The Blackman-Harris window's CDF over t in [0, 1] (t = x / width + 1/2), normalised to 1 at t = 1.
double blackman_harris_cdf(double t) {
  constexpr double a0 = 0.35875, a1 = 0.48829, a2 = 0.14128, a3 = 0.01168;
  constexpr double two_pi = 6.283185307179586;
  const double integral = a0 * t - a1 * std::sin(two_pi * t) / two_pi +
                          a2 * std::sin(2.0 * two_pi * t) / (2.0 * two_pi) -
                          a3 * std::sin(3.0 * two_pi * t) / (3.0 * two_pi);
  return integral / a0;
}

// The offset in pixels whose filter CDF is u (bisection: the CDF is monotonic).
float filter_offset(double u) {
  double lo = 0.0, hi = 1.0;
  for (int i = 0; i < 40; ++i) {
    const double mid = 0.5 * (lo + hi);
    (blackman_harris_cdf(mid) < u ? lo : hi) = mid;
  }
  return float((0.5 * (lo + hi) - 0.5) * kFilterWidth);
}

}  // namespace

glm::vec2 aa_sample_offset(int k, int samples) {
  if (samples <= 1) return glm::vec2(0.0f);
  auto halton = [](int i, int base) {
    double f = 1.0, r = 0.0;
    for (; i > 0; i /= base) {
      f /= double(base);
      r += f * double(i % base);
    }
    return r;
  };
  return {filter_offset(halton(k + 1, 2)), filter_offset(halton(k + 1, 3))};
}

CameraMatrices jittered(CameraMatrices cam, glm::vec2 offset, int w, int h) {
  cam.proj[2][0] += 2.0f * offset.x / float(w);
  cam.proj[2][1] += 2.0f * offset.y / float(h);
  cam.view_proj = cam.proj * cam.view;
  return cam;
}

}  // namespace arealight
