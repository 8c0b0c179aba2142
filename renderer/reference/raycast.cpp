#include "renderer/reference/raycast.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "renderer/image/image.h"
#include "renderer/reference/raycast_groups.h"

namespace arealight {

namespace {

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
bool plane_barycentrics(glm::vec3 org, glm::vec3 dir, glm::vec3 p0, glm::vec3 p1, glm::vec3 p2,
                        float& b1, float& b2) {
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

// The material of primitive `prim` (a default one where it has none).
const Material& primitive_material(const Scene& scene, int prim) {
  static const Material kDefault{};
  if (prim < 0) return kDefault;
  const int mi = scene.primitives[std::size_t(prim)].material;
  return mi >= 0 && std::size_t(mi) < scene.materials.size() ? scene.materials[std::size_t(mi)] : kDefault;
}

// Whether any of a material's textures is read (then a hit needs its filter footprint).
bool reads_texture(const Scene& scene, const Material& m) {
  return texture_at(scene, m.base_color_texture) || texture_at(scene, m.metallic_roughness_texture) ||
         texture_at(scene, m.emissive_texture) || texture_at(scene, m.normal_texture) ||
         texture_at(scene, m.occlusion_texture);
}

// A triangle's three corners.
struct Corners {
  const Vertex& v0;
  const Vertex& v1;
  const Vertex& v2;
};

Corners corners_of(const Scene& scene, std::uint32_t tri) {
  return {scene.vertices[scene.indices[3 * tri]], scene.vertices[scene.indices[3 * tri + 1]],
          scene.vertices[scene.indices[3 * tri + 2]]};
}

// The triangle's vertex attributes (both uv sets, colour, tangent) at barycentrics (b1, b2).
Vertex interpolate(const Corners& c, float b1, float b2) {
  Vertex at;
  at.uv = (1 - b1 - b2) * c.v0.uv + b1 * c.v1.uv + b2 * c.v2.uv;
  at.uv1 = (1 - b1 - b2) * c.v0.uv1 + b1 * c.v1.uv1 + b2 * c.v2.uv1;
  at.color = (1 - b1 - b2) * c.v0.color + b1 * c.v1.color + b2 * c.v2.color;
  at.tangent = (1 - b1 - b2) * c.v0.tangent + b1 * c.v1.tangent + b2 * c.v2.tangent;
  return at;
}

// Where a hit reads its textures: its interpolated vertex, and the neighbouring pixels' rays'
// on the triangle's plane (ray differentials: the filter's footprint).
struct Footprint {
  Vertex at, at_dx, at_dy;
};

// The footprint of pixel (px, py)'s hit at (u, v); the two neighbouring rays are cast only where
// a texture is read (`textured`): two more rays' worth of work per pixel.
Footprint footprint(const PixelRays& rays, float px, float py, const Corners& c, float u, float v,
                    bool textured) {
  Footprint fp;
  fp.at = interpolate(c, u, v);
  fp.at_dx = fp.at_dy = fp.at;
  for (int axis = 0; axis < (textured ? 2 : 0); ++axis) {
    glm::vec3 o2, d2;
    rays.ray(px + (axis == 0 ? 1.0f : 0.0f), py + (axis == 1 ? 1.0f : 0.0f), o2, d2);
    float b1 = 0.0f, b2 = 0.0f;
    if (plane_barycentrics(o2, d2, c.v0.position, c.v1.position, c.v2.position, b1, b2)) {
      (axis == 0 ? fp.at_dx : fp.at_dy) = interpolate(c, b1, b2);
    }
  }
  return fp;
}

glm::vec4 sample(const MipChain& c, const UvTransform& t, const Footprint& fp) {
  const glm::vec2 st = t.apply(fp.at);
  return c.sample(st, t.apply(fp.at_dx) - st, t.apply(fp.at_dy) - st);
}

// As gbuffer.frag: the normal map's normal in the tangent frame of the interpolated normal `gn`
// and tangent; false where the tangent is degenerate (the interpolated normal stays).
bool mapped_normal(const MipChain& c, const Material& m, const Footprint& fp, glm::vec3 gn,
                   glm::vec3& out) {
  const glm::vec4 tangent = fp.at.tangent;
  glm::vec3 t = glm::vec3(tangent) - gn * glm::dot(gn, glm::vec3(tangent));
  if (!(glm::dot(t, t) > 1e-12f)) return false;
  t = glm::normalize(t);
  const glm::vec3 b = glm::cross(gn, t) * (tangent.w < 0.0f ? -1.0f : 1.0f);
  glm::vec3 tn = glm::vec3(sample(c, m.normal_uv, fp)) * 2.0f - 1.0f;
  tn.x *= m.normal_scale;
  tn.y *= m.normal_scale;
  out = glm::normalize(t * tn.x + b * tn.y + gn * tn.z);
  return true;
}

// The G-buffer's material values at a hit: base colour (factor x vertex colour x texture,
// darkened by occlusion), metallic and roughness, the normal map's normal, emission (front faces
// only). `chain(texture)` is the texture's mips, null where it has none.
template <class Chain>
void read_material(const Material& m, const Chain& chain, const Footprint& fp, glm::vec3 gn,
                   bool front, SurfacePoint& out) {
  glm::vec4 base = m.base_color_factor * fp.at.color;
  if (const MipChain* c = chain(m.base_color_texture)) base *= sample(*c, m.base_color_uv, fp);
  float metallic = m.metallic, roughness = m.roughness;
  if (const MipChain* c = chain(m.metallic_roughness_texture)) {
    const glm::vec4 mr = sample(*c, m.metallic_roughness_uv, fp);
    roughness *= mr.g;
    metallic *= mr.b;
  }
  glm::vec3 mapped;
  if (const MipChain* c = chain(m.normal_texture); c && mapped_normal(*c, m, fp, gn, mapped)) {
    out.normal = front ? mapped : -mapped;
  }
  if (const MipChain* c = chain(m.occlusion_texture)) {
    const float ao = sample(*c, m.occlusion_uv, fp).r;
    base = glm::vec4(glm::vec3(base) * (1.0f + (ao - 1.0f) * m.occlusion_strength), base.a);
  }
  out.metallic = std::clamp(metallic, 0.0f, 1.0f);
  out.roughness = std::clamp(roughness, 0.0f, 1.0f);
  out.base_color = glm::vec3(base);
  glm::vec3 emission = front ? m.emissive_factor * m.emissive_strength : glm::vec3(0.0f);
  if (const MipChain* c = chain(m.emissive_texture)) emission *= glm::vec3(sample(*c, m.emissive_uv, fp));
  out.emission = emission;
  out.dielectric_f0 = m.dielectric_f0;
}

}  // namespace

struct RayScene::Mips {
  explicit Mips(const Texture& t) : chain(t) {}
  MipChain chain;
};

// A hit on an alpha-masked material where its alpha is below the cutoff is no hit at all, for
// camera rays and shadow rays alike (the G-buffer discards it, the voxelization leaves it out).
// The alpha is read from the base texture's finest level.
bool RayScene::masked_out(std::uint32_t tri, float u, float v) const {
  const Scene& s = *mask_scene_;
  const Material& m = primitive_material(s, prim_of_[tri]);
  if (!m.alpha_mask) return false;
  const Corners c = corners_of(s, tri);
  float a = m.base_color_factor.a * ((1 - u - v) * c.v0.color.a + u * c.v1.color.a + v * c.v2.color.a);
  const int t = m.base_color_texture;
  if (texture_at(s, t) && std::size_t(t) < mips_.size() && mips_[std::size_t(t)]) {
    a *= mips_[std::size_t(t)]->chain.bilinear(0, m.base_color_uv.apply(interpolate(c, u, v))).a;
  }
  return a < m.alpha_cutoff;
}

void RayScene::mask_filter(const RTCFilterFunctionNArguments* args) {
  const auto& self = *static_cast<const RayScene*>(args->geometryUserPtr);
  for (unsigned i = 0; i < args->N; ++i) {
    if (args->valid[i] == 0) continue;
    const std::uint32_t tri = self.triangle(RTCHitN_instID(args->hit, args->N, i, 0),
                                            RTCHitN_primID(args->hit, args->N, i));
    if (self.masked_out(tri, RTCHitN_u(args->hit, args->N, i), RTCHitN_v(args->hit, args->N, i))) {
      args->valid[i] = 0;
    }
  }
}

PixelRays::PixelRays(const CameraMatrices& cam, int w, int h)
    : inverse_view_proj(glm::inverse(cam.view_proj)), width(w), height(h) {}

void PixelRays::ray(float px, float py, glm::vec3& org, glm::vec3& dir) const {
  const glm::vec2 ndc(px / float(width) * 2.0f - 1.0f, 1.0f - py / float(height) * 2.0f);
  const glm::vec4 a = inverse_view_proj * glm::vec4(ndc, -1.0f, 1.0f);
  const glm::vec4 b = inverse_view_proj * glm::vec4(ndc, 1.0f, 1.0f);
  org = glm::vec3(a) / a.w;
  dir = glm::normalize(glm::vec3(b) / b.w - org);
}

RayScene::RayScene(const Scene& scene, std::size_t flat_rebuild_triangles)
    : flat_rebuild_triangles_(flat_rebuild_triangles) {
  device_ = rtcNewDevice(nullptr);
  if (device_ == nullptr) throw std::runtime_error("Embree: rtcNewDevice failed");
  sync(scene);
}

RayScene::~RayScene() {
  drop_geometry();
  if (device_) rtcReleaseDevice(device_);
}

std::uint32_t RayScene::triangle(unsigned instance, unsigned prim) const {
  if (instance == RTC_INVALID_GEOMETRY_ID) return prim;
  return groups_[instance]->triangles[prim];
}

void RayScene::sync(const Scene& scene) {
  sync_geometry(scene);
  mask_scene_ = &scene;
  std::vector<bool> used(scene.textures.size(), false);
  for (const Material& m : scene.materials) {
    for (int t : {m.base_color_texture, m.metallic_roughness_texture, m.emissive_texture, m.normal_texture,
                  m.occlusion_texture}) {
      if (t >= 0 && std::size_t(t) < used.size()) used[std::size_t(t)] = true;
    }
  }
  mips_.resize(scene.textures.size());
  texture_versions_.resize(scene.textures.size(), 0);
  for (std::size_t t = 0; t < scene.textures.size(); ++t) {
    if (!used[t] || scene.textures[t].image.empty()) {
      mips_[t].reset();
      texture_versions_[t] = 0;
    } else if (!mips_[t] || texture_versions_[t] != scene.textures[t].version) {
      mips_[t] = std::make_unique<Mips>(scene.textures[t]);
      texture_versions_[t] = scene.textures[t].version;
    }
  }
}

std::size_t RayScene::bytes() const {
  std::size_t b = geometry_bytes();
  for (const auto& m : mips_) {
    if (!m) continue;
    for (const auto& l : m->chain.levels) b += l.texels.size() * sizeof(glm::vec4);
  }
  return b;
}

bool RayScene::primary(const Scene& scene, const PixelRays& rays, float px, float py,
                       SurfacePoint& out) const {
  glm::vec3 org, dir;
  rays.ray(px, py, org, dir);
  RTCIntersectContext ctx;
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
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcInitIntersectContext(&ctx);
    rtcIntersect1(scene_, &ctx, &rh);
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return false;
    if (surface_at(scene, rays, px, py, org, dir, rh.ray.tfar,
                   triangle(rh.hit.instID[0], rh.hit.primID), rh.hit.u, rh.hit.v, out))
      return true;
    tnear = rh.ray.tfar + eps_;
  }
  return false;
}

void RayScene::primary8(const Scene& scene, const PixelRays& rays, const float* px, const float* py,
                        int n, SurfacePoint* out, bool* hit) const {
  alignas(32) int valid[8];
  alignas(32) RTCRayHit8 rh;
  glm::vec3 org[8], dir[8];
  for (int i = 0; i < 8; ++i) {
    valid[i] = i < n ? -1 : 0;
    if (i < n) rays.ray(px[i], py[i], org[i], dir[i]);
    else org[i] = dir[i] = glm::vec3(0.0f, 0.0f, 1.0f);
    rh.ray.org_x[i] = org[i].x;
    rh.ray.org_y[i] = org[i].y;
    rh.ray.org_z[i] = org[i].z;
    rh.ray.dir_x[i] = dir[i].x;
    rh.ray.dir_y[i] = dir[i].y;
    rh.ray.dir_z[i] = dir[i].z;
    rh.ray.tnear[i] = 0.0f;
    rh.ray.tfar[i] = std::numeric_limits<float>::infinity();
    rh.ray.time[i] = 0.0f;
    rh.ray.mask[i] = 0xFFFFFFFFu;
    rh.ray.id[i] = 0;
    rh.ray.flags[i] = 0;
    rh.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0][i] = RTC_INVALID_GEOMETRY_ID;
  }
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  rtcIntersect8(valid, scene_, &ctx, &rh);
  for (int i = 0; i < n; ++i) {
    // The packet and a single ray may break a tie differently where a ray grazes an edge (a
    // pixel centre on the line where two walls meet): there, and where the packet saw nothing,
    // the single ray decides, so the G-buffer is primary()'s. So does a single-sided back face.
    const float u = rh.hit.u[i], v = rh.hit.v[i];
    const bool clear = rh.hit.geomID[i] != RTC_INVALID_GEOMETRY_ID &&
                       std::min(std::min(u, v), 1.0f - u - v) > 1e-4f;
    hit[i] = clear ? surface_at(scene, rays, px[i], py[i], org[i], dir[i], rh.ray.tfar[i],
                                triangle(rh.hit.instID[0][i], rh.hit.primID[i]), u, v, out[i]) ||
                         primary(scene, rays, px[i], py[i], out[i])
                   : primary(scene, rays, px[i], py[i], out[i]);
  }
}

