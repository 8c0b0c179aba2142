// Accessors and bufferViews: ranges checked against their buffers, components read as floats
// or indices, and the bufferViews EXT_meshopt_compression decodes into bytes of their own.
#include "renderer/scene/gltf_importer.h"

#include <algorithm>

namespace arealight::gltf_detail {

namespace {

// Reads one component, mapping normalized integers to [0,1] or [-1,1] as the spec defines.
float read_component(const std::uint8_t* p, int ctype, bool normalized) {
  switch (ctype) {
    case TINYGLTF_COMPONENT_TYPE_FLOAT: {
      float f;
      std::memcpy(&f, p, 4);
      return f;
    }
    case TINYGLTF_COMPONENT_TYPE_BYTE: {
      const auto c = static_cast<std::int8_t>(*p);
      return normalized ? std::max(float(c) / 127.0f, -1.0f) : float(c);
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return normalized ? float(*p) / 255.0f : float(*p);
    case TINYGLTF_COMPONENT_TYPE_SHORT: {
      std::int16_t c;
      std::memcpy(&c, p, 2);
      return normalized ? std::max(float(c) / 32767.0f, -1.0f) : float(c);
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
      std::uint16_t c;
      std::memcpy(&c, p, 2);
      return normalized ? float(c) / 65535.0f : float(c);
    }
    case TINYGLTF_COMPONENT_TYPE_INT: {
      std::int32_t c;
      std::memcpy(&c, p, 4);
      return normalized ? std::max(float(double(c) / 2147483647.0), -1.0f) : float(c);
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
      std::uint32_t c;
      std::memcpy(&c, p, 4);
      return normalized ? float(double(c) / 4294967295.0) : float(c);
    }
    default:
      return 0.0f;
  }
}

std::uint64_t read_unsigned(const std::uint8_t* p, int csize) {
  if (csize == 1) return *p;
  if (csize == 2) {
    std::uint16_t v;
    std::memcpy(&v, p, 2);
    return v;
  }
  std::uint32_t v;
  std::memcpy(&v, p, 4);
  return v;
}

}  // namespace

bool Importer::view_range(int bv_index, std::size_t offset, std::size_t stride, std::size_t count,
                          std::size_t elem, const std::string& what, const std::uint8_t*& base) {
  if (bv_index < 0 || std::size_t(bv_index) >= m_.bufferViews.size()) {
    return fail(what + ": bufferView " + std::to_string(bv_index) + " does not exist (" +
                std::to_string(m_.bufferViews.size()) + " bufferViews)");
  }
  const tinygltf::BufferView& bv = m_.bufferViews[std::size_t(bv_index)];
  const std::string bv_name = "bufferView " + std::to_string(bv_index);
  if (bv.buffer < 0 || std::size_t(bv.buffer) >= m_.buffers.size()) {
    return fail(bv_name + ": buffer " + std::to_string(bv.buffer) + " does not exist (" +
                std::to_string(m_.buffers.size()) + " buffers)");
  }
  // A view EXT_meshopt_compression decoded holds its own bytes; any other lies in its buffer.
  const std::uint8_t* view_base = nullptr;
  if (auto dv = decoded_views_.find(bv_index); dv != decoded_views_.end()) {
    view_base = dv->second.data();
  } else {
    const std::size_t buf_size = m_.buffers[std::size_t(bv.buffer)].data.size();
    if (bv.byteLength > buf_size || bv.byteOffset > buf_size - bv.byteLength) {
      return fail(bv_name + ": byteOffset " + std::to_string(bv.byteOffset) + " + byteLength " +
                  std::to_string(bv.byteLength) + " exceeds buffer " + std::to_string(bv.buffer) +
                  " (" + std::to_string(buf_size) + " bytes)");
    }
    view_base = m_.buffers[std::size_t(bv.buffer)].data.data() + bv.byteOffset;
  }
  if (count == 0) {
    base = view_base;
    return true;
  }
  // count and stride are bounded by the callers, so this product cannot overflow 64 bits.
  const std::size_t span = (count - 1) * stride + elem;
  if (offset > bv.byteLength || span > bv.byteLength - offset) {
    return fail(what + ": byteOffset " + std::to_string(offset) + " + count " +
                std::to_string(count) + " x stride " + std::to_string(stride) + " exceeds " +
                bv_name + " (" + std::to_string(bv.byteLength) + " bytes)");
  }
  base = view_base + offset;
  return true;
}

bool Importer::view_accessor(int index, const std::string& what, View& v) {
  if (index < 0 || std::size_t(index) >= m_.accessors.size()) {
    return fail(what + ": accessor " + std::to_string(index) + " does not exist (" +
                std::to_string(m_.accessors.size()) + " accessors)");
  }
  const tinygltf::Accessor& a = m_.accessors[std::size_t(index)];
  const std::string an = accessor_name(index) + " (" + what + ")";
  v.comps = tinygltf::GetNumComponentsInType(std::uint32_t(a.type));
  v.csize = tinygltf::GetComponentSizeInBytes(std::uint32_t(a.componentType));
  v.ctype = a.componentType;
  v.normalized = a.normalized;
  if (v.comps <= 0) return fail(an + ": unknown type " + std::to_string(a.type));
  if (v.csize <= 0 || a.componentType == TINYGLTF_COMPONENT_TYPE_DOUBLE) {
    return fail(an + ": unknown componentType " + std::to_string(a.componentType));
  }
  if (a.count > kMaxAccessorCount) {
    return fail(an + ": count " + std::to_string(a.count) + " exceeds the limit of " +
                std::to_string(kMaxAccessorCount));
  }
  v.count = a.count;
  const std::size_t elem = std::size_t(v.comps) * std::size_t(v.csize);
  if (a.bufferView < 0) {
    v.base = nullptr;
    v.stride = elem;
    return true;
  }
  if (std::size_t(a.bufferView) < m_.bufferViews.size()) {
    const std::size_t bs = m_.bufferViews[std::size_t(a.bufferView)].byteStride;
    if (bs != 0 && (bs < elem || bs > 252)) {
      return fail(an + ": bufferView " + std::to_string(a.bufferView) + " byteStride " +
                  std::to_string(bs) + " is invalid for elements of " + std::to_string(elem) +
                  " bytes");
    }
    v.stride = bs != 0 ? bs : elem;
  }
  return view_range(a.bufferView, a.byteOffset, v.stride, v.count, elem, an, v.base);
}

bool Importer::read_floats(int index, const std::string& what, int want_comps, bool allow_int,
                           std::vector<float>& out, std::size_t& count) {
  View v;
  if (!view_accessor(index, what, v)) return false;
  const std::string an = accessor_name(index) + " (" + what + ")";
  if (v.comps != want_comps) {
    return fail(an + ": has " + std::to_string(v.comps) + " components, expected " +
                std::to_string(want_comps));
  }
  const bool is_float = v.ctype == TINYGLTF_COMPONENT_TYPE_FLOAT;
  const bool small_int = v.csize <= 2;
  if (!is_float && !(allow_int && small_int)) {
    return fail(an + ": componentType " + std::to_string(v.ctype) + " is not allowed here");
  }
  count = v.count;
  out.assign(v.count * std::size_t(v.comps), 0.0f);
  if (v.base != nullptr) {
    for (std::size_t i = 0; i < v.count; ++i) {
      const std::uint8_t* e = v.base + i * v.stride;
      for (int c = 0; c < v.comps; ++c) {
        out[i * std::size_t(v.comps) + std::size_t(c)] =
            read_component(e + std::size_t(c) * std::size_t(v.csize), v.ctype, v.normalized);
      }
    }
  }
  const tinygltf::Accessor& a = m_.accessors[std::size_t(index)];
  if (a.sparse.isSparse) {
    const int n = a.sparse.count;
    if (n <= 0 || std::size_t(n) > v.count) {
      return fail(an + ": sparse count " + std::to_string(n) + " must be in [1, " +
                  std::to_string(v.count) + "]");
    }
    const int ictype = a.sparse.indices.componentType;
    if (ictype != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
        ictype != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
        ictype != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT) {
      return fail(an + ": sparse indices componentType " + std::to_string(ictype) +
                  " is not an unsigned integer type");
    }
    if (a.sparse.indices.byteOffset < 0 || a.sparse.values.byteOffset < 0) {
      return fail(an + ": sparse byteOffset is negative");
    }
    const int isize = tinygltf::GetComponentSizeInBytes(std::uint32_t(ictype));
    const std::size_t elem = std::size_t(v.comps) * std::size_t(v.csize);
    const std::uint8_t* ibase = nullptr;
    const std::uint8_t* vbase = nullptr;
    if (!view_range(a.sparse.indices.bufferView, std::size_t(a.sparse.indices.byteOffset),
                    std::size_t(isize), std::size_t(n), std::size_t(isize), an + " sparse indices",
                    ibase) ||
        !view_range(a.sparse.values.bufferView, std::size_t(a.sparse.values.byteOffset), elem,
                    std::size_t(n), elem, an + " sparse values", vbase)) {
      return false;
    }
    for (std::size_t k = 0; k < std::size_t(n); ++k) {
      const std::uint64_t target = read_unsigned(ibase + k * std::size_t(isize), isize);
      if (target >= v.count) {
        return fail(an + ": sparse index " + std::to_string(target) + " out of range (count " +
                    std::to_string(v.count) + ")");
      }
      for (int c = 0; c < v.comps; ++c) {
        out[target * std::size_t(v.comps) + std::size_t(c)] = read_component(
            vbase + k * elem + std::size_t(c) * std::size_t(v.csize), v.ctype, v.normalized);
      }
    }
  }
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (!std::isfinite(out[i])) {
      return fail(an + ": element " + std::to_string(i / std::size_t(v.comps)) +
                  " is not a finite number");
    }
  }
  return true;
}

bool Importer::read_indices(int index, const std::string& what, std::vector<std::uint32_t>& out) {
  View v;
  if (!view_accessor(index, what, v)) return false;
  const std::string an = accessor_name(index) + " (" + what + ")";
  if (v.comps != 1) return fail(an + ": indices must be SCALAR");
  if (v.ctype == TINYGLTF_COMPONENT_TYPE_FLOAT) return fail(an + ": indices must be integers");
  if (m_.accessors[std::size_t(index)].sparse.isSparse) {
    return fail(an + ": sparse index accessors are not supported");
  }
  const bool is_signed = v.ctype == TINYGLTF_COMPONENT_TYPE_BYTE ||
                         v.ctype == TINYGLTF_COMPONENT_TYPE_SHORT ||
                         v.ctype == TINYGLTF_COMPONENT_TYPE_INT;
  out.assign(v.count, 0);
  if (v.base == nullptr) return true;
  for (std::size_t i = 0; i < v.count; ++i) {
    std::uint64_t u = read_unsigned(v.base + i * v.stride, v.csize);
    if (is_signed) {
      const std::uint64_t sign_bit = std::uint64_t(1) << (8 * v.csize - 1);
      if (u & sign_bit) return fail(an + ": index " + std::to_string(i) + " is negative");
    }
    out[i] = std::uint32_t(u);
  }
  return true;
}

bool Importer::decode_meshopt_views() {
  // Decoded bytes: at most 256 per input byte (and 64 MiB for small files), so a small file
  // cannot claim gigabytes.
  const std::size_t cap = std::max<std::size_t>(std::size_t(64) << 20, input_size_ * 256);
  std::size_t total = 0;
  for (std::size_t i = 0; i < m_.bufferViews.size(); ++i) {
    const tinygltf::Value* e = find_ext(m_.bufferViews[i].extensions, "EXT_meshopt_compression");
    if (e == nullptr) continue;
    const std::string where = "bufferView " + std::to_string(i) + " EXT_meshopt_compression";
    double buffer = -1, offset = 0, length = -1, stride = -1, count = -1;
    value_number(*e, "byteOffset", offset);
    if (!value_number(*e, "buffer", buffer) || !value_number(*e, "byteLength", length) ||
        !value_number(*e, "byteStride", stride) || !value_number(*e, "count", count) || buffer < 0 ||
        buffer >= double(m_.buffers.size()) || offset < 0 || length < 0 || stride < 1 || stride > 256 ||
        count < 0 || count > double(kMaxAccessorCount)) {
      return fail(where + ": needs buffer, byteLength, byteStride (1 to 256) and count (at most " +
                  std::to_string(kMaxAccessorCount) + ")");
    }
    std::string mode = "ATTRIBUTES", filter = "NONE";
    if (e->Has("mode") && e->Get("mode").IsString()) mode = e->Get("mode").Get<std::string>();
    if (e->Has("filter") && e->Get("filter").IsString()) filter = e->Get("filter").Get<std::string>();
    const std::vector<unsigned char>& src = m_.buffers[std::size_t(buffer)].data;
    if (length > double(src.size()) || offset > double(src.size()) - length) {
      return fail(where + ": byteOffset " + std::to_string(std::size_t(offset)) + " + byteLength " +
                  std::to_string(std::size_t(length)) + " exceeds buffer " + std::to_string(std::size_t(buffer)) +
                  " (" + std::to_string(src.size()) + " bytes)");
    }
    const std::size_t n = std::size_t(count), st = std::size_t(stride);
    if (n * st != m_.bufferViews[i].byteLength) {
      return fail(where + ": count x byteStride " + std::to_string(n * st) + " differs from the bufferView's byteLength " +
                  std::to_string(m_.bufferViews[i].byteLength));
    }
    total += n * st;
    if (total > cap) {
      return fail(where + ": decoded views need " + std::to_string(total) + " bytes, more than the limit of " +
                  std::to_string(cap) + " for a file of " + std::to_string(input_size_) + " bytes");
    }
    std::vector<std::uint8_t> out;
    std::string error;
    if (!gltf_detail::decode_meshopt(src.data() + std::size_t(offset), std::size_t(length), n, st, mode, filter, out,
                                     error)) {
      return fail(where + ": " + error);
    }
    decoded_views_[int(i)] = std::move(out);
  }
  return true;
}

}  // namespace arealight::gltf_detail
