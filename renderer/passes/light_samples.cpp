#include "renderer/passes/light_samples.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <cstdint>
#include <numeric>
#include <type_traits>

namespace arealight {
namespace {

float luminance(glm::vec3 c) { return 0.2126f * c.r + 0.7152f * c.g + 0.0722f * c.b; }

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

struct Quad {
  glm::vec3 p0{0.0f}, e1{0.0f}, e2{0.0f};          // corner and edges
  glm::vec2 uv0{0.0f}, uv1{0.0f}, uv2{0.0f}, uv3{0.0f};  // at p0, p0+e1, p0+e2, p0+e1+e2
  glm::vec3 normal{0.0f};
};

// Two triangles with four distinct corners forming a parallelogram.
// `uvt`: the emissive texture's uv set and KHR_texture_transform, so VPLs read what is drawn.
bool as_quad(const Scene& scene, const Primitive& prim, const UvTransform& uvt, Quad& q) {
  if (prim.index_count != 6) return false;
  std::vector<const Vertex*> corners;
  for (std::uint32_t i = 0; i < 6; ++i) {
    const Vertex& v = scene.vertices[scene.indices[prim.first_index + i]];
    bool seen = false;
    for (const Vertex* c : corners) seen = seen || glm::length(c->position - v.position) < 1e-6f;
    if (!seen) corners.push_back(&v);
  }
  if (corners.size() != 4) return false;
  for (int a = 0; a < 4; ++a) {
    for (int b = 0; b < 4; ++b) {
      for (int c = b + 1; c < 4; ++c) {
        if (a == b || a == c) continue;
        const int d = 6 - a - b - c;
        const glm::vec3 p0 = corners[std::size_t(a)]->position;
        const glm::vec3 e1 = corners[std::size_t(b)]->position - p0;
        const glm::vec3 e2 = corners[std::size_t(c)]->position - p0;
        const float scale = std::max(glm::length(e1), glm::length(e2));
        if (glm::length(p0 + e1 + e2 - corners[std::size_t(d)]->position) > 1e-4f * scale) continue;
        q = {p0, e1, e2, uvt.apply(*corners[std::size_t(a)]), uvt.apply(*corners[std::size_t(b)]),
             uvt.apply(*corners[std::size_t(c)]), uvt.apply(*corners[std::size_t(d)]), glm::vec3(0.0f)};
        glm::vec3 n = glm::cross(e1, e2);
        if (glm::length(n) <= 0.0f) return false;
        n = glm::normalize(n);
        if (glm::dot(n, corners[0]->normal) < 0.0f) n = -n;
        q.normal = n;
        return true;
      }
    }
  }
  return false;
}

float radical_inverse2(std::uint32_t bits) {
  bits = (bits << 16u) | (bits >> 16u);
  bits = ((bits & 0x55555555u) << 1u) | ((bits & 0xAAAAAAAAu) >> 1u);
  bits = ((bits & 0x33333333u) << 2u) | ((bits & 0xCCCCCCCCu) >> 2u);
  bits = ((bits & 0x0F0F0F0Fu) << 4u) | ((bits & 0xF0F0F0F0u) >> 4u);
  bits = ((bits & 0x00FF00FFu) << 8u) | ((bits & 0xFF00FF00u) >> 8u);
  return float(bits) * 2.3283064365386963e-10f;
}

void place_on_quad(const Quad& q, const Texture* tex, int light, int n, int visibility_samples,
                   LightSampling& out) {
  // The grid follows the texture's aspect so each VPL cell is one texel of a mip level.
  // e1 runs along u when the texture's u changes along it. A texture's aspect is in u/v terms; an
  // untextured quad's is its own edges', already along e1.
  const bool e1_is_u = std::abs(q.uv1.x - q.uv0.x) >= std::abs(q.uv2.x - q.uv0.x);
  const float tex_aspect = tex != nullptr ? float(tex->image.width) / float(tex->image.height) : 1.0f;
  const float along_e1 = tex != nullptr ? (e1_is_u ? tex_aspect : 1.0f / tex_aspect)
                                        : glm::length(q.e1) / std::max(glm::length(q.e2), 1e-12f);
  // Prefer a divisor of n near the ideal column count, so exactly n VPLs are placed; fall back
  // to the nearest grid (a few VPLs fewer) when no divisor is within a factor of 1.5.
  const float ideal = std::clamp(std::sqrt(float(n) * along_e1), 1.0f, float(n));
  int g1 = std::max(1, int(std::lround(ideal)));
  float best = 1e9f;
  for (int d = 1; d <= n; ++d) {
    if (n % d != 0) continue;
    const float off = std::abs(std::log(float(d) / ideal));
    if (off < best) {
      best = off;
      if (off < std::log(1.5f)) g1 = d;
    }
  }
  const int g2 = std::max(1, n / g1);
  const float area = glm::length(glm::cross(q.e1, q.e2));
  const float cell_area = area / float(g1 * g2);
  float lod = 0.0f;
  if (tex != nullptr) {
    const int gu = e1_is_u ? g1 : g2, gv = e1_is_u ? g2 : g1;
    const float du = std::abs((e1_is_u ? q.uv1.x - q.uv0.x : q.uv2.x - q.uv0.x)) * float(tex->image.width) / float(gu);
    const float dv = std::abs((e1_is_u ? q.uv2.y - q.uv0.y : q.uv1.y - q.uv0.y)) * float(tex->image.height) / float(gv);
    lod = std::max(0.0f, std::log2(std::max({du, dv, 1.0f})));
  }
  LightSampling::Range r{light, std::uint32_t(out.vpls.size()), std::uint32_t(g1 * g2), g1, g2, {}};
  // One cell's uv edges: the quad's mean uv derivatives along e1 and e2 over the grid.
  r.cell_s = 0.5f * ((q.uv1 - q.uv0) + (q.uv3 - q.uv2)) / float(g1);
  r.cell_t = 0.5f * ((q.uv2 - q.uv0) + (q.uv3 - q.uv1)) / float(g2);
  r.cell_index.resize(std::size_t(g1) * std::size_t(g2));
  // By k x k blocks of cells (narrower at the far edges), each block one run: see cluster_size.
  int k = 1;
  if (visibility_samples > 0) {
    const double side = std::sqrt(double(g1 * g2) / double(visibility_samples));
    k = 1 << std::clamp(int(std::lround(std::log2(std::max(side, 1.0)))), 0, 4);
  }
  std::uint32_t next = 0;
  for (int bj = 0; bj < g2; bj += k) {
    for (int bi = 0; bi < g1; bi += k) {
      const int block = (std::min(k, g1 - bi)) * (std::min(k, g2 - bj));
      for (int j = bj; j < std::min(bj + k, g2); ++j) {
        for (int i = bi; i < std::min(bi + k, g1); ++i) {
          const float s = (float(i) + 0.5f) / float(g1), t = (float(j) + 0.5f) / float(g2);
          const glm::vec3 p = q.p0 + s * q.e1 + t * q.e2;
          const glm::vec2 uv = (1 - s) * (1 - t) * q.uv0 + s * (1 - t) * q.uv1 + (1 - s) * t * q.uv2 + s * t * q.uv3;
          const bool starts = i == bi && j == bj;
          out.vpls.push_back({glm::vec4(p, cell_area), glm::vec4(q.normal, lod), glm::vec4(0.0f),
                              glm::vec4(uv, float(light), starts ? float(block) : 0.0f)});
          r.cell_index[std::size_t(j) * std::size_t(g1) + std::size_t(i)] = next++;
        }
      }
    }
  }
  out.ranges.push_back(std::move(r));
}

void place_on_mesh(const Scene& scene, const Primitive& prim, const Texture* tex, const UvTransform& uvt,
                   int light, int n, LightSampling& out) {
  const std::uint32_t tris = prim.index_count / 3;
  std::vector<double> cdf(tris);
  double total = 0.0, uv_total = 0.0;
  for (std::uint32_t t = 0; t < tris; ++t) {
    const Vertex& a = scene.vertices[scene.indices[prim.first_index + 3 * t]];
    const Vertex& b = scene.vertices[scene.indices[prim.first_index + 3 * t + 1]];
    const Vertex& c = scene.vertices[scene.indices[prim.first_index + 3 * t + 2]];
    total += 0.5 * double(glm::length(glm::cross(b.position - a.position, c.position - a.position)));
    const glm::vec2 du = uvt.apply(b) - uvt.apply(a), dv = uvt.apply(c) - uvt.apply(a);
    uv_total += 0.5 * std::abs(double(du.x * dv.y - du.y * dv.x));
    cdf[t] = total;
  }
  if (total <= 0.0) return;
  float lod = 0.0f;
  if (tex != nullptr && uv_total > 0.0) {
    const double texels = uv_total * double(tex->image.width) * double(tex->image.height) / n;
    lod = std::max(0.0f, 0.5f * float(std::log2(std::max(texels, 1.0))));
  }
  LightSampling::Range r{light, std::uint32_t(out.vpls.size()), std::uint32_t(n), 0, 0, {}};
  for (int k = 0; k < n; ++k) {
    const double target = (double(k) + 0.5) / double(n) * total;
    const std::uint32_t t = std::uint32_t(std::lower_bound(cdf.begin(), cdf.end(), target) - cdf.begin());
    const std::uint32_t ti = std::min(t, tris - 1);
    const double lo = ti > 0 ? cdf[ti - 1] : 0.0;
    const float u = float(std::clamp((target - lo) / std::max(cdf[ti] - lo, 1e-30), 0.0, 1.0));
    const float v = radical_inverse2(std::uint32_t(k));
    const float su = std::sqrt(u);
    const float b0 = 1.0f - su, b1 = v * su, b2 = 1.0f - b0 - b1;
    const Vertex& a = scene.vertices[scene.indices[prim.first_index + 3 * ti]];
    const Vertex& b = scene.vertices[scene.indices[prim.first_index + 3 * ti + 1]];
    const Vertex& c = scene.vertices[scene.indices[prim.first_index + 3 * ti + 2]];
    glm::vec3 nrm = glm::cross(b.position - a.position, c.position - a.position);
    nrm = glm::length(nrm) > 0.0f ? glm::normalize(nrm) : a.normal;
    const glm::vec3 shading = b0 * a.normal + b1 * b.normal + b2 * c.normal;
    if (glm::dot(nrm, shading) < 0.0f) nrm = -nrm;
    const glm::vec3 p = b0 * a.position + b1 * b.position + b2 * c.position;
    const glm::vec2 uv = b0 * uvt.apply(a) + b1 * uvt.apply(b) + b2 * uvt.apply(c);
    out.vpls.push_back({glm::vec4(p, float(total / n)), glm::vec4(nrm, lod), glm::vec4(0.0f),
                        glm::vec4(uv, float(light), 1.0f)});  // a cluster of one
  }
  out.ranges.push_back(r);
}

// Point, spot and directional lights, one VPL each (see kVplPoint).
void place_punctual(const Scene& scene, LightSampling& out) {
  const float reach = 2.0f * std::max(glm::length(scene.bounds.extent()), 1e-3f);
  for (const PunctualLight& p : scene.punctual_lights) {
    const glm::vec3 power = p.color * p.intensity;
    VplRecord v{};
    v.uv_light = glm::vec4(0.0f, 0.0f, -1.0f, 1.0f);
    if (p.type == PunctualLight::Type::directional) {
      v.position_area = glm::vec4(p.direction, reach);
      v.radiance = glm::vec4(power, kVplDirectional);
    } else {
      v.position_area = glm::vec4(p.position, p.range);
      v.radiance = glm::vec4(power, kVplPoint);
      if (p.type == PunctualLight::Type::spot) {
        // The extension's smooth cone: t = clamp(cos(angle) * scale + offset), attenuation t^2.
        const float cos_outer = std::cos(p.outer_cone), cos_inner = std::cos(p.inner_cone);
        const float scale = 1.0f / std::max(1e-3f, cos_inner - cos_outer);
        v.normal_lod = glm::vec4(p.direction, 0.0f);
        v.uv_light.x = scale;
        v.uv_light.y = -cos_outer * scale;
      }
    }
    out.vpls.push_back(v);
  }
}

}  // namespace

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

glm::vec3 vpl_irradiance(const VplRecord& v, glm::vec3 x, glm::vec3 n, glm::vec3& l) {
  if (v.radiance.w > 2.5f) {
    l = -glm::vec3(v.position_area);
    return glm::vec3(v.radiance) * std::max(glm::dot(n, l), 0.0f);
  }
  const glm::vec3 d = glm::vec3(v.position_area) - x;
  const float d2 = glm::dot(d, d);
  l = d / std::sqrt(std::max(d2, 1e-12f));
  const float cos_s = glm::dot(n, l);
  if (cos_s <= 0.0f) return glm::vec3(0.0f);
  if (v.radiance.w > 1.5f) {
    float att = 1.0f / std::max(d2, 1e-12f);
    const float range = v.position_area.w;
    if (range > 0.0f) {
      const float r = d2 / (range * range);
      const float w = std::clamp(1.0f - r * r, 0.0f, 1.0f);
      att *= w * w;
    }
    const glm::vec3 axis(v.normal_lod);
    if (glm::dot(axis, axis) > 0.0f) {
      const float t = std::clamp(glm::dot(axis, -l) * v.uv_light.x + v.uv_light.y, 0.0f, 1.0f);
      att *= t * t;
    }
    return glm::vec3(v.radiance) * (cos_s * att);
  }
  const float cos_l = -glm::dot(glm::vec3(v.normal_lod), l);
  if (cos_l <= 0.0f) return glm::vec3(0.0f);
  const float area = v.position_area.w;
  return glm::vec3(v.radiance) * (area * cos_s * cos_l / std::max(d2, 0.5f * area));
}

glm::vec3 vpl_target(const VplRecord& v, glm::vec3 x) {
  return v.radiance.w > 2.5f ? x - glm::vec3(v.position_area) * v.position_area.w : glm::vec3(v.position_area);
}

glm::vec3 light_mean_radiance(const Scene& scene, int light) {
  const Material& m = light_material(scene, light);
  glm::vec3 l = m.emissive_factor * m.emissive_strength;
  if (const Texture* t = light_texture(scene, m)) l *= cell_mean(*t, 0.0f, 0.0f, 1.0f, 1.0f);
  return l;
}

LightSampling place_vpls(const Scene& scene, int total, int visibility_samples) {
  LightSampling out;
  const std::size_t nl = scene.lights.size();
  if (nl == 0 || total <= 0) {
    place_punctual(scene, out);
    return out;
  }
  std::vector<double> power(nl);
  std::vector<glm::vec3> mean(nl);
  double sum = 0.0;
  for (std::size_t i = 0; i < nl; ++i) {
    mean[i] = light_mean_radiance(scene, int(i));
    power[i] = double(scene.lights[i].area) * double(luminance(mean[i]));
    sum += power[i];
  }
  // Largest-remainder allocation; every light with power gets at least one VPL.
  std::vector<int> count(nl, 0);
  int given = 0;
  std::vector<std::pair<double, std::size_t>> rest;
  for (std::size_t i = 0; i < nl; ++i) {
    if (power[i] <= 0.0) continue;
    const double share = double(total) * power[i] / sum;
    count[i] = std::max(1, int(share));
    given += count[i];
    rest.push_back({share - std::floor(share), i});
  }
  std::sort(rest.begin(), rest.end(), [](auto& a, auto& b) { return a.first > b.first; });
  for (std::size_t k = 0; given < total && !rest.empty(); k = (k + 1) % rest.size(), ++given) {
    ++count[rest[k].second];
  }
  for (std::size_t i = 0; i < nl; ++i) {
    if (count[i] <= 0) continue;
    const Primitive& prim = scene.primitives[std::size_t(scene.lights[i].primitive)];
    const Material& m = light_material(scene, int(i));
    const Texture* tex = light_texture(scene, m);
    Quad q;
    if (as_quad(scene, prim, m.emissive_uv, q)) {
      place_on_quad(q, tex, int(i), count[i], visibility_samples, out);
    } else {
      place_on_mesh(scene, prim, tex, m.emissive_uv, int(i), count[i], out);
    }
  }
  for (VplRecord& v : out.vpls) {
    v.radiance = glm::vec4(mean[std::size_t(v.uv_light.z)], kVplArea);
  }
  place_punctual(scene, out);
  return out;
}

std::vector<std::pair<int, int>> vpl_runs(const LightSampling& sampling, long long loop_budget, int march_bound) {
  std::vector<std::pair<int, int>> runs;
  const int n = int(sampling.vpls.size());
  int first = 0;
  long long used = 0;
  for (int i = 0; i < n;) {
    // One cluster: its VPLs, its centre sum and its visibility test.
    const int size = std::max(1, cluster_size(sampling.vpls[std::size_t(i)]));
    int end = i + 1;
    while (end < n && cluster_size(sampling.vpls[std::size_t(end)]) == 0) ++end;
    const long long cost = (end - i) + size + march_bound + 2;
    if (i > first && used + cost > loop_budget) {
      runs.push_back({first, i - first});
      first = i;
      used = 0;
    }
    used += cost;
    i = end;
  }
  runs.push_back({first, n - first});
  return runs;
}

std::vector<int> refinement_subset(const LightSampling& sampling, int n) {
  std::vector<int> out;
  const int total = int(sampling.vpls.size());
  if (total <= n) {
    for (int i = 0; i < total; ++i) out.push_back(i);
    return out;
  }
  int left = n, vpls_left = total;
  for (const LightSampling::Range& r : sampling.ranges) {
    // Each light's share of the subset follows its share of the VPLs, at least one.
    const int k = std::clamp(int(std::lround(double(left) * double(r.count) / double(vpls_left))), 1,
                             std::max(1, left));
    left -= k;
    vpls_left -= int(r.count);
    if (r.grid_x > 0 && r.grid_y > 0) {
      // A sub-grid of sx x sy strata with about the grid's aspect, one VPL at each centre.
      const double aspect = double(r.grid_x) / double(r.grid_y);
      const int sy = std::clamp(int(std::lround(std::sqrt(double(k) / aspect))), 1, std::min(k, r.grid_y));
      const int sx = std::clamp(k / sy, 1, r.grid_x);
      for (int j = 0; j < sy; ++j) {
        for (int i = 0; i < sx; ++i) {
          const int gx = int((double(i) + 0.5) * double(r.grid_x) / double(sx));
          const int gy = int((double(j) + 0.5) * double(r.grid_y) / double(sy));
          out.push_back(int(r.first) + int(r.cell_index[std::size_t(gy) * std::size_t(r.grid_x) + std::size_t(gx)]));
        }
      }
    } else {
      for (int i = 0; i < k; ++i) {
        out.push_back(int(r.first) + int((double(i) + 0.5) * double(r.count) / double(k)));
      }
    }
    if (left <= 0) break;
  }
  if (int(out.size()) > n) out.resize(std::size_t(n));
  return out;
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

std::vector<std::uint64_t> VplCache::make_key(const Scene& scene, int total, int visibility_samples) {
  std::vector<std::uint64_t> k;
  auto add = [&](auto v) {
    if constexpr (std::is_floating_point_v<decltype(v)>) {
      k.push_back(std::bit_cast<std::uint32_t>(float(v)));
    } else if constexpr (std::is_pointer_v<decltype(v)>) {
      k.push_back(std::uint64_t(reinterpret_cast<std::uintptr_t>(v)));
    } else {
      k.push_back(std::uint64_t(v));
    }
  };
  auto add3 = [&](glm::vec3 v) {
    add(v.x);
    add(v.y);
    add(v.z);
  };
  add(total);
  add(visibility_samples);
  add(scene.geometry_version);
  add(static_cast<const void*>(scene.vertices.data()));
  add(scene.vertices.size());
  add(static_cast<const void*>(scene.indices.data()));
  add(scene.indices.size());
  add3(scene.bounds.min);
  add3(scene.bounds.max);
  add(scene.lights.size());
  for (const AreaLight& l : scene.lights) {
    add(l.primitive);
    add(l.area);
    if (l.primitive < 0 || std::size_t(l.primitive) >= scene.primitives.size()) continue;
    const Primitive& prim = scene.primitives[std::size_t(l.primitive)];
    add(prim.first_index);
    add(prim.index_count);
    add(prim.material);
    const Material& m = light_material(scene, int(&l - scene.lights.data()));
    add3(m.emissive_factor);
    add(m.emissive_strength);
    add(m.emissive_texture);
    add(m.emissive_uv.tex_coord);
    add(m.emissive_uv.offset.x);
    add(m.emissive_uv.offset.y);
    add(m.emissive_uv.rotation);
    add(m.emissive_uv.scale.x);
    add(m.emissive_uv.scale.y);
    if (const Texture* t = light_texture(scene, m)) {
      add(t->version);
      add(t->image.width);
      add(t->image.height);
      add(t->srgb);
      add(static_cast<const void*>(t->image.is_float() ? static_cast<const void*>(t->image.rgba32f.data())
                                                       : static_cast<const void*>(t->image.rgba8.data())));
    } else {
      add(-1);
    }
  }
  add(scene.punctual_lights.size());
  for (const PunctualLight& p : scene.punctual_lights) {
    add(int(p.type));
    add3(p.color);
    add(p.intensity);
    add(p.range);
    add(p.inner_cone);
    add(p.outer_cone);
    add3(p.position);
    add3(p.direction);
  }
  return k;
}

}  // namespace arealight
