// The URI sandbox: a glTF may name only data: URIs and files of the same upload, and tinygltf
// reaches files through these callbacks alone, so a hostile file can name no server path.
#include "renderer/scene/gltf_importer.h"

#include <algorithm>

namespace arealight::gltf_detail {

namespace {

void note_refused(Context& ctx, std::string path) {
  // tinygltf retries each miss as "./<uri>": report the URI once, as written.
  if (path.rfind("./", 0) == 0) path = path.substr(2);
  if (std::find(ctx.refused.begin(), ctx.refused.end(), path) == ctx.refused.end()) {
    ctx.refused.push_back(path);
  }
}

bool fs_file_exists(const std::string& path, void* user) {
  auto& ctx = *static_cast<Context*>(user);
  if (path.rfind("./", 0) == 0) return false;  // only the URI as written counts
  if (uri_is_relative_and_inside(path) && find_file(*ctx.files, path) != nullptr) return true;
  note_refused(ctx, path);
  return false;
}

std::string fs_expand(const std::string& path, void*) { return path; }

bool fs_read(std::vector<unsigned char>* out, std::string* err, const std::string& path,
             void* user) {
  auto& ctx = *static_cast<Context*>(user);
  const std::vector<std::uint8_t>* f =
      uri_is_relative_and_inside(path) ? find_file(*ctx.files, path) : nullptr;
  if (f == nullptr) {
    note_refused(ctx, path);
    if (err) *err += "not part of the upload";
    return false;
  }
  out->assign(f->begin(), f->end());
  return true;
}

bool fs_write(std::string* err, const std::string&, const std::vector<unsigned char>&, void*) {
  if (err) *err += "writing is not allowed";
  return false;
}

bool image_loader(tinygltf::Image* image, const int index, std::string* err, std::string*, int, int,
                  const unsigned char* bytes, int size, void* user) {
  // Images in bufferViews are decoded later, after their ranges are checked: tinygltf hands
  // over a pointer into the buffer without checking that the view fits.
  if (image->bufferView >= 0) return true;
  auto& ctx = *static_cast<Context*>(user);
  Image decoded;
  std::string error;
  if (size <= 0 || !decode_within_budget(ctx, bytes, std::size_t(size), decoded, error)) {
    if (err) *err += "image " + std::to_string(index) + ": " + (size <= 0 ? "empty" : error);
    return false;
  }
  ctx.decoded[index] = std::move(decoded);
  return true;
}

}  // namespace

std::string percent_decode(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  auto hex = [](char c) -> int {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
  };
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '%' && i + 2 < s.size() && hex(s[i + 1]) >= 0 && hex(s[i + 2]) >= 0) {
      out.push_back(char(hex(s[i + 1]) * 16 + hex(s[i + 2])));
      i += 2;
    } else {
      out.push_back(s[i]);
    }
  }
  return out;
}

bool is_data_uri(const std::string& uri) { return uri.rfind("data:", 0) == 0; }

// A URI may name only a file travelling with the document: relative, no scheme, no "..".
bool uri_is_relative_and_inside(const std::string& raw) {
  const std::string uri = percent_decode(raw);
  if (uri.empty()) return false;
  if (uri.find('\0') != std::string::npos || uri.find('\\') != std::string::npos) return false;
  if (uri[0] == '/') return false;
  const std::size_t colon = uri.find(':');
  if (colon != std::string::npos && colon < uri.find('/')) return false;  // a scheme
  std::size_t start = 0;
  while (start <= uri.size()) {
    std::size_t end = uri.find('/', start);
    if (end == std::string::npos) end = uri.size();
    if (uri.compare(start, end - start, "..") == 0 && end - start == 2) return false;
    start = end + 1;
  }
  return true;
}

// Looks a URI up in the upload, as written or percent-decoded (tinygltf decodes before asking).
const std::vector<std::uint8_t>* find_file(const FileMap& files, const std::string& uri) {
  auto it = files.find(uri);
  if (it != files.end()) return &it->second;
  const std::string decoded = percent_decode(uri);
  for (const auto& [key, bytes] : files) {
    if (key == decoded || percent_decode(key) == decoded) return &bytes;
  }
  return nullptr;
}

bool decode_within_budget(Context& ctx, const std::uint8_t* data, std::size_t size, Image& out,
                          std::string& error) {
  DecodeLimits limits;
  const std::size_t used_mb = ctx.texture_bytes >> 20;
  limits.max_megabytes = int(
      std::min<std::size_t>(std::size_t(limits.max_megabytes),
                            used_mb >= kMaxTextureMegabytes ? 0 : kMaxTextureMegabytes - used_mb));
  if (!decode_image(data, size, out, error, limits)) return false;
  ctx.texture_bytes += out.rgba8.size() + out.rgba32f.size() * sizeof(float);
  return true;
}

void route_file_access(tinygltf::TinyGLTF& loader, Context& ctx) {
  loader.SetFsCallbacks(
      tinygltf::FsCallbacks{&fs_file_exists, &fs_expand, &fs_read, &fs_write, &ctx});
  loader.SetImageLoader(&image_loader, &ctx);
}

}  // namespace arealight::gltf_detail
