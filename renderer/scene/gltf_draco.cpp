// KHR_draco_mesh_compression: a primitive's indices and attributes decoded from memory by Debian's
// libdraco, after its header's counts have been read here and checked against the accessors.
#include <draco/compression/decode.h>

#include <cstring>

#include "renderer/scene/draco_header.h"
#include "renderer/scene/gltf_internal.h"

namespace arealight::gltf_detail {

namespace {

// Reads the payload front to back; every read says whether the bytes were there.
struct ByteReader {
  const std::uint8_t* data;
  std::size_t size;
  std::size_t at = 0;

  std::size_t left() const { return size - at; }
  bool u8(std::uint32_t& v) {
    if (left() < 1) return false;
    v = data[at++];
    return true;
  }
  bool u16(std::uint32_t& v) {
    if (left() < 2) return false;
    v = std::uint32_t(data[at]) | std::uint32_t(data[at + 1]) << 8;
    at += 2;
    return true;
  }
  bool u32(std::uint32_t& v) {
    if (left() < 4) return false;
    v = 0;
    for (int k = 3; k >= 0; --k) v = v << 8 | data[at + std::size_t(k)];
    at += 4;
    return true;
  }
  bool skip(std::size_t n) {
    if (left() < n) return false;
    at += n;
    return true;
  }
  // Draco's unsigned varint: 7 bits a byte, least significant group first, the high bit saying
  // another byte follows. A 32-bit value takes at most 5 bytes; a longer or larger one is refused.
  bool varint(std::uint32_t& v, bool& overflow) {
    std::uint64_t value = 0;
    overflow = false;
    for (int k = 0; k < 5; ++k) {
      std::uint32_t byte = 0;
      if (!u8(byte)) return false;
      value |= std::uint64_t(byte & 0x7f) << (7 * k);
      if ((byte & 0x80) == 0) {
        overflow = value > 0xffffffffu;
        v = std::uint32_t(value);
        return !overflow;
      }
    }
    overflow = true;
    return false;
  }
};

constexpr std::uint32_t kMetadataFlag = 0x8000;
constexpr int kMaxMetadataDepth = 32;

// One metadata element (entries, then named sub-elements), skipped. `error` is set on failure.
bool skip_metadata(ByteReader& in, int depth, std::string& error) {
  if (depth > kMaxMetadataDepth) {
    error = "metadata nests deeper than " + std::to_string(kMaxMetadataDepth);
    return false;
  }
  bool overflow = false;
  std::uint32_t entries = 0;
  if (!in.varint(entries, overflow)) return false;
  for (std::uint32_t e = 0; e < entries; ++e) {  // each entry consumes bytes: the loop ends with the payload
    std::uint32_t name = 0, value = 0;
    if (!in.u8(name) || !in.skip(name) || !in.varint(value, overflow) || !in.skip(value)) return false;
  }
  std::uint32_t children = 0;
  if (!in.varint(children, overflow)) return false;
  for (std::uint32_t c = 0; c < children; ++c) {
    std::uint32_t name = 0;
    if (!in.u8(name) || !in.skip(name) || !skip_metadata(in, depth + 1, error)) return false;
  }
  return true;
}

// Sets `error` (unless a deeper reader set it) to name the field the payload ended or broke in.
bool truncated(std::string& error, const char* what) {
  if (error.empty()) error = std::string("header is truncated or malformed at ") + what;
  return false;
}

// The counts after the header and its metadata, and for a sequential mesh its connectivity
// method, checked against the bytes left.
bool read_counts(ByteReader& in, bool v22, DracoHeader& out, std::string& error) {
  bool overflow = false;
  if (out.edgebreaker) {
    std::uint32_t traversal = 0, new_vertices = 0;
    if (!in.u8(traversal)) return truncated(error, "the edgebreaker traversal");
    if (traversal > 2) {
      error = "unknown edgebreaker traversal " + std::to_string(traversal) + " (0 standard, 1 predictive, 2 valence)";
      return false;
    }
    if (!v22 && !in.varint(new_vertices, overflow)) return truncated(error, "the count of new vertices");
    if (!in.varint(out.vertices, overflow)) return truncated(error, "the count of vertices");
    if (!in.varint(out.faces, overflow)) return truncated(error, "the count of faces");
    if (std::uint64_t(out.vertices) > 3 * std::uint64_t(out.faces)) {
      error = "header declares " + std::to_string(out.vertices) + " vertices for " + std::to_string(out.faces) +
              " faces (at most 3 a face)";
      return false;
    }
    out.connectivity_at = in.at;
    return true;
  }
  const bool counts = v22 ? in.varint(out.faces, overflow) && in.varint(out.points, overflow)
                          : in.u32(out.faces) && in.u32(out.points);
  if (!counts) return truncated(error, "the counts of faces and points");
  out.connectivity_at = in.at;
  std::uint32_t connectivity = 0;
  if (!in.u8(connectivity)) return truncated(error, "the connectivity method");
  if (connectivity > 1) {
    error = "unknown sequential connectivity method " + std::to_string(connectivity);
    return false;
  }
  // Uncompressed indices take a fixed width each: the payload must hold them all.
  const std::uint64_t width = out.points < 256 ? 1 : out.points < 65536 ? 2 : out.points < (1u << 21) ? 1 : 4;
  if (connectivity == 1 && 3 * std::uint64_t(out.faces) * width > in.left()) {
    error = "header declares " + std::to_string(out.faces) + " faces of uncompressed indices, the payload holds " +
            std::to_string(in.left()) + " bytes";
    return false;
  }
  return true;
}

// The mesh's faces as indices, each checked against its points.
bool copy_faces(const draco::Mesh& mesh, DracoPrimitive& out, std::string& error) {
  const std::size_t points = mesh.num_points();
  const std::size_t faces = mesh.num_faces();
  out.indices.resize(faces * 3);
  for (std::size_t f = 0; f < faces; ++f) {
    const draco::Mesh::Face& face = mesh.face(draco::FaceIndex(std::uint32_t(f)));
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t p = face[k].value();
      if (p >= points) {
        error = "Draco: face " + std::to_string(f) + " names point " + std::to_string(p) + " of " +
                std::to_string(points);
        return false;
      }
      out.indices[f * 3 + std::size_t(k)] = p;
    }
  }
  return true;
}

// The glTF attributes (name to Draco unique id) as floats per point.
bool copy_attributes(const draco::Mesh& mesh, const std::map<std::string, int>& ids, DracoPrimitive& out,
                     std::string& error) {
  const std::size_t points = mesh.num_points();
  for (const auto& [name, id] : ids) {
    const draco::PointAttribute* att = id >= 0 ? mesh.GetAttributeByUniqueId(std::uint32_t(id)) : nullptr;
    if (att == nullptr) {
      error = "Draco: attribute " + name + " (id " + std::to_string(id) + ") is not in the payload";
      return false;
    }
    const int comps = att->num_components();
    if (comps < 1 || comps > 4) {
      error = "Draco: attribute " + name + " has " + std::to_string(comps) + " components";
      return false;
    }
    std::vector<float>& values = out.attributes[name];
    values.assign(points * std::size_t(comps), 0.0f);
    for (std::size_t p = 0; p < points; ++p) {
      if (!att->ConvertValue<float>(att->mapped_index(draco::PointIndex(std::uint32_t(p))), std::int8_t(comps),
                                    &values[p * std::size_t(comps)])) {
        error = "Draco: attribute " + name + " could not be read";
        return false;
      }
    }
    out.components[name] = comps;
  }
  return true;
}

}  // namespace

