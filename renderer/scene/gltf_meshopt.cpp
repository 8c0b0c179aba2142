// EXT_meshopt_compression: bufferViews decoded from memory by Debian's libmeshoptimizer.
#include <meshoptimizer.h>

#include "renderer/scene/gltf_internal.h"

namespace arealight::gltf_detail {

bool decode_meshopt(const std::uint8_t* data, std::size_t size, std::size_t count, std::size_t stride,
                    const std::string& mode, const std::string& filter, std::vector<std::uint8_t>& out,
                    std::string& error) {
  out.assign(count * stride, 0);
  if (count == 0) return true;
  int rc = -1;
  if (mode == "ATTRIBUTES") {
    if (stride % 4 != 0) {
      error = "ATTRIBUTES need a byteStride divisible by 4, not " + std::to_string(stride);
      return false;
    }
    rc = meshopt_decodeVertexBuffer(out.data(), count, stride, data, size);
  } else if (mode == "TRIANGLES" || mode == "INDICES") {
    if (stride != 2 && stride != 4) {
      error = mode + " need a byteStride of 2 or 4, not " + std::to_string(stride);
      return false;
    }
    if (mode == "TRIANGLES" && count % 3 != 0) {
      error = "TRIANGLES need a count divisible by 3, not " + std::to_string(count);
      return false;
    }
    rc = mode == "TRIANGLES" ? meshopt_decodeIndexBuffer(out.data(), count, stride, data, size)
                             : meshopt_decodeIndexSequence(out.data(), count, stride, data, size);
  } else {
    error = "unknown mode '" + mode + "'";
    return false;
  }
  if (rc != 0) {
    error = "the compressed data is malformed (meshoptimizer error " + std::to_string(rc) + ")";
    return false;
  }
  if (filter == "NONE") return true;
  if (mode != "ATTRIBUTES") {
    error = "filter " + filter + " applies to ATTRIBUTES only";
    return false;
  }
  if (filter == "OCTAHEDRAL" && (stride == 4 || stride == 8)) {
    meshopt_decodeFilterOct(out.data(), count, stride);
  } else if (filter == "QUATERNION" && stride == 8) {
    meshopt_decodeFilterQuat(out.data(), count, stride);
  } else if (filter == "EXPONENTIAL") {
    meshopt_decodeFilterExp(out.data(), count, stride);
  } else {
    error = "filter '" + filter + "' with byteStride " + std::to_string(stride) + " is not defined";
    return false;
  }
  return true;
}

}  // namespace arealight::gltf_detail
