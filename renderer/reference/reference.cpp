#include "renderer/reference/reference.h"

#include <embree3/rtcore.h>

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

namespace arealight {

const char* to_string(ReferenceMode m) { return m == ReferenceMode::exact ? "exact" : "converged"; }

bool parse(const std::string& s, ReferenceMode& out) {
  if (s == "exact") out = ReferenceMode::exact;
  else if (s == "converged") out = ReferenceMode::converged;
  else return false;
  return true;
}

namespace {

// Embree objects released in reverse order.
struct EmbreeScene {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  ~EmbreeScene() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
};

// A texture as linear RGBA mips (2x2 box filter, as glGenerateMipmap), sampled trilinearly at a
// level chosen from the pixel's footprint: the GPU's filtering, so the comparison measures
// lighting rather than texture filtering.
struct MipChain {
  struct Level {
    int w = 0, h = 0;
    std::vector<glm::vec4> texels;
  };
  std::vector<Level> levels;
  Wrap wrap_s = Wrap::repeat, wrap_t = Wrap::repeat;

  explicit MipChain(const Texture& t) : wrap_s(t.wrap_s), wrap_t(t.wrap_t) {
    const Image& im = t.image;
    const std::vector<float> lin = linear_rgba(im, t.srgb);
    Level base{im.width, im.height, std::vector<glm::vec4>(im.pixel_count())};
    for (std::size_t i = 0; i < im.pixel_count(); ++i) {
      base.texels[i] = {lin[i * 4], lin[i * 4 + 1], lin[i * 4 + 2], lin[i * 4 + 3]};
    }
    levels.push_back(std::move(base));
    while (levels.back().w > 1 || levels.back().h > 1) {
      const Level& up = levels.back();
      Level next{std::max(1, up.w / 2), std::max(1, up.h / 2), {}};
      next.texels.resize(std::size_t(next.w) * std::size_t(next.h));
      for (int y = 0; y < next.h; ++y) {
        for (int x = 0; x < next.w; ++x) {
          glm::vec4 sum(0.0f);
          for (int dy = 0; dy < 2; ++dy)
            for (int dx = 0; dx < 2; ++dx)
              sum += up.texels[std::size_t(std::min(2 * y + dy, up.h - 1)) * std::size_t(up.w) +
                               std::size_t(std::min(2 * x + dx, up.w - 1))];
          next.texels[std::size_t(y) * std::size_t(next.w) + std::size_t(x)] = 0.25f * sum;
        }
      }
      levels.push_back(std::move(next));
    }
  }

  glm::vec4 bilinear(int level, glm::vec2 uv) const {
    const Level& l = levels[std::size_t(level)];
    const float x = uv.x * float(l.w) - 0.5f, y = uv.y * float(l.h) - 0.5f;
    const int x0 = int(std::floor(x)), y0 = int(std::floor(y));
    const float fx = x - float(x0), fy = y - float(y0);
    auto wrap = [](int i, int n, Wrap mode) {
      if (mode == Wrap::clamp) return std::clamp(i, 0, n - 1);
      if (mode == Wrap::mirror) {
        const int m = ((i % (2 * n)) + 2 * n) % (2 * n);
        return m < n ? m : 2 * n - 1 - m;
      }
      return ((i % n) + n) % n;
    };
    auto texel = [&](int tx, int ty) {
      tx = wrap(tx, l.w, wrap_s);
      ty = wrap(ty, l.h, wrap_t);
      return l.texels[std::size_t(ty) * std::size_t(l.w) + std::size_t(tx)];
    };
    return (1 - fx) * (1 - fy) * texel(x0, y0) + fx * (1 - fy) * texel(x0 + 1, y0) +
           (1 - fx) * fy * texel(x0, y0 + 1) + fx * fy * texel(x0 + 1, y0 + 1);
  }

