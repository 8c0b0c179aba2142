// glTF material details read beside the importer: KHR_texture_transform, samplers, alpha modes,
// and the tangents normal textures need.
#include <algorithm>
#include <cmath>

#include "renderer/scene/gltf_internal.h"

namespace arealight::gltf_detail {
namespace {

bool number(const tinygltf::Value& v, double& out) {
  if (!v.IsNumber()) return false;
  out = v.GetNumberAsDouble();
  return std::isfinite(out);
}

bool pair(const tinygltf::Value& obj, const char* key, glm::vec2& out, bool& bad) {
  if (!obj.Has(key)) return false;
  const tinygltf::Value& a = obj.Get(key);
  double x = 0, y = 0;
  if (!a.IsArray() || a.ArrayLen() != 2 || !number(a.Get(0), x) || !number(a.Get(1), y) ||
      std::abs(x) > 1e9 || std::abs(y) > 1e9) {
    bad = true;
    return false;
  }
  out = glm::vec2(float(x), float(y));
  return true;
}

}  // namespace

bool read_uv_transform(const tinygltf::ExtensionMap& extensions, int tex_coord, const std::string& where,
                       UvTransform& out, std::string& error) {
  out = UvTransform{};
  out.tex_coord = tex_coord;
  auto it = extensions.find("KHR_texture_transform");
  if (it != extensions.end() && it->second.IsObject()) {
    const tinygltf::Value& e = it->second;
    bool bad = false;
    pair(e, "offset", out.offset, bad);
    pair(e, "scale", out.scale, bad);
    if (e.Has("rotation")) {
      double r = 0;
      if (!number(e.Get("rotation"), r) || std::abs(r) > 1e6) bad = true;
      out.rotation = float(r);
    }
    if (e.Has("texCoord")) {
      double t = 0;
      if (!number(e.Get("texCoord"), t) || t < 0 || t != std::floor(t) || t > 1e6) bad = true;
      out.tex_coord = int(t);
    }
    if (bad) {
      error = where + ": KHR_texture_transform needs offset and scale of 2 finite numbers, a finite "
                      "rotation and a texCoord >= 0";
      return false;
    }
  }
  if (out.tex_coord < 0 || out.tex_coord > 1) {
    error = where + ": reads TEXCOORD_" + std::to_string(out.tex_coord) + "; only TEXCOORD_0 and TEXCOORD_1 are read";
    return false;
  }
  return true;
}

void apply_sampler(const tinygltf::Sampler& s, Texture& out) {
  auto wrap = [](int w) {
    return w == TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE     ? Wrap::clamp
           : w == TINYGLTF_TEXTURE_WRAP_MIRRORED_REPEAT ? Wrap::mirror
                                                        : Wrap::repeat;
  };
  out.wrap_s = wrap(s.wrapS);
  out.wrap_t = wrap(s.wrapT);
  out.mag_nearest = s.magFilter == TINYGLTF_TEXTURE_FILTER_NEAREST;
  switch (s.minFilter) {
    case TINYGLTF_TEXTURE_FILTER_NEAREST:
      out.min_nearest = true, out.min_mipmaps = false;
      break;
    case TINYGLTF_TEXTURE_FILTER_LINEAR:
      out.min_nearest = false, out.min_mipmaps = false;
      break;
    case TINYGLTF_TEXTURE_FILTER_NEAREST_MIPMAP_NEAREST:
      out.min_nearest = true, out.min_mip_nearest = true;
      break;
    case TINYGLTF_TEXTURE_FILTER_LINEAR_MIPMAP_NEAREST:
      out.min_nearest = false, out.min_mip_nearest = true;
      break;
    case TINYGLTF_TEXTURE_FILTER_NEAREST_MIPMAP_LINEAR:
      out.min_nearest = true, out.min_mip_nearest = false;
      break;
    default:  // LINEAR_MIPMAP_LINEAR, or none given: trilinear
      break;
  }
}

bool read_alpha(const tinygltf::Material& gm, const std::string& where, Material& out,
                std::vector<std::string>& warnings, std::string& error) {
  if (gm.alphaMode.empty() || gm.alphaMode == "OPAQUE") return true;
  if (gm.alphaMode == "MASK") {
    if (!std::isfinite(gm.alphaCutoff) || gm.alphaCutoff < 0.0) {
      error = where + ": alphaCutoff must be a finite number >= 0";
      return false;
    }
    out.alpha_mask = true;
    out.alpha_cutoff = float(gm.alphaCutoff);
    return true;
  }
  if (gm.alphaMode == "BLEND") {
    out.alpha_mask = true;
    out.alpha_cutoff = 0.5f;
    warnings.push_back(where + " ('" + out.name +
                       "'): alphaMode BLEND is drawn as MASK with cutoff 0.5 (no transparency)");
    return true;
  }
  error = where + ": unknown alphaMode '" + gm.alphaMode + "'";
  return false;
}

std::vector<glm::vec4> compute_tangents(const std::vector<glm::vec3>& p, const std::vector<glm::vec3>& n,
                                        const std::vector<glm::vec2>& uv,
                                        const std::vector<std::uint32_t>& tri) {
  std::vector<glm::vec3> t(p.size(), glm::vec3(0.0f)), b(p.size(), glm::vec3(0.0f));
  for (std::size_t k = 0; k + 2 < tri.size(); k += 3) {
    const std::uint32_t i0 = tri[k], i1 = tri[k + 1], i2 = tri[k + 2];
    const glm::vec3 e1 = p[i1] - p[i0], e2 = p[i2] - p[i0];
    const glm::vec2 d1 = uv[i1] - uv[i0], d2 = uv[i2] - uv[i0];
    const float det = d1.x * d2.y - d2.x * d1.y;
    if (!(std::abs(det) > 1e-20f)) continue;
    const float r = 1.0f / det;
    const glm::vec3 sdir = (e1 * d2.y - e2 * d1.y) * r;
    const glm::vec3 tdir = (e2 * d1.x - e1 * d2.x) * r;
    for (std::uint32_t i : {i0, i1, i2}) {
      t[i] += sdir;
      b[i] += tdir;
    }
  }
  std::vector<glm::vec4> out(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) {
    const glm::vec3 nn = n[i];
    glm::vec3 tt = t[i] - nn * glm::dot(nn, t[i]);
    if (!(glm::length(tt) > 1e-12f) || !std::isfinite(glm::length(tt))) {
      // Any perpendicular: the normal texture then has no defined frame here anyway.
      tt = std::abs(nn.x) < 0.9f ? glm::cross(nn, glm::vec3(1, 0, 0)) : glm::cross(nn, glm::vec3(0, 1, 0));
    }
    tt = glm::normalize(tt);
    // glTF's v runs down the image while a normal texture's green points up it (OpenGL's
    // convention, as MikkTSpace on flipped v gives): the bitangent follows decreasing v.
    const float w = glm::dot(glm::cross(nn, tt), -b[i]) < 0.0f ? -1.0f : 1.0f;
    out[i] = glm::vec4(tt, w);
  }
  return out;
}

}  // namespace arealight::gltf_detail
