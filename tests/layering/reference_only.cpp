// The CPU reference linked with arealight_reference alone (the technique, the core and Embree; no
// GL library): it renders the demo scene, and its exact visibility only ever darkens a pixel.
// Exit status 0 when it holds; the CTest reference_without_gl runs it.
#include <cstdio>

#include "renderer/reference/reference.h"
#include "renderer/scene/demo.h"

int main() {
  using namespace arealight;
  const Scene scene = make_demo_scene();
  RenderSettings settings;
  settings.width = 48;
  settings.height = 32;
  settings.vpls = 64;
  ReferenceOptions options;
  options.threads = 2;
  const ReferenceImage shadowed = render_reference(scene, scene.cameras[0], settings, options);
  options.visibility = false;
  const ReferenceImage open = render_reference(scene, scene.cameras[0], settings, options);
  int lit = 0, darker = 0, brighter = 0;
  for (std::size_t i = 0; i < shadowed.radiance.rgba32f.size(); i += 4) {
    for (std::size_t k = 0; k < 3; ++k) {
      const float s = shadowed.radiance.rgba32f[i + k], o = open.radiance.rgba32f[i + k];
      lit += s > 0.0f;
      darker += s < o;
      brighter += s > o;
    }
  }
  std::printf("vpls %d, lit channels %d, darker with visibility %d, brighter %d\n", shadowed.vpl_count,
              lit, darker, brighter);
  const bool ok = shadowed.vpl_count >= 64 && lit > 0 && darker > 0 && brighter == 0;
  if (!ok) std::fprintf(stderr, "the reference without GL did not render as expected\n");
  return ok ? 0 : 1;
}
