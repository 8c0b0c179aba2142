#include "renderer/image/image.h"

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <mutex>

namespace arealight {

namespace {

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// Global OIIO settings for untrusted input, applied once: only the reader the sniffed format
// names is tried, and absurd header sizes are refused before allocation.
void configure_oiio_once() {
  static std::once_flag once;
  std::call_once(once, [] {
    OIIO::attribute("try_all_readers", 0);
    OIIO::attribute("limits:imagesize_MB", 4096);
    OIIO::attribute("limits:channels", 64);
  });
}

// The format is sniffed from magic bytes: the data carries no file name to go by.
const char* sniff_extension(const std::uint8_t* d, std::size_t n) {
  if (n >= 8 && std::memcmp(d, "\x89PNG\r\n\x1a\n", 8) == 0) return "png";
  if (n >= 3 && d[0] == 0xFF && d[1] == 0xD8 && d[2] == 0xFF) return "jpg";
  if (n >= 4 && d[0] == 0x76 && d[1] == 0x2F && d[2] == 0x31 && d[3] == 0x01) return "exr";
  if (n >= 2 && d[0] == '#' && d[1] == '?') return "hdr";
  // glTF's EXT_texture_webp. OpenImageIO 2.4's WebP reader returns colour premultiplied by alpha
  // (decode_image divides it out).
  if (n >= 12 && std::memcmp(d, "RIFF", 4) == 0 && std::memcmp(d + 8, "WEBP", 4) == 0) return "webp";
  return nullptr;
}

std::uint8_t to_u8(float v) {
  if (!(v > 0.0f)) return 0;  // also maps NaN to 0
  if (v >= 1.0f) return 255;
  return static_cast<std::uint8_t>(std::lround(v * 255.0f));
}

}  // namespace

bool parse_image_format(const std::string& name, ImageFormat& out) {
  const std::string n = lower(name);
  if (n == "png") {
    out = ImageFormat::png;
  } else if (n == "jpeg" || n == "jpg") {
    out = ImageFormat::jpeg;
  } else if (n == "exr") {
    out = ImageFormat::exr;
  } else {
    return false;
  }
  return true;
}

bool image_format_from_path(const std::string& path, ImageFormat& out) {
  const std::size_t dot = path.find_last_of('.');
  const std::size_t slash = path.find_last_of("/\\");
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return false;
  return parse_image_format(path.substr(dot + 1), out);
}

const char* mime_type(ImageFormat f) {
  switch (f) {
    case ImageFormat::png:
      return "image/png";
    case ImageFormat::jpeg:
      return "image/jpeg";
    case ImageFormat::exr:
      return "image/x-exr";
  }
  return "application/octet-stream";
}

namespace {

// Grey, grey+alpha, RGB or RGBA pixels (`used` channels) as RGBA; absent alpha is `opaque`.
template <typename T>
void expand_to_rgba(const std::vector<T>& in, int used, std::size_t px, T opaque, std::vector<T>& out) {
  for (std::size_t i = 0; i < px; ++i) {
    T* o = &out[i * 4];
    const T* s = &in[i * std::size_t(used)];
    if (used >= 3) {
      o[0] = s[0], o[1] = s[1], o[2] = s[2];
      o[3] = used == 4 ? s[3] : opaque;
    } else {
      o[0] = o[1] = o[2] = s[0];
      o[3] = used == 2 ? s[1] : opaque;
    }
  }
}

}  // namespace

bool decode_image(const std::uint8_t* data, std::size_t size, Image& out, std::string& error,
                  const DecodeLimits& limits) {
  configure_oiio_once();
  out = Image{};
  if (data == nullptr || size == 0) {
    error = "image: no data";
    return false;
  }
  const char* ext = sniff_extension(data, size);
  if (ext == nullptr) {
    error = "image: unrecognised format (expected PNG, JPEG, WebP or EXR)";
    return false;
  }
  const bool is_float = std::strcmp(ext, "exr") == 0 || std::strcmp(ext, "hdr") == 0;

  OIIO::Filesystem::IOMemReader proxy(data, size);
  OIIO::ImageSpec config;
  // With a config given, open() ignores its proxy argument: the proxy must travel in the config.
  void* proxy_ptr = &proxy;
  config.attribute("oiio:ioproxy", OIIO::TypeDesc::PTR, &proxy_ptr);
  config.attribute("oiio:UnassociatedAlpha", 1);
  auto in = OIIO::ImageInput::open(std::string("memory.") + ext, &config, &proxy);
  if (!in) {
    error = std::string("image: cannot decode ") + ext + ": " + OIIO::geterror();
    return false;
  }
  const OIIO::ImageSpec& spec = in->spec();
  const int w = spec.width;
  const int h = spec.height;
  const int nch = spec.nchannels;
  if (w <= 0 || h <= 0 || nch <= 0) {
    error = "image: empty or invalid dimensions";
    return false;
  }
  if (w > limits.max_width || h > limits.max_height) {
    error = "image: " + std::to_string(w) + "x" + std::to_string(h) + " exceeds the limit of " +
            std::to_string(limits.max_width) + "x" + std::to_string(limits.max_height);
    return false;
  }
  const std::size_t px = std::size_t(w) * std::size_t(h);
  const std::size_t comp_bytes = is_float ? 4 : 1;
  const double mb = double(px) * double(std::max(nch, 4)) * double(comp_bytes) / (1024.0 * 1024.0);
  if (mb > double(limits.max_megabytes)) {
    error = "image: decoded size exceeds " + std::to_string(limits.max_megabytes) + " MB";
    return false;
  }
  const int used = std::min(nch, 4);
  if (is_float) {
    std::vector<float> tmp(px * std::size_t(used));
    if (!in->read_image(0, 0, 0, used, OIIO::TypeDesc::FLOAT, tmp.data())) {
      error = "image: read failed: " + in->geterror();
      return false;
    }
    out = Image::make_f32(w, h);
    expand_to_rgba(tmp, used, px, 1.0f, out.rgba32f);
  } else {
    std::vector<std::uint8_t> tmp(px * std::size_t(used));
    if (!in->read_image(0, 0, 0, used, OIIO::TypeDesc::UINT8, tmp.data())) {
      error = "image: read failed: " + in->geterror();
      return false;
    }
    if (used == 4 && std::strcmp(ext, "webp") == 0) {
      // OpenImageIO 2.4's WebP reader multiplies colour by alpha (in 8 bits, whatever
      // oiio:UnassociatedAlpha says); WebP stores it unassociated, as glTF means it: divide it out.
      for (std::size_t i = 0; i < px; ++i) {
        const unsigned a = tmp[i * 4 + 3];
        if (a == 0 || a == 255) continue;
        for (std::size_t k = 0; k < 3; ++k) {
          tmp[i * 4 + k] = std::uint8_t(std::min(255u, (unsigned(tmp[i * 4 + k]) * 255u + a / 2) / a));
        }
      }
    }
    out = Image::make_u8(w, h);
    expand_to_rgba(tmp, used, px, std::uint8_t(255), out.rgba8);
  }
  in->close();
  return true;
}

bool encode_image(const Image& image, ImageFormat format, std::vector<std::uint8_t>& out,
                  std::string& error, int jpeg_quality) {
  out.clear();
  if (image.empty()) {
    error = "encode: empty image";
    return false;
  }
  const std::size_t px = image.pixel_count();
  if ((image.is_float() && image.rgba32f.size() != px * 4) ||
      (!image.is_float() && image.rgba8.size() != px * 4)) {
    error = "encode: pixel data does not match the image size";
    return false;
  }

  // Convert to what the format stores: 8-bit sRGB for PNG/JPEG, linear float for EXR.
  std::vector<std::uint8_t> u8;
  std::vector<float> f32;
  const void* pixels = nullptr;
  OIIO::TypeDesc type = OIIO::TypeDesc::UINT8;
  if (format == ImageFormat::exr) {
    type = OIIO::TypeDesc::FLOAT;
    if (image.is_float()) {
      pixels = image.rgba32f.data();
    } else {
      f32.resize(px * 4);
      for (std::size_t i = 0; i < px * 4; ++i) f32[i] = float(image.rgba8[i]) / 255.0f;
      pixels = f32.data();
    }
  } else if (image.is_float()) {
    u8.resize(px * 4);
    for (std::size_t i = 0; i < px; ++i) {
      for (int c = 0; c < 3; ++c) u8[i * 4 + c] = to_u8(linear_to_srgb(image.rgba32f[i * 4 + c]));
      u8[i * 4 + 3] = to_u8(image.rgba32f[i * 4 + 3]);
    }
    pixels = u8.data();
  } else {
    pixels = image.rgba8.data();
  }

  const char* name = format == ImageFormat::png    ? "out.png"
                     : format == ImageFormat::jpeg ? "out.jpg"
                                                   : "out.exr";
  const int channels = format == ImageFormat::jpeg ? 3 : 4;
  OIIO::ImageSpec spec(image.width, image.height, channels, type);
  if (format == ImageFormat::png) spec.attribute("oiio:UnassociatedAlpha", 1);
  if (format == ImageFormat::jpeg)
    spec.attribute("CompressionQuality", std::clamp(jpeg_quality, 1, 100));
  if (format == ImageFormat::exr) spec.attribute("compression", "zip");

  OIIO::Filesystem::IOVecOutput proxy(out);
  auto writer = OIIO::ImageOutput::create(name);
  if (!writer) {
    error = std::string("encode: no writer for ") + name + ": " + OIIO::geterror();
    return false;
  }
  if (!writer->set_ioproxy(&proxy) || !writer->open(name, spec)) {
    error = std::string("encode: cannot open writer: ") + writer->geterror();
    return false;
  }
  // A 4-channel pixel stride lets JPEG take RGB from the RGBA buffer without a copy.
  const OIIO::stride_t xstride = OIIO::stride_t(4 * type.size());
  if (!writer->write_image(type, pixels, xstride)) {
    error = std::string("encode: write failed: ") + writer->geterror();
    writer->close();
    return false;
  }
  if (!writer->close()) {
    error = std::string("encode: close failed: ") + writer->geterror();
    return false;
  }
  return true;
}

bool write_image_file(const std::string& path, const Image& image, std::string& error) {
  ImageFormat format;
  if (!image_format_from_path(path, format)) {
    error = "write " + path + ": unknown image extension (png, jpg, jpeg, exr)";
    return false;
  }
  std::vector<std::uint8_t> bytes;
  if (!encode_image(image, format, bytes, error)) return false;
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) {
    error = "write " + path + ": cannot open for writing";
    return false;
  }
  f.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
  if (!f) {
    error = "write " + path + ": write failed";
    return false;
  }
  return true;
}

