// glTF materials and their textures: images decoded once each, textures per (image, sampler,
// colour space), the metallic-roughness and specular-glossiness workflows and their extensions,
// KHR_texture_transform, samplers, alpha modes, and the tangents normal textures need.
#include <algorithm>
#include <cmath>

#include "renderer/scene/gltf_importer.h"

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

bool Importer::check_image_uris() {
  for (std::size_t i = 0; i < m_.images.size(); ++i) {
    const tinygltf::Image& im = m_.images[i];
    if (im.bufferView >= 0 || ctx_.decoded.count(int(i)) || im.uri.empty()) continue;
    if (is_data_uri(im.uri)) continue;
    if (!uri_is_relative_and_inside(im.uri) || find_file(*ctx_.files, im.uri) == nullptr) {
      return fail("image " + std::to_string(i) + ": uri '" + im.uri +
                  "' refused: only data: URIs and files of the same upload may be referenced");
    }
  }
  return true;
}

bool Importer::image(int index, Image& out) {
  const std::string where = "image " + std::to_string(index);
  if (index < 0 || std::size_t(index) >= m_.images.size()) {
    return fail(where + " does not exist (" + std::to_string(m_.images.size()) + " images)");
  }
  auto it = ctx_.decoded.find(index);
  if (it != ctx_.decoded.end()) {
    out = it->second;
    return true;
  }
  const tinygltf::Image& im = m_.images[std::size_t(index)];
  std::string error;
  if (im.bufferView >= 0) {
    const tinygltf::BufferView* bv = std::size_t(im.bufferView) < m_.bufferViews.size()
                                         ? &m_.bufferViews[std::size_t(im.bufferView)]
                                         : nullptr;
    const std::uint8_t* base = nullptr;
    const std::size_t len = bv ? bv->byteLength : 0;
    if (!view_range(im.bufferView, 0, 1, len, 1, where, base)) return false;
    if (!decode_within_budget(ctx_, base, len, out, error)) return fail(where + ": " + error);
  } else {
    const std::vector<std::uint8_t>* f =
        uri_is_relative_and_inside(im.uri) ? find_file(*ctx_.files, im.uri) : nullptr;
    if (f == nullptr) {
      return fail(where + ": uri '" + im.uri +
                  "' refused: only data: URIs and files of the same upload may be referenced");
    }
    if (!decode_within_budget(ctx_, f->data(), f->size(), out, error)) {
      return fail(where + " ('" + im.uri + "'): " + error);
    }
  }
  ctx_.decoded[index] = out;  // a second use (sRGB and linear) decodes once
  return true;
}

bool Importer::texture_info(const tinygltf::TextureInfo& info, bool srgb, const std::string& where,
                            int& out, UvTransform& uv) {
  out = -1;
  if (info.index < 0) return true;
  std::string error;
  if (!gltf_detail::read_uv_transform(info.extensions, info.texCoord, where, uv, error)) return fail(error);
  return texture(info.index, srgb, where, out);
}

bool Importer::texture(int gltf_texture, bool srgb, const std::string& where, int& out) {
  out = -1;
  if (gltf_texture < 0) return true;
  if (std::size_t(gltf_texture) >= m_.textures.size()) {
    return fail(where + ": texture " + std::to_string(gltf_texture) + " does not exist (" +
                std::to_string(m_.textures.size()) + " textures)");
  }
  const tinygltf::Texture& gt = m_.textures[std::size_t(gltf_texture)];
  int source = gt.source;
  // EXT_texture_webp names the WebP image to prefer (its source may be the only one).
  if (const tinygltf::Value* webp = find_ext(gt.extensions, "EXT_texture_webp")) {
    double ws = -1;
    if (!value_number(*webp, "source", ws) || ws < 0 || ws >= double(m_.images.size())) {
      return fail(where + ": texture " + std::to_string(gltf_texture) + ": EXT_texture_webp has no valid source");
    }
    source = int(ws);
  }
  if (source < 0) {
    if (gt.extensions.count("KHR_texture_basisu")) {
      warn(where + ": texture " + std::to_string(gltf_texture) +
           " is KTX2 (KHR_texture_basisu), which is not read; the texture is skipped");
    } else {
      warn(where + ": texture " + std::to_string(gltf_texture) + " has no image we can read");
    }
    return true;
  }
  const int sampler = gt.sampler >= 0 && std::size_t(gt.sampler) < m_.samplers.size() ? gt.sampler : -1;
  auto key = std::make_tuple(source, sampler, srgb);
  auto it = texture_map_.find(key);
  if (it != texture_map_.end()) {
    out = it->second;
    return true;
  }
  Texture t;
  if (!image(source, t.image)) return false;
  const tinygltf::Image& im = m_.images[std::size_t(source)];
  t.name = !im.name.empty()                          ? im.name
           : !im.uri.empty() && !is_data_uri(im.uri) ? im.uri
                                                     : "image" + std::to_string(source);
  t.srgb = srgb;
  // The sampler's wrap modes and filters (glTF's defaults: repeat, trilinear).
  if (sampler >= 0) gltf_detail::apply_sampler(m_.samplers[std::size_t(sampler)], t);
  out = int(scene_.textures.size());
  scene_.textures.push_back(std::move(t));
  texture_map_[key] = out;
  return true;
}