bool read_draco_header(const std::uint8_t* data, std::size_t size, DracoHeader& out, std::string& error) {
  out = DracoHeader{};
  error.clear();
  ByteReader in{data, size};
  static const char kMagic[5] = {'D', 'R', 'A', 'C', 'O'};
  if (size < 5 || std::memcmp(data, kMagic, 5) != 0) {
    error = "not a Draco payload (no DRACO magic)";
    return false;
  }
  in.at = 5;
  std::uint32_t major = 0, minor = 0, type = 0, method = 0, flags = 0;
  if (!in.u8(major) || !in.u8(minor)) return truncated(error, "its version");
  out.version_major = int(major);
  out.version_minor = int(minor);
  if (major != 2 || minor > 2) {
    error = "bitstream version " + std::to_string(major) + "." + std::to_string(minor) +
            " is not read (versions 2.0 to 2.2 are)";
    return false;
  }
  if (!in.u8(type) || !in.u8(method) || !in.u16(flags)) return truncated(error, "its encoder type, method and flags");
  if (type != 1) {
    error = type == 0 ? "a point cloud, not a triangle mesh" : "unknown geometry type " + std::to_string(type);
    return false;
  }
  if (method > 1) {
    error = "unknown encoding method " + std::to_string(method) + " (0 sequential, 1 edgebreaker are read)";
    return false;
  }
  out.edgebreaker = method == 1;
  bool overflow = false;
  if ((flags & kMetadataFlag) != 0) {
    // The attributes' metadata (each after its attribute's id), then the geometry's.
    std::uint32_t count = 0;
    if (!in.varint(count, overflow)) return truncated(error, "its metadata");
    for (std::uint32_t a = 0; a < count; ++a) {
      std::uint32_t id = 0;
      if (!in.varint(id, overflow) || !skip_metadata(in, 0, error)) return truncated(error, "its metadata");
    }
    if (!skip_metadata(in, 0, error)) return truncated(error, "its metadata");
  }
  return read_counts(in, minor == 2, out, error);
}

