// The header of a Draco bitstream (KHR_draco_mesh_compression's payload), read by us before
// libdraco sees the payload: libdraco sizes its buffers from these counts, so they are checked
// against the glTF accessors first.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace arealight::gltf_detail {

// What a Draco mesh payload declares ahead of its connectivity data.
struct DracoHeader {
  int version_major = 0;
  int version_minor = 0;
  bool edgebreaker = false;    // encoder method: edgebreaker, else sequential
  std::uint32_t faces = 0;     // triangles
  std::uint32_t points = 0;    // sequential: the mesh's points
  std::uint32_t vertices = 0;  // edgebreaker: its encoded vertices (each is at least one point)
  std::size_t connectivity_at = 0;  // offset of the first byte after the counts
};

// Reads the header of bitstream versions 2.0 to 2.2 of a triangle mesh (sequential or
// edgebreaker), skipping its metadata. A payload that is not Draco, is truncated or malformed, is a
// point cloud, or uses a version or method not read here is refused with `error` saying which.
bool read_draco_header(const std::uint8_t* data, std::size_t size, DracoHeader& out,
                       std::string& error);

}  // namespace arealight::gltf_detail