bool read_file_bytes(const std::string& path, std::vector<std::uint8_t>& out, std::string& error) {
  out.clear();
  std::ifstream f(path, std::ios::binary);
  if (!f) {
    error = "read " + path + ": cannot open";
    return false;
  }
  f.seekg(0, std::ios::end);
  const std::streamoff n = f.tellg();
  if (n < 0) {
    error = "read " + path + ": not a regular file";
    return false;
  }
  f.seekg(0, std::ios::beg);
  out.resize(std::size_t(n));
  if (n > 0 && !f.read(reinterpret_cast<char*>(out.data()), n)) {
    error = "read " + path + ": read failed";
    out.clear();
    return false;
  }
  return true;
}

float srgb_to_linear(float c) {
  if (c <= 0.04045f) return c / 12.92f;
  return std::pow((c + 0.055f) / 1.055f, 2.4f);
}

float linear_to_srgb(float c) {
  if (c <= 0.0031308f) return c * 12.92f;
  return 1.055f * std::pow(c, 1.0f / 2.4f) - 0.055f;
}

double mse_rgb(const Image& a, const Image& b) {
  if (a.width != b.width || a.height != b.height || a.is_float() != b.is_float() || a.empty()) {
    return std::numeric_limits<double>::infinity();
  }
  const std::size_t px = a.pixel_count();
  double sum = 0.0;
  if (a.is_float()) {
    if (a.rgba32f.size() < px * 4 || b.rgba32f.size() < px * 4) {
      return std::numeric_limits<double>::infinity();
    }
    for (std::size_t i = 0; i < px; ++i) {
      for (int c = 0; c < 3; ++c) {
        const double d = double(a.rgba32f[i * 4 + c]) - double(b.rgba32f[i * 4 + c]);
        sum += d * d;
      }
    }
  } else {
    if (a.rgba8.size() < px * 4 || b.rgba8.size() < px * 4) {
      return std::numeric_limits<double>::infinity();
    }
    // 8-bit values count as [0, 1] so that a peak of 1 suits both kinds.
    for (std::size_t i = 0; i < px; ++i) {
      for (int c = 0; c < 3; ++c) {
        const double d = (double(a.rgba8[i * 4 + c]) - double(b.rgba8[i * 4 + c])) / 255.0;
        sum += d * d;
      }
    }
  }
  return sum / double(px * 3);
}