bool decode_draco(const std::uint8_t* data, std::size_t size, const std::map<std::string, int>& ids,
                  std::size_t max_points, std::size_t max_indices, DracoPrimitive& out, std::string& error) {
  out = DracoPrimitive{};
  DracoHeader header;
  std::string why;
  if (!read_draco_header(data, size, header, why)) {
    error = "Draco: " + why;
    return false;
  }
  // libdraco sizes its corner table and attribute arrays from these counts: bound them first. A
  // point is at least one vertex, so the vertices bound the points too (points <= 3 x faces).
  const std::uint64_t claimed_points = header.edgebreaker ? header.vertices : header.points;
  if (claimed_points > max_points || std::uint64_t(header.faces) * 3 > max_indices) {
    error = "Draco: header declares " + std::to_string(header.faces) + " faces and " +
            std::to_string(claimed_points) + (header.edgebreaker ? " vertices" : " points") +
            ", more than the accessors' " + std::to_string(max_indices) + " indices and " +
            std::to_string(max_points) + " vertices";
    return false;
  }
  draco::DecoderBuffer buffer;
  buffer.Init(reinterpret_cast<const char*>(data), size);
  auto type = draco::Decoder::GetEncodedGeometryType(&buffer);
  if (!type.ok() || type.value() != draco::TRIANGULAR_MESH) {
    error = "not a Draco triangle mesh";
    return false;
  }
  draco::Decoder decoder;
  auto decoded = decoder.DecodeMeshFromBuffer(&buffer);
  if (!decoded.ok()) {
    error = std::string("Draco: ") + decoded.status().error_msg();
    return false;
  }
  const std::unique_ptr<draco::Mesh> mesh = std::move(decoded).value();
  if (mesh == nullptr) {
    error = "Draco: no mesh";
    return false;
  }
  const std::size_t points = mesh->num_points();
  const std::size_t faces = mesh->num_faces();
  if (points > max_points || faces > max_indices / 3) {
    error = "Draco: " + std::to_string(points) + " points and " + std::to_string(faces) +
            " faces exceed the accessors' counts";
    return false;
  }
  out.vertex_count = points;
  return copy_faces(*mesh, out, error) && copy_attributes(*mesh, ids, out, error);
}

}  // namespace arealight::gltf_detail