// The dielectric specular level: ((ior - 1) / (ior + 1))^2 (KHR_materials_ior, ior 1.5 by default)
// times specularFactor and the mean of specularColorFactor (KHR_materials_specular), at most 1.
// Their textures are not read (a warning says so).
bool Importer::dielectric_f0(const tinygltf::Material& gm, const std::string& where, float& out) {
  double ior = 1.5, factor = 1.0;
  if (const tinygltf::Value* e = find_ext(gm.extensions, "KHR_materials_ior")) {
    value_number(*e, "ior", ior);
    if (!std::isfinite(ior) || (ior < 1.0 && ior != 0.0) || ior > 1e6) return fail(where + ": ior must be 0 or >= 1");
  }
  // ior 0 is the extension's spelling of "no refraction, full specular" (F0 of 1).
  const double r = ior == 0.0 ? 1.0 : (ior - 1.0) / (ior + 1.0);
  if (const tinygltf::Value* e = find_ext(gm.extensions, "KHR_materials_specular")) {
    value_number(*e, "specularFactor", factor);
    if (e->IsObject() && e->Has("specularColorFactor")) {
      const tinygltf::Value& c = e->Get("specularColorFactor");
      if (!c.IsArray() || c.ArrayLen() != 3) return fail(where + ": specularColorFactor must have 3 numbers");
      double sum = 0.0;
      for (int k = 0; k < 3; ++k) sum += c.Get(k).IsNumber() ? c.Get(k).GetNumberAsDouble() : 1.0;
      factor *= sum / 3.0;
    }
    if (e->IsObject() && (e->Has("specularTexture") || e->Has("specularColorTexture"))) {
      warn(where + ": KHR_materials_specular textures are ignored");
    }
  }
  if (!std::isfinite(factor) || factor < 0.0) return fail(where + ": specular factors must be finite and >= 0");
  out = float(std::min(1.0, r * r * factor));
  return true;
}

bool Importer::build_materials() {
  for (std::size_t i = 0; i < m_.materials.size(); ++i) {
    const tinygltf::Material& gm = m_.materials[i];
    const std::string where = "material " + std::to_string(i);
    Material mat;
    mat.name = gm.name.empty() ? "material" + std::to_string(i) : gm.name;
    mat.double_sided = gm.doubleSided;
    const tinygltf::Value* sg = find_ext(gm.extensions, "KHR_materials_pbrSpecularGlossiness");
    if (sg != nullptr && sg->IsObject()) {
      if (!read_specular_glossiness(*sg, where, mat)) return false;
    } else if (!read_metallic_roughness(gm.pbrMetallicRoughness, where, mat)) {
      return false;
    }
    if (gm.emissiveFactor.size() != 3) return fail(where + ": emissiveFactor must have 3 numbers");
    for (int c = 0; c < 3; ++c) mat.emissive_factor[c] = float(gm.emissiveFactor[std::size_t(c)]);
    if (!texture_info(gm.emissiveTexture, true, where + " emissiveTexture", mat.emissive_texture,
                      mat.emissive_uv) ||
        !read_normal_occlusion(gm, where, mat)) {
      return false;
    }
    {
      std::string error;
      if (!gltf_detail::read_alpha(gm, where, mat, result_.warnings, error)) return fail(error);
    }
    if (const tinygltf::Value* es = find_ext(gm.extensions, "KHR_materials_emissive_strength")) {
      double s = 1.0;
      if (value_number(*es, "emissiveStrength", s) && s >= 0.0) {
        mat.emissive_strength = float(s);
      } else if (es->IsObject() && es->Has("emissiveStrength")) {
        warn(where + ": emissiveStrength must be a number >= 0; using 1");
      }
    }
    if (!dielectric_f0(gm, where, mat.dielectric_f0)) return false;
    for (int c = 0; c < 4; ++c) {
      if (!std::isfinite(mat.base_color_factor[c])) return fail(where + ": non-finite colour");
    }
    for (int c = 0; c < 3; ++c) {
      if (!std::isfinite(mat.emissive_factor[c]) || mat.emissive_factor[c] < 0.0f) {
        return fail(where + ": emissiveFactor must be finite and >= 0");
      }
    }
    if (!std::isfinite(mat.emissive_strength)) return fail(where + ": non-finite emissiveStrength");
    scene_.materials.push_back(mat);
  }
  return true;
}