bool RayScene::surface_at(const Scene& scene, const PixelRays& rays, float px, float py,
                          glm::vec3 org, glm::vec3 dir, float distance, std::uint32_t tri,
                          float u, float v, SurfacePoint& out) const {
  const Material& m = primitive_material(scene, prim_of_[tri]);
  const Corners c = corners_of(scene, tri);
  const glm::vec3 geo = glm::cross(c.v1.position - c.v0.position, c.v2.position - c.v0.position);
  const bool front = glm::dot(geo, dir) < 0.0f;
  if (!front && !m.double_sided) return false;
  out.position = org + distance * dir;
  const glm::vec3 gn = glm::normalize((1 - u - v) * c.v0.normal + u * c.v1.normal + v * c.v2.normal);
  out.normal = front ? gn : -gn;
  const Footprint fp = footprint(rays, px, py, c, u, v, reads_texture(scene, m));
  auto chain = [&](int index) -> const MipChain* {
    if (!texture_at(scene, index) || std::size_t(index) >= mips_.size() || !mips_[std::size_t(index)])
      return nullptr;
    return &mips_[std::size_t(index)]->chain;
  };
  read_material(m, chain, fp, gn, front, out);
  return true;
}

bool RayScene::occluded(glm::vec3 org, glm::vec3 dir, float tfar) const {
  RTCRay r = shadow_ray(org, dir, tfar);
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  rtcOccluded1(scene_, &ctx, &r);
  return r.tfar < 0.0f;
}

void RayScene::occluded(RTCRay* rays, unsigned count) const {
  if (count == 0) return;
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
  rtcOccluded1M(scene_, &ctx, rays, count, sizeof(RTCRay));
}

}  // namespace arealight
