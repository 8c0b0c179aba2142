#include "renderer/reference/reference.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <vector>

#include "renderer/passes/gbuffer.h"
#include "renderer/passes/light_samples.h"
#include "renderer/reference/brdf.h"
#include "renderer/reference/raycast.h"

namespace arealight {

const char* to_string(ReferenceMode m) { return m == ReferenceMode::exact ? "exact" : "converged"; }

bool parse(const std::string& s, ReferenceMode& out) {
  if (s == "exact") out = ReferenceMode::exact;
  else if (s == "converged") out = ReferenceMode::converged;
  else return false;
  return true;
}

ReferenceImage render_reference(const Scene& scene, const Camera& camera, const RenderSettings& settings,
                                const ReferenceOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  const int w = settings.width, h = settings.height;
  ReferenceImage out;
  out.radiance = Image::make_f32(w, h);
  out.visibility = Image::make_f32(w, h);
  out.image = Image::make_u8(w, h);

  LightSampling sampling = place_vpls(
      scene, options.mode == ReferenceMode::converged
                 ? options.converged_vpls_per_light * std::max<int>(1, int(scene.lights.size()))
                 : settings.vpls);
  fill_vpl_radiance_cpu(scene, sampling);
  out.vpl_count = int(sampling.vpls.size());

  const RayScene rs(scene);
  const CameraMatrices cam = camera_matrices(camera, scene.bounds, float(w) / float(h));
  const PixelRays rays(cam, w, h);
  const float eps = rs.epsilon();

  auto shade_row = [&](int y) {
    for (int x = 0; x < w; ++x) {
      SurfacePoint sp;
      if (rs.primary(scene, rays, float(x) + 0.5f, float(y) + 0.5f, sp)) {
        const glm::vec3 p = sp.position, n = sp.normal;
        glm::vec3 org, dir;
        rays.ray(float(x) + 0.5f, float(y) + 0.5f, org, dir);
        const glm::vec3 view = -dir;
        const glm::vec3 f0 = reference::specular_f0(sp.base_color, sp.metallic, sp.dielectric_f0);
        glm::vec3 irradiance(0.0f), specular(0.0f);
        // Visibility: the share of the unshadowed irradiance's luminance that reaches p (as the
        // GPU's visibility view reports it).
        float unshadowed = 0.0f, shadowed = 0.0f;
        for (const VplRecord& vpl : sampling.vpls) {
          glm::vec3 l(0.0f);
          const glm::vec3 e = vpl_irradiance(vpl, p, n, l);
          if (e == glm::vec3(0.0f)) continue;
          const float lum = reference::luminance(e);
          unshadowed += lum;
          if (options.visibility) {
            // Leave the surface along its normal and stop short of the light's own surface.
            const glm::vec3 o = p + n * eps;
            const glm::vec3 to_light = vpl_target(vpl, p) - o;
            const float reach = glm::length(to_light);
            if (rs.occluded(o, to_light / std::max(reach, 1e-12f), reach * (1.0f - 1e-4f) - 2.0f * eps)) continue;
          }
          shadowed += lum;
          irradiance += e;
          specular += e * reference::specular_brdf(n, view, l, sp.roughness, f0);
        }
        const glm::vec3 radiance =
            sp.base_color * (1.0f - sp.metallic) / reference::kPi * irradiance + specular + sp.emission;
        const std::size_t i = (std::size_t(y) * std::size_t(w) + std::size_t(x)) * 4;
        for (int k = 0; k < 3; ++k) out.radiance.rgba32f[i + std::size_t(k)] = radiance[k];
        out.radiance.rgba32f[i + 3] = 1.0f;
        const float vis = unshadowed > 0.0f ? std::clamp(shadowed / unshadowed, 0.0f, 1.0f) : 1.0f;
        for (int k = 0; k < 3; ++k) out.visibility.rgba32f[i + std::size_t(k)] = vis;
        out.visibility.rgba32f[i + 3] = 1.0f;
      }
      const std::size_t i = (std::size_t(y) * std::size_t(w) + std::size_t(x)) * 4;
      const glm::vec3 mapped = reference::tonemap_aces(
          glm::vec3(out.radiance.rgba32f[i], out.radiance.rgba32f[i + 1], out.radiance.rgba32f[i + 2]) *
          settings.exposure);
      for (int k = 0; k < 3; ++k) {
        out.image.rgba8[i + std::size_t(k)] = std::uint8_t(std::lround(linear_to_srgb(mapped[k]) * 255.0f));
      }
      out.image.rgba8[i + 3] = 255;
    }
  };

  const int threads = options.threads > 0 ? options.threads
                                          : std::max(1, int(std::thread::hardware_concurrency()));
  std::atomic<int> next_row{0};
  std::mutex progress_mutex;
  int rows_done = 0;
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) {
    pool.emplace_back([&] {
      for (int y = next_row++; y < h; y = next_row++) {
        shade_row(y);
        if (options.progress) {
          std::lock_guard<std::mutex> lock(progress_mutex);
          options.progress(double(++rows_done) / double(h));
        }
      }
    });
  }
  for (std::thread& t : pool) t.join();
  out.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace arealight
