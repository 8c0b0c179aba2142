// KHR_draco_mesh_compression: a primitive's indices and attributes decoded from memory by Debian's
// libdraco.
#include <draco/compression/decode.h>

#include "renderer/scene/gltf_internal.h"

namespace arealight::gltf_detail {

bool decode_draco(const std::uint8_t* data, std::size_t size, const std::map<std::string, int>& ids,
                  std::size_t max_points, std::size_t max_indices, DracoPrimitive& out, std::string& error) {
  out = DracoPrimitive{};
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
  out.indices.resize(faces * 3);
  for (std::size_t f = 0; f < faces; ++f) {
    const draco::Mesh::Face& face = mesh->face(draco::FaceIndex(std::uint32_t(f)));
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
  for (const auto& [name, id] : ids) {
    const draco::PointAttribute* att = id >= 0 ? mesh->GetAttributeByUniqueId(std::uint32_t(id)) : nullptr;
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

}  // namespace arealight::gltf_detail
