#include "renderer/image/image.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <random>

namespace arealight {
namespace {

Image gradient_u8(int w, int h) {
  Image im = Image::make_u8(w, h);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      std::uint8_t* p = &im.rgba8[(std::size_t(y) * std::size_t(w) + std::size_t(x)) * 4];
      p[0] = std::uint8_t(x * 255 / (w - 1));
      p[1] = std::uint8_t(y * 255 / (h - 1));
      p[2] = std::uint8_t((x + y) * 7);
      p[3] = std::uint8_t((x * 13 + y * 29) % 256);  // alpha varies, zero included
    }
  }
  return im;
}

TEST(ImageCodec, PngRgba8RoundTripIsExactIncludingAlpha) {
  const Image src = gradient_u8(37, 23);
  std::vector<std::uint8_t> png;
  std::string err;
  ASSERT_TRUE(encode_image(src, ImageFormat::png, png, err)) << err;
  ASSERT_GT(png.size(), 8u);
  EXPECT_EQ(png[1], 'P');
  Image back;
  ASSERT_TRUE(decode_image(png.data(), png.size(), back, err)) << err;
  ASSERT_EQ(back.width, 37);
  ASSERT_EQ(back.height, 23);
  ASSERT_FALSE(back.is_float());
  EXPECT_EQ(back.rgba8, src.rgba8);
}

TEST(ImageCodec, JpegDecodesCloseAndDropsAlpha) {
  Image src = Image::make_u8(64, 48);
  for (std::size_t i = 0; i < src.pixel_count(); ++i) {
    src.rgba8[i * 4 + 0] = 200;
    src.rgba8[i * 4 + 1] = std::uint8_t(i % 64 * 2);
    src.rgba8[i * 4 + 2] = 40;
    src.rgba8[i * 4 + 3] = 10;
  }
  std::vector<std::uint8_t> jpg;
  std::string err;
  ASSERT_TRUE(encode_image(src, ImageFormat::jpeg, jpg, err, 95)) << err;
  ASSERT_GE(jpg.size(), 3u);
  EXPECT_EQ(jpg[0], 0xFF);
  EXPECT_EQ(jpg[1], 0xD8);
  Image back;
  ASSERT_TRUE(decode_image(jpg.data(), jpg.size(), back, err)) << err;
  ASSERT_EQ(back.width, 64);
  ASSERT_EQ(back.height, 48);
  EXPECT_GT(psnr_rgb(src, back, 1.0), 35.0);
  for (std::size_t i = 0; i < back.pixel_count(); ++i) ASSERT_EQ(back.rgba8[i * 4 + 3], 255);
}

TEST(ImageCodec, ExrFloatRoundTrip) {
  Image src = Image::make_f32(19, 11);
  for (std::size_t i = 0; i < src.rgba32f.size(); ++i) src.rgba32f[i] = float(i) * 0.37f - 3.0f;
  std::vector<std::uint8_t> exr;
  std::string err;
  ASSERT_TRUE(encode_image(src, ImageFormat::exr, exr, err)) << err;
  Image back;
  ASSERT_TRUE(decode_image(exr.data(), exr.size(), back, err)) << err;
  ASSERT_TRUE(back.is_float());
  ASSERT_EQ(back.width, 19);
  ASSERT_EQ(back.height, 11);
  ASSERT_EQ(back.rgba32f.size(), src.rgba32f.size());
  for (std::size_t i = 0; i < src.rgba32f.size(); ++i)
    ASSERT_FLOAT_EQ(back.rgba32f[i], src.rgba32f[i]);
}

TEST(ImageCodec, EightBitToExrIsScaledAndFloatToPngIsSrgbEncoded) {
  Image u8 = Image::make_u8(2, 1);
  u8.rgba8 = {255, 0, 51, 255, 0, 255, 0, 0};
  std::vector<std::uint8_t> bytes;
  std::string err;
  ASSERT_TRUE(encode_image(u8, ImageFormat::exr, bytes, err)) << err;
  Image back;
  ASSERT_TRUE(decode_image(bytes.data(), bytes.size(), back, err)) << err;
  ASSERT_TRUE(back.is_float());
  EXPECT_FLOAT_EQ(back.rgba32f[0], 1.0f);
  EXPECT_FLOAT_EQ(back.rgba32f[2], 0.2f);

  Image f = Image::make_f32(1, 1);
  f.rgba32f = {0.5f, 2.0f, -1.0f, 1.0f};
  ASSERT_TRUE(encode_image(f, ImageFormat::png, bytes, err)) << err;
  ASSERT_TRUE(decode_image(bytes.data(), bytes.size(), back, err)) << err;
  EXPECT_EQ(back.rgba8[0], std::uint8_t(std::lround(linear_to_srgb(0.5f) * 255.0f)));
  EXPECT_EQ(back.rgba8[1], 255);
  EXPECT_EQ(back.rgba8[2], 0);
}