double psnr_rgb(const Image& a, const Image& b, double peak) {
  const double mse = mse_rgb(a, b);
  if (std::isinf(mse)) return -std::numeric_limits<double>::infinity();
  if (mse <= 0.0) return std::numeric_limits<double>::infinity();
  return 10.0 * std::log10(peak * peak / mse);
}

double max_rgb(const Image& im) {
  double m = 0.0;
  const std::size_t n = im.pixel_count() * 4;
  for (std::size_t i = 0; i < n; ++i) {
    if (i % 4 == 3) continue;
    m = std::max(m, im.is_float() ? double(im.rgba32f[i]) : double(im.rgba8[i]) / 255.0);
  }
  return m;
}

float srgb8_to_linear(std::uint8_t v) {
  static const std::array<float, 256> table = [] {
    std::array<float, 256> t{};
    for (int i = 0; i < 256; ++i) t[std::size_t(i)] = srgb_to_linear(float(i) / 255.0f);
    return t;
  }();
  return table[v];
}

std::vector<float> linear_rgba(const Image& im, bool srgb) {
  if (im.is_float()) return im.rgba32f;
  std::vector<float> out(im.rgba8.size());
  for (std::size_t i = 0; i < im.rgba8.size(); ++i) {
    out[i] = (srgb && i % 4 != 3) ? srgb8_to_linear(im.rgba8[i]) : float(im.rgba8[i]) / 255.0f;
  }
  return out;
}

}  // namespace arealight
