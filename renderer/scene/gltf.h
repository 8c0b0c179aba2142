// glTF 2.0 import. load_gltf reads from memory and never touches the file system: the files a
// document names come in a FileMap. load_gltf_file reads a file from disk and the files beside it.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "renderer/scene/scene.h"

namespace arealight {

// Files that travel with a .gltf (its .bin buffers and images), keyed by the URI the .gltf uses
// (e.g. "scene.bin", "textures/wall.png"). A URI that is neither `data:` nor one of these keys is
// refused with an error naming it.
using FileMap = std::map<std::string, std::vector<std::uint8_t>>;

struct GltfResult {
  bool ok = false;
  std::string error;                            // what was wrong, and where
  std::vector<std::string> warnings;            // includes one line per ignored extension
  std::vector<std::string> ignored_extensions;  // used by the file, not read by this importer
};

// `data` is a .glb (starts with "glTF") or a .gltf JSON document. `name` labels errors.
GltfResult load_gltf(const std::uint8_t* data, std::size_t size, const FileMap& files,
                     const std::string& name, Scene& out);

// Reads a .glb/.gltf from disk and the files beside it that it names (the command-line tools);
// URIs escaping the file's folder are refused the same way.
GltfResult load_gltf_file(const std::string& path, Scene& out);

}  // namespace arealight
