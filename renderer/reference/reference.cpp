#include "renderer/reference/reference.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <vector>

#include "renderer/reference/raycast.h"
#include "renderer/technique/brdf.h"
#include "renderer/technique/camera.h"
#include "renderer/technique/light_sampling.h"
#include "renderer/technique/vpl_light.h"

namespace arealight {

const char* to_string(ReferenceMode m) { return m == ReferenceMode::exact ? "exact" : "converged"; }

bool parse(const std::string& s, ReferenceMode& out) {
  if (s == "exact") out = ReferenceMode::exact;
  else if (s == "converged") out = ReferenceMode::converged;
  else return false;
  return true;
}

namespace {

// What the reference needs for one frame: the scene's rays, the VPLs and the options.
struct ReferenceFrame {
  const Scene& scene;
  const RayScene& rays_scene;
  const PixelRays& rays;
  const LightSampling& sampling;
  const ReferenceOptions& options;
};

// The VPLs it sums: the settings' count, or in converged mode many per light, their radiance
// filled on the CPU.
LightSampling reference_vpls(const Scene& scene, const RenderSettings& settings,
                             const ReferenceOptions& options) {
  LightSampling sampling = place_vpls(
      scene, options.mode == ReferenceMode::converged
                 ? options.converged_vpls_per_light * std::max<int>(1, int(scene.lights.size()))
                 : settings.vpls);
  fill_vpl_radiance_cpu(scene, sampling);
  return sampling;
}

// Ray and hit: the surface pixel (x, y)'s primary ray through its centre meets, seen from the
// direction `view` back along the ray. False: the ray leaves the scene.
bool trace_pixel(const ReferenceFrame& f, int x, int y, SurfacePoint& sp, glm::vec3& view) {
  const float px = float(x) + 0.5f, py = float(y) + 0.5f;
  if (!f.rays_scene.primary(f.scene, f.rays, px, py, sp)) return false;
  glm::vec3 org, dir;
  f.rays.ray(px, py, org, dir);
  view = -dir;
  return true;
}

// Whether `vpl` reaches p (normal n) past every triangle: a ray leaves the surface along its
// normal and stops short of the light's own surface.
bool vpl_unoccluded(const RayScene& rs, const VplRecord& vpl, glm::vec3 p, glm::vec3 n) {
  const float eps = rs.epsilon();
  const glm::vec3 o = p + n * eps;
  const glm::vec3 to_light = vpl_target(vpl, p) - o;
  const float reach = glm::length(to_light);
  return !rs.occluded(o, to_light / std::max(reach, 1e-12f), reach * (1.0f - 1e-4f) - 2.0f * eps);
}

// Gather: every VPL's light at the surface, with exact visibility; `shadowed` the luminance of
// the irradiance that reaches it.
GatherSum gather_pixel(const ReferenceFrame& f, const SurfacePoint& sp, glm::vec3 view,
                       float& shadowed) {
  const Receiver rcv{sp.position, sp.normal, view, sp.roughness,
                     brdf::specular_f0(sp.base_color, sp.metallic, sp.dielectric_f0)};
  GatherSum sum;
  shadowed = 0.0f;
  for (const VplRecord& vpl : f.sampling.vpls) {
    shadowed += gather_vpl(
        vpl, rcv,
        [&] {
          return !f.options.visibility || vpl_unoccluded(f.rays_scene, vpl, sp.position, sp.normal);
        },
        sum);
  }
  return sum;
}

// Shade: the pixel's linear radiance and its visibility (the share of the unshadowed
// irradiance's luminance that reaches it, as the GPU's visibility view reports it).
void shade_pixel(const SurfacePoint& sp, const GatherSum& sum, float shadowed, std::size_t i,
                 ReferenceImage& out) {
  const glm::vec3 radiance = sp.base_color * (1.0f - sp.metallic) / brdf::kPi * sum.irradiance +
                             sum.specular + sp.emission;
  for (int k = 0; k < 3; ++k) out.radiance.rgba32f[i + std::size_t(k)] = radiance[k];
  out.radiance.rgba32f[i + 3] = 1.0f;
  const float vis =
      sum.unshadowed > 0.0f ? std::clamp(shadowed / sum.unshadowed, 0.0f, 1.0f) : 1.0f;
  for (int k = 0; k < 3; ++k) out.visibility.rgba32f[i + std::size_t(k)] = vis;
  out.visibility.rgba32f[i + 3] = 1.0f;
}

// The display pixel: the radiance at i tone mapped with `exposure`, sRGB-encoded.
void tonemap_pixel(std::size_t i, float exposure, ReferenceImage& out) {
  const glm::vec3 mapped = brdf::tonemap_aces(
      glm::vec3(out.radiance.rgba32f[i], out.radiance.rgba32f[i + 1], out.radiance.rgba32f[i + 2]) *
      exposure);
  for (int k = 0; k < 3; ++k) {
    out.image.rgba8[i + std::size_t(k)] =
        std::uint8_t(std::lround(linear_to_srgb(mapped[k]) * 255.0f));
  }
  out.image.rgba8[i + 3] = 255;
}

void render_row(const ReferenceFrame& f, int y, float exposure, ReferenceImage& out) {
  const int w = out.radiance.width;
  for (int x = 0; x < w; ++x) {
    const std::size_t i = (std::size_t(y) * std::size_t(w) + std::size_t(x)) * 4;
    SurfacePoint sp;
    glm::vec3 view;
    if (trace_pixel(f, x, y, sp, view)) {
      float shadowed = 0.0f;
      const GatherSum sum = gather_pixel(f, sp, view, shadowed);
      shade_pixel(sp, sum, shadowed, i, out);
    }
    tonemap_pixel(i, exposure, out);
  }
}

// Runs row(y) for every row of h on `threads` workers, reporting progress after each row.
void for_each_row(int h, int threads, const std::function<void(double)>& progress,
                  const std::function<void(int)>& row) {
  std::atomic<int> next_row{0};
  std::mutex progress_mutex;
  int rows_done = 0;
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) {
    pool.emplace_back([&] {
      for (int y = next_row++; y < h; y = next_row++) {
        row(y);
        if (progress) {
          std::lock_guard<std::mutex> lock(progress_mutex);
          progress(double(++rows_done) / double(h));
        }
      }
    });
  }
  for (std::thread& t : pool) t.join();
}

}  // namespace

ReferenceImage render_reference(const Scene& scene, const Camera& camera,
                                const RenderSettings& settings, const ReferenceOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  const int w = settings.width, h = settings.height;
  ReferenceImage out;
  out.radiance = Image::make_f32(w, h);
  out.visibility = Image::make_f32(w, h);
  out.image = Image::make_u8(w, h);

  const LightSampling sampling = reference_vpls(scene, settings, options);
  out.vpl_count = int(sampling.vpls.size());
  const RayScene rs(scene);
  const PixelRays rays(camera_matrices(camera, scene.bounds, float(w) / float(h)), w, h);
  const ReferenceFrame frame{scene, rs, rays, sampling, options};

  const int threads =
      options.threads > 0 ? options.threads : std::max(1, int(std::thread::hardware_concurrency()));
  for_each_row(h, threads, options.progress,
               [&](int y) { render_row(frame, y, settings.exposure, out); });
  out.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace arealight