  // duv: the larger change of uv across one pixel.
  glm::vec4 sample(glm::vec2 uv, glm::vec2 duv_dx, glm::vec2 duv_dy) const {
    const Level& l0 = levels[0];
    const glm::vec2 size(float(l0.w), float(l0.h));
    const float rho = std::max(glm::length(duv_dx * size), glm::length(duv_dy * size));
    const float lod = std::clamp(std::log2(std::max(rho, 1e-8f)), 0.0f, float(levels.size() - 1));
    const int lo = int(std::floor(lod));
    const int hi = std::min(lo + 1, int(levels.size()) - 1);
    const float f = lod - float(lo);
    return (1.0f - f) * bilinear(lo, uv) + f * bilinear(hi, uv);
  }
};

// Barycentrics (b1, b2) where a ray meets the plane of triangle (p0, p1, p2), for ray
// differentials; false when the ray runs parallel to it.
bool plane_barycentrics(glm::vec3 org, glm::vec3 dir, glm::vec3 p0, glm::vec3 p1, glm::vec3 p2, float& b1,
                        float& b2) {
  const glm::vec3 e1 = p1 - p0, e2 = p2 - p0;
  const glm::vec3 pv = glm::cross(dir, e2);
  const float det = glm::dot(e1, pv);
  if (std::abs(det) < 1e-20f) return false;
  const glm::vec3 tv = org - p0;
  b1 = glm::dot(tv, pv) / det;
  b2 = glm::dot(dir, glm::cross(tv, e1)) / det;
  return true;
}

const Texture* texture_at(const Scene& s, int index) {
  if (index < 0 || std::size_t(index) >= s.textures.size()) return nullptr;
  return s.textures[std::size_t(index)].image.empty() ? nullptr : &s.textures[std::size_t(index)];
}

// What the alpha-mask filter needs: the scene, each triangle's primitive, the base textures.
struct MaskData {
  const Scene* scene = nullptr;
  const std::vector<int>* prim_of = nullptr;
  const std::vector<std::unique_ptr<MipChain>>* mips = nullptr;
};

// A hit on an alpha-masked material where its alpha is below the cutoff is no hit at all, for
// camera rays and shadow rays alike (the G-buffer discards it, the voxelization leaves it out).
// The alpha is read from the base texture's finest level.
bool masked_out(const MaskData& d, std::uint32_t tri, float u, float v) {
  const Scene& s = *d.scene;
  const int prim = (*d.prim_of)[tri];
  if (prim < 0) return false;
  const int mi = s.primitives[std::size_t(prim)].material;
  if (mi < 0 || std::size_t(mi) >= s.materials.size()) return false;
  const Material& m = s.materials[std::size_t(mi)];
  if (!m.alpha_mask) return false;
  const Vertex& v0 = s.vertices[s.indices[3 * tri]];
  const Vertex& v1 = s.vertices[s.indices[3 * tri + 1]];
  const Vertex& v2 = s.vertices[s.indices[3 * tri + 2]];
  float a = m.base_color_factor.a * ((1 - u - v) * v0.color.a + u * v1.color.a + v * v2.color.a);
  if (texture_at(s, m.base_color_texture) && (*d.mips)[std::size_t(m.base_color_texture)]) {
    Vertex at;
    at.uv = (1 - u - v) * v0.uv + u * v1.uv + v * v2.uv;
    at.uv1 = (1 - u - v) * v0.uv1 + u * v1.uv1 + v * v2.uv1;
    a *= (*d.mips)[std::size_t(m.base_color_texture)]->bilinear(0, m.base_color_uv.apply(at)).a;
  }
  return a < m.alpha_cutoff;
}

void mask_filter(const RTCFilterFunctionNArguments* args) {
  const auto& d = *static_cast<const MaskData*>(args->geometryUserPtr);
  for (unsigned i = 0; i < args->N; ++i) {
    if (args->valid[i] == 0) continue;
    const std::uint32_t tri = RTCHitN_primID(args->hit, args->N, i);
    if (masked_out(d, tri, RTCHitN_u(args->hit, args->N, i), RTCHitN_v(args->hit, args->N, i))) {
      args->valid[i] = 0;
    }
  }
}

}  // namespace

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