bool Importer::read_specular_glossiness(const tinygltf::Value& sg, const std::string& where, Material& mat) {
  // The specular-glossiness workflow, approximated: diffuse is the base colour, no metal.
  mat.metallic = 0.0f;
  double g = 1.0;
  value_number(sg, "glossinessFactor", g);
  mat.roughness = float(std::clamp(1.0 - g, 0.0, 1.0));
  if (sg.Has("diffuseFactor")) {
    const tinygltf::Value& df = sg.Get("diffuseFactor");
    if (!df.IsArray() || df.ArrayLen() != 4) {
      return fail(where + ": diffuseFactor must have 4 numbers");
    }
    for (int c = 0; c < 4; ++c) {
      if (!df.Get(c).IsNumber() || !std::isfinite(df.Get(c).GetNumberAsDouble())) {
        return fail(where + ": diffuseFactor must have 4 numbers");
      }
      mat.base_color_factor[c] = float(df.Get(c).GetNumberAsDouble());
    }
  }
  if (sg.Has("diffuseTexture")) {
    const tinygltf::Value& dt = sg.Get("diffuseTexture");
    double idx = -1, tc = 0;
    if (!value_number(dt, "index", idx) || idx < 0 || idx > 1e9) {
      return fail(where + ": diffuseTexture has no valid index");
    }
    value_number(dt, "texCoord", tc);
    tinygltf::ExtensionMap dt_ext;
    if (dt.Has("extensions") && dt.Get("extensions").IsObject()) {
      const tinygltf::Value& ev = dt.Get("extensions");
      for (const std::string& k : ev.Keys()) dt_ext[k] = ev.Get(k);
    }
    std::string error;
    if (!gltf_detail::read_uv_transform(dt_ext, tc >= 0 && tc < 1e6 ? int(tc) : -1,
                                        where + " diffuseTexture", mat.base_color_uv, error)) {
      return fail(error);
    }
    if (!texture(int(idx), true, where + " diffuseTexture", mat.base_color_texture)) return false;
  }
  if (sg.Has("specularGlossinessTexture")) {
    warn(where + ": specularGlossinessTexture is ignored");
  }
  return true;
}

bool Importer::read_metallic_roughness(const tinygltf::PbrMetallicRoughness& pbr, const std::string& where,
                                       Material& mat) {
  if (pbr.baseColorFactor.size() != 4) {
    return fail(where + ": baseColorFactor must have 4 numbers");
  }
  for (int c = 0; c < 4; ++c)
    mat.base_color_factor[c] = float(pbr.baseColorFactor[std::size_t(c)]);
  mat.metallic = float(std::clamp(pbr.metallicFactor, 0.0, 1.0));
  mat.roughness = float(std::clamp(pbr.roughnessFactor, 0.0, 1.0));
  return texture_info(pbr.baseColorTexture, true, where + " baseColorTexture", mat.base_color_texture,
                      mat.base_color_uv) &&
         texture_info(pbr.metallicRoughnessTexture, false, where + " metallicRoughnessTexture",
                      mat.metallic_roughness_texture, mat.metallic_roughness_uv);
}

// Normal and occlusion textures: textureInfos with a scale or strength of their own.
bool Importer::read_normal_occlusion(const tinygltf::Material& gm, const std::string& where, Material& mat) {
  tinygltf::TextureInfo ni;
  ni.index = gm.normalTexture.index;
  ni.texCoord = gm.normalTexture.texCoord;
  ni.extensions = gm.normalTexture.extensions;
  if (!texture_info(ni, false, where + " normalTexture", mat.normal_texture, mat.normal_uv)) return false;
  mat.normal_scale = float(gm.normalTexture.scale);
  tinygltf::TextureInfo oi;
  oi.index = gm.occlusionTexture.index;
  oi.texCoord = gm.occlusionTexture.texCoord;
  oi.extensions = gm.occlusionTexture.extensions;
  if (!texture_info(oi, false, where + " occlusionTexture", mat.occlusion_texture, mat.occlusion_uv)) {
    return false;
  }
  mat.occlusion_strength = float(std::clamp(gm.occlusionTexture.strength, 0.0, 1.0));
  if (!std::isfinite(mat.normal_scale) || std::abs(mat.normal_scale) > 1e6f ||
      !std::isfinite(gm.occlusionTexture.strength)) {
    return fail(where + ": normalTexture scale and occlusionTexture strength must be finite");
  }
  return true;
}

}  // namespace arealight::gltf_detail
