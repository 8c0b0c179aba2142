// In-memory images: the one pixel container shared by scenes, the pipeline and the encoders.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace arealight {

// Always four channels, rows top to bottom. Either 8-bit (sRGB-encoded colour or linear data, as
// the owner says) or 32-bit float linear: exactly one of the two vectors is filled.
struct Image {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgba8;
  std::vector<float> rgba32f;

  bool empty() const { return width <= 0 || height <= 0; }
  bool is_float() const { return !rgba32f.empty(); }
  std::size_t pixel_count() const { return std::size_t(width) * std::size_t(height); }

  static Image make_u8(int w, int h) {
    Image im{w, h};
    im.rgba8.assign(im.pixel_count() * 4, 0);
    return im;
  }
  static Image make_f32(int w, int h) {
    Image im{w, h};
    im.rgba32f.assign(im.pixel_count() * 4, 0.0f);
    return im;
  }
};

enum class ImageFormat { png, jpeg, exr };

// "png", "jpeg"/"jpg", "exr" (case-insensitive); false if unknown.
bool parse_image_format(const std::string& name, ImageFormat& out);
// From a file name's extension.
bool image_format_from_path(const std::string& path, ImageFormat& out);
const char* mime_type(ImageFormat f);

struct DecodeLimits {
  int max_width = 16384;
  int max_height = 16384;
  int max_megabytes = 1024;  // decoded size
};

// Decodes PNG, JPEG or EXR held in memory (OpenImageIO with an in-memory proxy; never a file).
// 8-bit formats give rgba8 (alpha 255 where absent); EXR/HDR give rgba32f. Returns false and sets
// `error` (naming what was wrong) on failure.
bool decode_image(const std::uint8_t* data, std::size_t size, Image& out, std::string& error,
                  const DecodeLimits& limits = {});

// Encodes to memory. PNG/JPEG take rgba8 (a float image is clamped and sRGB-encoded first); EXR
// takes rgba32f (an 8-bit image is written as its values / 255). JPEG drops alpha.
bool encode_image(const Image& image, ImageFormat format, std::vector<std::uint8_t>& out,
                  std::string& error, int jpeg_quality = 90);

// Helpers for files (the command-line tools; the daemon reads uploads from memory and writes only
// its --store, server/daemon/disk_store.*).
bool write_image_file(const std::string& path, const Image& image, std::string& error);
bool read_file_bytes(const std::string& path, std::vector<std::uint8_t>& out, std::string& error);

// sRGB transfer functions on one channel.
float srgb_to_linear(float c);
float linear_to_srgb(float c);
// An 8-bit sRGB value decoded to linear, by table (whole textures are decoded per frame).
float srgb8_to_linear(std::uint8_t v);

// Error metrics on RGB (alpha ignored). Both images must have the same size and kind.
double mse_rgb(const Image& a, const Image& b);
// PSNR in dB with the given peak (1 for [0,1] data; for HDR, pass the reference's max).
double psnr_rgb(const Image& a, const Image& b, double peak);
// The largest RGB value (alpha ignored; 8-bit images in [0, 1]): the peak for HDR PSNR.
double max_rgb(const Image& im);

// The image as linear RGBA floats: float images as they are, 8-bit values / 255 with the RGB
// channels sRGB-decoded when `srgb`.
std::vector<float> linear_rgba(const Image& im, bool srgb);

}  // namespace arealight
