#include "renderer/technique/light_sampling.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <utility>
#include <vector>

namespace arealight {
namespace {

float luminance(glm::vec3 c) { return 0.2126f * c.r + 0.7152f * c.g + 0.0722f * c.b; }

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

}  // namespace arealight
