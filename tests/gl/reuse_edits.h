// The edits after which temporal reuse must gather every texel again, on either backend: the
// CPU's and the GL pipeline's temporal tests apply the same list.
#pragma once

#include <gtest/gtest.h>

#include "renderer/scene/scene.h"
#include "renderer/settings.h"

namespace arealight::testing {

// Applies each edit in turn to `s` and `rs`, then calls `check(name)`: a light's strength, a
// texture's version, a material, the geometry, the VPL count and another setting. Exposure, which
// is applied after the lighting, is set last and not checked here.
template <typename Check>
void for_each_reuse_breaking_edit(Scene& s, RenderSettings& rs, const Check& check) {
  ASSERT_FALSE(s.lights.empty());
  Material& light = s.materials[std::size_t(s.primitives[std::size_t(s.lights[0].primitive)].material)];
  light.emissive_strength *= 2.0f;
  check("light strength");
  ASSERT_FALSE(s.textures.empty());
  ++s.textures.back().version;
  check("texture version");
  ASSERT_GE(s.materials.size(), 2u);
  s.materials[0].roughness = s.materials[0].roughness > 0.5f ? 0.2f : 0.8f;
  check("material roughness");
  for (Vertex& v : s.vertices) v.position.y += 0.05f;
  s.finalize();
  ++s.geometry_version;
  check("geometry");
  rs.vpls = 32;
  check("VPL count");
  rs.normal_spread = 0.3f;
  check("a setting");
  rs.exposure = 2.0f;
}

}  // namespace arealight::testing