  const std::size_t tris = scene.triangle_count();
  // Triangle -> primitive, for materials.
  std::vector<int> prim_of(tris, -1);
  for (std::size_t p = 0; p < scene.primitives.size(); ++p) {
    const Primitive& pr = scene.primitives[p];
    for (std::uint32_t t = pr.first_index / 3; t < (pr.first_index + pr.index_count) / 3 && t < tris; ++t) {
      prim_of[t] = int(p);
    }
  }
  std::vector<std::unique_ptr<MipChain>> mips(scene.textures.size());
  for (const Material& m : scene.materials) {
    for (int t : {m.base_color_texture, m.metallic_roughness_texture, m.emissive_texture, m.normal_texture,
                  m.occlusion_texture}) {
      if (t >= 0 && std::size_t(t) < mips.size() && !mips[std::size_t(t)] && !scene.textures[std::size_t(t)].image.empty()) {
        mips[std::size_t(t)] = std::make_unique<MipChain>(scene.textures[std::size_t(t)]);
      }
    }
  }
  const MaskData mask{&scene, &prim_of, &mips};
  const bool any_mask = std::any_of(scene.materials.begin(), scene.materials.end(),
                                    [](const Material& m) { return m.alpha_mask; });

  EmbreeScene es;
  es.device = rtcNewDevice(nullptr);
  if (es.device == nullptr) throw std::runtime_error("Embree: rtcNewDevice failed");
  es.scene = rtcNewScene(es.device);
  if (tris > 0) {
    RTCGeometry g = rtcNewGeometry(es.device, RTC_GEOMETRY_TYPE_TRIANGLE);
    rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, scene.vertices.data(), 0,
                               sizeof(Vertex), scene.vertices.size());
    rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, scene.indices.data(), 0,
                               3 * sizeof(std::uint32_t), tris);
    if (any_mask) {
      rtcSetGeometryUserData(g, const_cast<MaskData*>(&mask));
      rtcSetGeometryIntersectFilterFunction(g, &mask_filter);
      rtcSetGeometryOccludedFilterFunction(g, &mask_filter);
    }
    rtcCommitGeometry(g);
    rtcAttachGeometry(es.scene, g);
    rtcReleaseGeometry(g);
  }
  rtcCommitScene(es.scene);
  const CameraMatrices cam = camera_matrices(camera, scene.bounds, float(w) / float(h));
  const glm::mat4 inv = glm::inverse(cam.view_proj);
  const float scene_size = std::max(glm::length(scene.bounds.extent()), 1e-3f);
  const float eps = 1e-4f * scene_size;
  const Material kDefault{};
  auto pixel_ray = [&](float px, float py, glm::vec3& org, glm::vec3& dir) {
    const glm::vec2 ndc(px / float(w) * 2.0f - 1.0f, 1.0f - py / float(h) * 2.0f);
    const glm::vec4 a = inv * glm::vec4(ndc, -1.0f, 1.0f), b = inv * glm::vec4(ndc, 1.0f, 1.0f);
    org = glm::vec3(a) / a.w;
    dir = glm::normalize(glm::vec3(b) / b.w - org);
  };

  auto shade_row = [&](int y) {
    RTCIntersectContext ctx;
    for (int x = 0; x < w; ++x) {
      glm::vec3 org, dir;
      pixel_ray(float(x) + 0.5f, float(y) + 0.5f, org, dir);
      float tnear = 0.0f;
      // Single-sided back faces are culled on the GPU: step through them here.
      for (int tries = 0; tries < 8; ++tries) {
        RTCRayHit rh{};
        rh.ray.org_x = org.x;
        rh.ray.org_y = org.y;
        rh.ray.org_z = org.z;
        rh.ray.dir_x = dir.x;
        rh.ray.dir_y = dir.y;
        rh.ray.dir_z = dir.z;
        rh.ray.tnear = tnear;
        rh.ray.tfar = std::numeric_limits<float>::infinity();
        rh.ray.mask = 0xFFFFFFFFu;
        rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
        rtcInitIntersectContext(&ctx);
        rtcIntersect1(es.scene, &ctx, &rh);
        if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) break;
        const std::uint32_t tri = rh.hit.primID;
        const int prim = prim_of[tri];
        const Material& m = (prim >= 0 && scene.primitives[std::size_t(prim)].material >= 0 &&
                             std::size_t(scene.primitives[std::size_t(prim)].material) < scene.materials.size())
                                ? scene.materials[std::size_t(scene.primitives[std::size_t(prim)].material)]
                                : kDefault;
        const Vertex& v0 = scene.vertices[scene.indices[3 * tri]];
        const Vertex& v1 = scene.vertices[scene.indices[3 * tri + 1]];
        const Vertex& v2 = scene.vertices[scene.indices[3 * tri + 2]];
        const glm::vec3 geo = glm::cross(v1.position - v0.position, v2.position - v0.position);
        const bool front = glm::dot(geo, dir) < 0.0f;
        if (!front && !m.double_sided) {
          tnear = rh.ray.tfar + eps;
          continue;
        }
        const float u = rh.hit.u, v = rh.hit.v;
        const glm::vec3 p = org + rh.ray.tfar * dir;
        glm::vec3 n = glm::normalize((1 - u - v) * v0.normal + u * v1.normal + v * v2.normal);
        if (!front) n = -n;
        // The hit as a vertex (both uv sets, colour, tangent), interpolated.
        auto interpolate = [&](float b1, float b2) {
          Vertex at;
          at.uv = (1 - b1 - b2) * v0.uv + b1 * v1.uv + b2 * v2.uv;
          at.uv1 = (1 - b1 - b2) * v0.uv1 + b1 * v1.uv1 + b2 * v2.uv1;
          at.color = (1 - b1 - b2) * v0.color + b1 * v1.color + b2 * v2.color;
          at.tangent = (1 - b1 - b2) * v0.tangent + b1 * v1.tangent + b2 * v2.tangent;
          return at;
        };
        const Vertex at = interpolate(u, v);
        // Ray differentials: the neighbouring pixels' rays on this triangle's plane.
        Vertex at_dx = at, at_dy = at;
        for (int axis = 0; axis < 2; ++axis) {
          glm::vec3 o2, d2;
          pixel_ray(float(x) + 0.5f + (axis == 0 ? 1.0f : 0.0f), float(y) + 0.5f + (axis == 1 ? 1.0f : 0.0f), o2, d2);
          float b1 = 0.0f, b2 = 0.0f;
          if (plane_barycentrics(o2, d2, v0.position, v1.position, v2.position, b1, b2)) {
            (axis == 0 ? at_dx : at_dy) = interpolate(b1, b2);
          }
        }
        auto sample = [&](int index, const UvTransform& t) {
          const glm::vec2 st = t.apply(at);
          return mips[std::size_t(index)]->sample(st, t.apply(at_dx) - st, t.apply(at_dy) - st);
        };
        glm::vec4 base = m.base_color_factor * at.color;
        if (texture_at(scene, m.base_color_texture)) base *= sample(m.base_color_texture, m.base_color_uv);
        float metallic = m.metallic, roughness = m.roughness;
        if (texture_at(scene, m.metallic_roughness_texture)) {
          const glm::vec4 mr = sample(m.metallic_roughness_texture, m.metallic_roughness_uv);
          roughness *= mr.g;
          metallic *= mr.b;
        }
        if (texture_at(scene, m.normal_texture)) {
          // As gbuffer.frag: the tangent frame from the interpolated normal and tangent.
          const glm::vec3 gn = glm::normalize((1 - u - v) * v0.normal + u * v1.normal + v * v2.normal);
          glm::vec3 t = glm::vec3(at.tangent) - gn * glm::dot(gn, glm::vec3(at.tangent));
          if (glm::dot(t, t) > 1e-12f) {
            t = glm::normalize(t);
            const glm::vec3 b = glm::cross(gn, t) * (at.tangent.w < 0.0f ? -1.0f : 1.0f);
            glm::vec3 tn = glm::vec3(sample(m.normal_texture, m.normal_uv)) * 2.0f - 1.0f;
            tn.x *= m.normal_scale;
            tn.y *= m.normal_scale;
            n = glm::normalize(t * tn.x + b * tn.y + gn * tn.z);
            if (!front) n = -n;
          }
        }
        if (texture_at(scene, m.occlusion_texture)) {
          const float ao = sample(m.occlusion_texture, m.occlusion_uv).r;
          base = glm::vec4(glm::vec3(base) * (1.0f + (ao - 1.0f) * m.occlusion_strength), base.a);
        }
        metallic = std::clamp(metallic, 0.0f, 1.0f);
        roughness = std::clamp(roughness, 0.0f, 1.0f);
        glm::vec3 emission = front ? m.emissive_factor * m.emissive_strength : glm::vec3(0.0f);
        if (texture_at(scene, m.emissive_texture)) emission *= glm::vec3(sample(m.emissive_texture, m.emissive_uv));
        const glm::vec3 view = -dir;
        const glm::vec3 f0 = reference::specular_f0(glm::vec3(base), metallic, m.dielectric_f0);
        glm::vec3 irradiance(0.0f), specular(0.0f);
        // Visibility: the share of the unshadowed irradiance's luminance that reaches p (as the
        // GPU's visibility view reports it).
        float unshadowed = 0.0f, shadowed = 0.0f;
        for (const VplRecord& vpl : sampling.vpls) {
          glm::vec3 l(0.0f);
          const glm::vec3 e = vpl_irradiance(vpl, p, n, l);
          if (e == glm::vec3(0.0f)) continue;
          const float lum = 0.2126f * e.r + 0.7152f * e.g + 0.0722f * e.b;
          unshadowed += lum;
          if (options.visibility) {
            RTCRay r{};
            // Leave the surface along its normal and stop short of the light's own surface.
            const glm::vec3 o = p + n * eps;
            const glm::vec3 to_light = vpl_target(vpl, p) - o;
            const float reach = glm::length(to_light);
            const glm::vec3 dir_l = to_light / std::max(reach, 1e-12f);
            r.org_x = o.x;
            r.org_y = o.y;
            r.org_z = o.z;
            r.dir_x = dir_l.x;
            r.dir_y = dir_l.y;
            r.dir_z = dir_l.z;
            r.tnear = 0.0f;
            r.tfar = reach * (1.0f - 1e-4f) - 2.0f * eps;
            r.mask = 0xFFFFFFFFu;
            rtcInitIntersectContext(&ctx);
            rtcOccluded1(es.scene, &ctx, &r);
            if (r.tfar < 0.0f) continue;
          }
          shadowed += lum;
          irradiance += e;
          specular += e * reference::specular_brdf(n, view, l, roughness, f0);
        }
        const glm::vec3 radiance =
            glm::vec3(base) * (1.0f - metallic) / reference::kPi * irradiance + specular + emission;
        const std::size_t i = (std::size_t(y) * std::size_t(w) + std::size_t(x)) * 4;
        for (int k = 0; k < 3; ++k) out.radiance.rgba32f[i + std::size_t(k)] = radiance[k];
        out.radiance.rgba32f[i + 3] = 1.0f;
        const float vis = unshadowed > 0.0f ? std::clamp(shadowed / unshadowed, 0.0f, 1.0f) : 1.0f;
        for (int k = 0; k < 3; ++k) out.visibility.rgba32f[i + std::size_t(k)] = vis;
        out.visibility.rgba32f[i + 3] = 1.0f;
        break;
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
