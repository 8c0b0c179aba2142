#include "renderer/technique/light_sampling.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <utility>
#include <vector>

namespace arealight {
namespace {

glm::vec4 texel_linear(const Texture& t, int x, int y) {
  const Image& im = t.image;
  x = std::clamp(x, 0, im.width - 1);
  y = std::clamp(y, 0, im.height - 1);
  const std::size_t i = (std::size_t(y) * std::size_t(im.width) + std::size_t(x)) * 4;
  if (im.is_float()) return {im.rgba32f[i], im.rgba32f[i + 1], im.rgba32f[i + 2], im.rgba32f[i + 3]};
  glm::vec4 c;
  for (int k = 0; k < 4; ++k) {
    const std::uint8_t v = im.rgba8[i + std::size_t(k)];
    c[k] = (t.srgb && k < 3) ? srgb8_to_linear(v) : float(v) / 255.0f;
  }
  return c;
}

// Mean over the texel rectangle covering uv cell [u0,u1) x [v0,v1) (repeating coordinates).
glm::vec3 cell_mean(const Texture& t, float u0, float v0, float u1, float v1) {
  const Image& im = t.image;
  const int x0 = int(std::floor(std::min(u0, u1) * float(im.width)));
  const int x1 = std::max(x0 + 1, int(std::ceil(std::max(u0, u1) * float(im.width))));
  const int y0 = int(std::floor(std::min(v0, v1) * float(im.height)));
  const int y1 = std::max(y0 + 1, int(std::ceil(std::max(v0, v1) * float(im.height))));
  glm::dvec3 sum(0.0);
  for (int y = y0; y < y1; ++y) {
    for (int x = x0; x < x1; ++x) {
      const int wx = ((x % im.width) + im.width) % im.width;
      const int wy = ((y % im.height) + im.height) % im.height;
      sum += glm::dvec3(glm::vec3(texel_linear(t, wx, wy)));
    }
  }
  return glm::vec3(sum / double((x1 - x0) * (y1 - y0)));
}

// Texel index i of an axis n texels long, as the wrap mode repeats the texture.
int wrap_index(int i, int n, Wrap mode) {
  if (mode == Wrap::clamp) return std::clamp(i, 0, n - 1);
  if (mode == Wrap::mirror) {
    const int m = 2 * n, p = ((i % m) + m) % m;
    return p < n ? p : m - 1 - p;
  }
  return ((i % n) + n) % n;
}

// Texels along one axis of the interval [a, b] (texel units), each with the length of it the
// interval covers; an interval thinner than 1e-6 texel reads the one texel holding it. Exact up
// to kMaxCellTexels texels; a longer interval (a huge texture over few VPLs, or one repeated many
// times over a cell) reads the middle texel of each of kMaxCellTexels equal blocks instead.
constexpr int kMaxCellTexels = 128;
void axis_weights(double a, double b, std::vector<std::pair<int, double>>& out) {
  out.clear();
  const int i0 = int(std::floor(a));
  if (b - a <= 1e-6) {
    out.push_back({i0, 1.0});
    return;
  }
  const int i1 = std::max(i0 + 1, int(std::ceil(b)));
  const int step = std::max(1, (i1 - i0 + kMaxCellTexels - 1) / kMaxCellTexels);
  for (int i = i0; i < i1; i += step) {
    const double w = std::min(b, double(i + step)) - std::max(a, double(i));
    if (w > 0.0) out.push_back({step == 1 ? i : int(std::floor(0.5 * (std::max(a, double(i)) + std::min(b, double(i + step))))), w});
  }
}

}  // namespace

const Texture* light_texture(const Scene& scene, const Material& m) {
  if (m.emissive_texture < 0 || std::size_t(m.emissive_texture) >= scene.textures.size()) return nullptr;
  const Texture& t = scene.textures[std::size_t(m.emissive_texture)];
  return t.image.empty() ? nullptr : &t;
}

const Material& light_material(const Scene& scene, int light) {
  static const Material kNone{};
  const AreaLight& l = scene.lights[std::size_t(light)];
  const int m = scene.primitives[std::size_t(l.primitive)].material;
  return m >= 0 && std::size_t(m) < scene.materials.size() ? scene.materials[std::size_t(m)] : kNone;
}

glm::vec3 texture_cell_mean(const Texture& t, glm::vec2 c, glm::vec2 cell_s, glm::vec2 cell_t) {
  const Image& im = t.image;
  const glm::dvec2 size(im.width, im.height);
  auto flat = [](glm::vec2 e) { return std::min(std::abs(e.x), std::abs(e.y)) <= 1e-4f * glm::length(e); };
  if (flat(cell_s) && flat(cell_t)) {
    // An axis-aligned rectangle: separable texel weights.
    const glm::dvec2 half = 0.5 * (glm::abs(glm::dvec2(cell_s)) + glm::abs(glm::dvec2(cell_t)));
    const glm::dvec2 lo = (glm::dvec2(c) - half) * size, hi = (glm::dvec2(c) + half) * size;
    std::vector<std::pair<int, double>> wx, wy;
    axis_weights(lo.x, hi.x, wx);
    axis_weights(lo.y, hi.y, wy);
    glm::dvec3 sum(0.0);
    double total = 0.0;
    for (const auto& [y, ky] : wy) {
      const int ty = wrap_index(y, im.height, t.wrap_t);
      for (const auto& [x, kx] : wx) {
        sum += kx * ky * glm::dvec3(glm::vec3(texel_linear(t, wrap_index(x, im.width, t.wrap_s), ty)));
        total += kx * ky;
      }
    }
    return glm::vec3(sum / std::max(total, 1e-300));
  }
  constexpr int kTaps = 16;
  glm::dvec3 sum(0.0);
  for (int j = 0; j < kTaps; ++j) {
    for (int i = 0; i < kTaps; ++i) {
      const float a = (float(i) + 0.5f) / kTaps - 0.5f, b = (float(j) + 0.5f) / kTaps - 0.5f;
      const glm::dvec2 p = glm::dvec2(c + a * cell_s + b * cell_t) * size;
      const int x = wrap_index(int(std::floor(p.x)), im.width, t.wrap_s);
      const int y = wrap_index(int(std::floor(p.y)), im.height, t.wrap_t);
      sum += glm::dvec3(glm::vec3(texel_linear(t, x, y)));
    }
  }
  return glm::vec3(sum / double(kTaps * kTaps));
}

glm::vec3 light_mean_radiance(const Scene& scene, int light) {
  const Material& m = light_material(scene, light);
  glm::vec3 l = m.emissive_factor * m.emissive_strength;
  if (const Texture* t = light_texture(scene, m)) l *= cell_mean(*t, 0.0f, 0.0f, 1.0f, 1.0f);
  return l;
}

void fill_vpl_radiance_cpu(const Scene& scene, LightSampling& sampling) {
  for (const LightSampling::Range& r : sampling.ranges) {
    const Material& m = light_material(scene, r.light);
    const Texture* tex = light_texture(scene, m);
    const glm::vec3 base = m.emissive_factor * m.emissive_strength;
    for (std::uint32_t k = r.first; k < r.first + r.count; ++k) {
      VplRecord& v = sampling.vpls[k];
      glm::vec3 l = base;
      if (tex != nullptr && r.grid_x > 0) {
        l *= texture_cell_mean(*tex, glm::vec2(v.uv_light), r.cell_s, r.cell_t);
      } else if (tex != nullptr) {
        // The footprint of mip level `lod` around the VPL's texture coordinate.
        const float texels = std::exp2(std::floor(v.normal_lod.w + 0.5f));
        const float hu = 0.5f * texels / float(tex->image.width);
        const float hv = 0.5f * texels / float(tex->image.height);
        const float cu = (std::floor(v.uv_light.x / (2 * hu)) + 0.5f) * 2 * hu;
        const float cv = (std::floor(v.uv_light.y / (2 * hv)) + 0.5f) * 2 * hv;
        l *= cell_mean(*tex, cu - hu, cv - hv, cu + hu, cv + hv);
      }
      v.radiance = glm::vec4(l, 1.0f);
    }
  }
}

}  // namespace arealight