// A lossless WebP (VP8L) of w x h texels of one colour, assembled here bit by bit: no transform,
// no colour cache, no meta prefix codes, and five "simple" prefix codes of one symbol each (green,
// red, blue, alpha, distance), so every pixel is that literal and costs no bits. Its stored colour
// is exactly (r, g, b, a), unassociated, as WebP defines it.
std::vector<std::uint8_t> one_colour_webp(int w, int h, std::uint8_t r, std::uint8_t g, std::uint8_t b,
                                          std::uint8_t a) {
  std::vector<std::uint8_t> bits;  // the VP8L payload
  std::uint64_t acc = 0;
  int used = 0;
  auto put = [&](std::uint32_t v, int n) {
    acc |= std::uint64_t(v) << used;
    used += n;
    while (used >= 8) {
      bits.push_back(std::uint8_t(acc & 0xff));
      acc >>= 8;
      used -= 8;
    }
  };
  put(0x2f, 8);                           // signature
  put(std::uint32_t(w - 1), 14);
  put(std::uint32_t(h - 1), 14);
  put(1, 1);                              // alpha is used
  put(0, 3);                              // version 0
  put(0, 1);                              // no transform
  put(0, 1);                              // no colour cache
  put(0, 1);                              // no meta prefix codes
  for (const std::uint8_t symbol : {g, r, b, a}) {
    put(1, 1), put(0, 1), put(1, 1), put(symbol, 8);  // simple, one symbol, 8-bit symbol
  }
  put(1, 1), put(0, 1), put(0, 1), put(0, 1);  // distance: simple, one symbol, 1-bit symbol 0
  if (used > 0) put(0, 8 - used);
  std::vector<std::uint8_t> out;
  auto u32 = [&](std::uint32_t v) {
    for (int k = 0; k < 4; ++k) out.push_back(std::uint8_t(v >> (8 * k)));
  };
  const std::uint32_t chunk = std::uint32_t(bits.size()), padded = (chunk + 1) & ~1u;
  out.insert(out.end(), {'R', 'I', 'F', 'F'});
  u32(4 + 8 + padded);
  out.insert(out.end(), {'W', 'E', 'B', 'P', 'V', 'P', '8', 'L'});
  u32(chunk);
  out.insert(out.end(), bits.begin(), bits.end());
  if (padded != chunk) out.push_back(0);
  return out;
}

TEST(ImageCodec, WebpColourUnderPartialAlphaIsUnpremultiplied) {
  // OpenImageIO 2.4's WebP reader returns colour multiplied by alpha; the decoder divides it out.
  struct Case {
    std::uint8_t r, g, b, a;
  };
  for (const Case c : {Case{200, 100, 50, 128}, Case{240, 30, 90, 64}, Case{10, 250, 128, 200}, Case{90, 60, 30, 255},
                       Case{77, 66, 55, 0}}) {
    SCOPED_TRACE(testing::Message() << int(c.r) << " " << int(c.g) << " " << int(c.b) << " alpha " << int(c.a));
    const std::vector<std::uint8_t> webp = one_colour_webp(4, 3, c.r, c.g, c.b, c.a);
    Image im;
    std::string err;
    ASSERT_TRUE(decode_image(webp.data(), webp.size(), im, err)) << err;
    ASSERT_EQ(im.width, 4);
    ASSERT_EQ(im.height, 3);
    for (std::size_t i = 0; i < 12; ++i) {
      EXPECT_EQ(im.rgba8[i * 4 + 3], c.a) << "alpha of texel " << i;
      if (c.a == 0) continue;  // no colour survives zero alpha
      // Premultiplying to 8 bits and dividing again loses up to 255 / (2 a) of a step.
      const int tolerance = 1 + 255 / (2 * c.a);
      const std::uint8_t want[3] = {c.r, c.g, c.b};
      for (std::size_t k = 0; k < 3; ++k) EXPECT_NEAR(im.rgba8[i * 4 + k], want[k], tolerance) << "texel " << i;
    }
  }
}

TEST(ImageCodec, GarbageFailsWithAnError) {
  std::mt19937 rng(7);
  std::vector<std::uint8_t> junk(512);
  for (auto& b : junk) b = std::uint8_t(rng());
  Image out;
  std::string err;
  EXPECT_FALSE(decode_image(junk.data(), junk.size(), out, err));
  EXPECT_FALSE(err.empty());
  EXPECT_FALSE(decode_image(nullptr, 0, out, err));

  // Right magic, broken body: each codec must still say no.
  std::vector<std::uint8_t> png;
  ASSERT_TRUE(encode_image(gradient_u8(16, 16), ImageFormat::png, png, err));
  for (std::size_t cut : {9u, 20u, 40u, 60u}) {
    err.clear();
    EXPECT_FALSE(decode_image(png.data(), cut, out, err)) << cut;
    EXPECT_FALSE(err.empty());
  }
  const std::uint8_t fake_jpeg[] = {0xFF, 0xD8, 0xFF, 0xE0, 0, 0x10, 'J', 'F', 'I', 'F', 0, 1};
  EXPECT_FALSE(decode_image(fake_jpeg, sizeof(fake_jpeg), out, err));
  const std::uint8_t fake_exr[] = {0x76, 0x2F, 0x31, 0x01, 2, 0, 0, 0, 'x', 0};
  EXPECT_FALSE(decode_image(fake_exr, sizeof(fake_exr), out, err));
}

