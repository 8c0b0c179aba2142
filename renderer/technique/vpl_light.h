// One VPL's light at a receiving surface point: the step every gather repeats per VPL. Its GLSL
// twin is gather_vpl in shaders/gather.glsl, with the same terms in the same order; the CPU
// backend's SIMD loop (renderer/cpu/kernels.cpp) unrolls the same for area VPLs.
#pragma once

#include <glm/glm.hpp>

#include "renderer/technique/brdf.h"
#include "renderer/technique/vpl.h"

namespace arealight {

// One receiver: position, unit normal, unit direction to the eye, roughness, specular F0.
struct Receiver {
  glm::vec3 x, n, v;
  float roughness;
  glm::vec3 f0;
};

struct GatherSum {
  glm::vec3 irradiance{0.0f};  // shadowed
  glm::vec3 specular{0.0f};    // shadowed, times the specular BRDF
  float unshadowed = 0.0f;     // luminance of the unshadowed irradiance
};

// Adds VPL `vpl`'s light at `r` to `sum`: the luminance of its irradiance to sum.unshadowed and,
// where visible() says it reaches r, the irradiance and the specular radiance (irradiance x
// specular_brdf) to theirs. visible() is asked only of a VPL that lights r (the CPU reference
// shoots its shadow ray there; gather_vpl in shaders/gather.glsl takes the cluster's visibility,
// known before). Returns the luminance added to the shadowed irradiance (0: none).
template <class Visible>
float gather_vpl(const VplRecord& vpl, const Receiver& r, Visible&& visible, GatherSum& sum) {
  glm::vec3 l;
  const glm::vec3 e = vpl_irradiance(vpl, r.x, r.n, l);
  if (e == glm::vec3(0.0f)) return 0.0f;
  const float lum = brdf::luminance(e);
  sum.unshadowed += lum;
  if (!visible()) return 0.0f;
  sum.irradiance += e;
  sum.specular += e * brdf::specular_brdf(r.n, r.v, l, r.roughness, r.f0);
  return lum;
}

}  // namespace arealight