TEST(ImageCodec, DecodeLimitsAreEnforced) {
  std::vector<std::uint8_t> png;
  std::string err;
  ASSERT_TRUE(encode_image(gradient_u8(64, 32), ImageFormat::png, png, err));
  DecodeLimits limits;
  limits.max_width = 32;
  Image out;
  EXPECT_FALSE(decode_image(png.data(), png.size(), out, err, limits));
  EXPECT_NE(err.find("64x32"), std::string::npos) << err;
}

TEST(ImageMetrics, PsnrOfIdenticalIsInfiniteOfDifferentFinite) {
  const Image a = gradient_u8(8, 8);
  Image b = a;
  EXPECT_EQ(mse_rgb(a, b), 0.0);
  EXPECT_TRUE(std::isinf(psnr_rgb(a, b, 1.0)));
  EXPECT_GT(psnr_rgb(a, b, 1.0), 0.0);
  b.rgba8[0] = std::uint8_t(b.rgba8[0] ^ 0x40);
  b.rgba8[3] = 7;  // alpha is ignored
  const double p = psnr_rgb(a, b, 1.0);
  EXPECT_TRUE(std::isfinite(p));
  EXPECT_GT(p, 20.0);
  const double d = 64.0 / 255.0;
  EXPECT_NEAR(mse_rgb(a, b), d * d / (64.0 * 3.0), 1e-12);

  Image f1 = Image::make_f32(2, 2), f2 = Image::make_f32(2, 2);
  f2.rgba32f[0] = 1.0f;
  EXPECT_NEAR(mse_rgb(f1, f2), 1.0 / 12.0, 1e-12);
  EXPECT_NEAR(psnr_rgb(f1, f2, 1.0), 10.0 * std::log10(12.0), 1e-9);
  // Sizes or kinds that differ cannot be compared.
  EXPECT_TRUE(std::isinf(mse_rgb(a, f1)));
}

TEST(ImageFormats, NamesMimeAndExtensions) {
  ImageFormat f;
  ASSERT_TRUE(parse_image_format("JPG", f));
  EXPECT_EQ(f, ImageFormat::jpeg);
  ASSERT_TRUE(parse_image_format("jpeg", f));
  EXPECT_EQ(f, ImageFormat::jpeg);
  ASSERT_TRUE(parse_image_format("png", f));
  EXPECT_EQ(f, ImageFormat::png);
  ASSERT_TRUE(parse_image_format("Exr", f));
  EXPECT_EQ(f, ImageFormat::exr);
  EXPECT_FALSE(parse_image_format("gif", f));
  ASSERT_TRUE(image_format_from_path("renders/a.b/out.PNG", f));
  EXPECT_EQ(f, ImageFormat::png);
  EXPECT_FALSE(image_format_from_path("renders/a.png/out", f));
  EXPECT_STREQ(mime_type(ImageFormat::png), "image/png");
  EXPECT_STREQ(mime_type(ImageFormat::jpeg), "image/jpeg");
  EXPECT_STREQ(mime_type(ImageFormat::exr), "image/x-exr");
}

TEST(ImageSrgb, TransferFunctionsInvertEachOther) {
  EXPECT_FLOAT_EQ(srgb_to_linear(0.0f), 0.0f);
  EXPECT_FLOAT_EQ(srgb_to_linear(1.0f), 1.0f);
  EXPECT_NEAR(srgb_to_linear(0.5f), 0.214041f, 1e-5f);
  for (float c = 0.0f; c <= 1.0f; c += 0.01f) {
    EXPECT_NEAR(linear_to_srgb(srgb_to_linear(c)), c, 1e-5f);
  }
}

TEST(ImageFiles, WriteThenReadBack) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("arealight_image_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "img.png").string();
  const Image src = gradient_u8(5, 4);
  std::string err;
  ASSERT_TRUE(write_image_file(path, src, err)) << err;
  std::vector<std::uint8_t> bytes;
  ASSERT_TRUE(read_file_bytes(path, bytes, err)) << err;
  Image back;
  ASSERT_TRUE(decode_image(bytes.data(), bytes.size(), back, err)) << err;
  EXPECT_EQ(back.rgba8, src.rgba8);
  EXPECT_FALSE(write_image_file((dir / "img.gif").string(), src, err));
  EXPECT_FALSE(read_file_bytes((dir / "missing.png").string(), bytes, err));
  EXPECT_NE(err.find("missing.png"), std::string::npos);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace arealight
