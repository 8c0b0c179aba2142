// The CPU backend's optimized kernels against the straightforward code they replaced: the gather's
// SIMD loop over the VPLs against the per-VPL loop (vpl_irradiance, specular_brdf); compose's
// 8-bit sRGB encoding by table against pow.
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <random>

#include "gl/pixel_packets.h"
#include "renderer/cpu/kernels.h"
#include "renderer/image/image.h"
#include "renderer/technique/light_sampling.h"
#include "renderer/reference/brdf.h"
#include "renderer/reference/raycast.h"
#include "renderer/scene/build.h"
#include "renderer/scene/demo.h"
#include "renderer/scene/gltf.h"

namespace arealight {
namespace {

float max_component(glm::vec3 v) { return std::max(v.x, std::max(v.y, v.z)); }

// The demo's area lights plus a point, a spot and a directional light, so both of the kernel's
// paths (the lanes and the punctual VPLs) run.
Scene demo_with_punctual_lights() {
  Scene s = make_demo_scene();
  PunctualLight point;
  point.position = s.bounds.center() + glm::vec3(0.0f, 0.3f, 0.0f) * s.bounds.extent();
  point.intensity = 5.0f;
  PunctualLight spot = point;
  spot.type = PunctualLight::Type::spot;
  spot.direction = {0.0f, -1.0f, 0.0f};
  spot.range = glm::length(s.bounds.extent());
  PunctualLight sun;
  sun.type = PunctualLight::Type::directional;
  sun.direction = glm::normalize(glm::vec3(0.3f, -1.0f, 0.2f));
  sun.intensity = 2.0f;
  s.punctual_lights = {point, spot, sun};
  return s;
}

TEST(CpuKernels, SimdGatherMatchesThePerVplLoop) {
  const Scene s = demo_with_punctual_lights();
  LightSampling sampling = place_vpls(s, 256, 32);
  fill_vpl_radiance_cpu(s, sampling);
  const std::vector<VplRecord>& vpls = sampling.vpls;
  ASSERT_GT(vpls.size(), 256u);  // the area VPLs and the three punctual ones
  VplArrays arrays;
  arrays.build(vpls);
  EXPECT_EQ(arrays.punctual.size(), 3u);
  EXPECT_EQ(arrays.count % VplArrays::kLanes, 0);

  std::mt19937 rng(13);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  auto unit = [&] {
    glm::vec3 d;
    do d = glm::vec3(u(rng), u(rng), u(rng)) * 2.0f - 1.0f;
    while (glm::dot(d, d) > 1.0f || glm::dot(d, d) < 1e-4f);
    return glm::normalize(d);
  };
  std::vector<float> visible(vpls.size()), scratch;
  int lit = 0;
  double worst = 0.0;
  for (int i = 0; i < 2000; ++i) {
    Receiver r;
    r.x = s.bounds.min + glm::vec3(u(rng), u(rng), u(rng)) * s.bounds.extent();
    r.n = unit();
    r.v = unit();
    r.roughness = u(rng);
    r.f0 = reference::specular_f0(glm::vec3(u(rng), u(rng), u(rng)), u(rng) < 0.3f ? 1.0f : 0.0f,
                                  0.04f);
    // Every other receiver sees every VPL; the rest a random half of them.
    const bool all = i % 2 == 0;
    for (float& v : visible) v = u(rng) < 0.5f ? 1.0f : 0.0f;
    const GatherSum fast = gather_texel(arrays, vpls, r, all ? nullptr : visible.data(), scratch);
    const GatherSum slow = gather_texel_scalar(vpls, r, all ? nullptr : visible.data());
    if (slow.unshadowed > 0.0f) ++lit;
    // Relative to the receiver's unshadowed irradiance: the sums differ only by rounding order.
    const float scale = std::max({slow.unshadowed, max_component(slow.irradiance), 1e-6f});
    const float spec_scale = std::max(max_component(slow.specular), scale);
    const double err =
        std::max({double(max_component(glm::abs(fast.irradiance - slow.irradiance)) / scale),
                  double(max_component(glm::abs(fast.specular - slow.specular)) / spec_scale),
                  double(std::abs(fast.unshadowed - slow.unshadowed) / scale)});
    worst = std::max(worst, err);
    ASSERT_LT(err, 1e-5) << "receiver " << i << " roughness " << r.roughness << " irr "
                         << fast.irradiance.x << " " << slow.irradiance.x << " spec "
                         << fast.specular.x << " " << slow.specular.x << " unsh " << fast.unshadowed
                         << " " << slow.unshadowed;
  }
  EXPECT_GT(lit, 500);  // most receivers face some light
  RecordProperty("worst_relative_error", std::to_string(worst));
}

TEST(CpuKernels, BlockedVplsAddNothingButStillCountAsUnshadowed) {
  const Scene s = make_demo_scene();
  LightSampling sampling = place_vpls(s, 256, 32);
  fill_vpl_radiance_cpu(s, sampling);
  VplArrays arrays;
  arrays.build(sampling.vpls);
  Receiver r;
  r.x = s.bounds.center();
  r.x.y = s.bounds.min.y + 0.01f * s.bounds.extent().y;  // just above the floor, facing up
  r.n = {0.0f, 1.0f, 0.0f};
  r.v = glm::normalize(glm::vec3(0.0f, 1.0f, 1.0f));
  r.roughness = 0.5f;
  r.f0 = glm::vec3(0.04f);
  std::vector<float> none(sampling.vpls.size(), 0.0f), scratch;
  const GatherSum open = gather_texel(arrays, sampling.vpls, r, nullptr, scratch);
  const GatherSum blocked = gather_texel(arrays, sampling.vpls, r, none.data(), scratch);
  ASSERT_GT(open.unshadowed, 0.0f);
  EXPECT_GT(max_component(open.irradiance), 0.0f);
  EXPECT_EQ(blocked.irradiance, glm::vec3(0.0f));
  EXPECT_EQ(blocked.specular, glm::vec3(0.0f));
  EXPECT_FLOAT_EQ(blocked.unshadowed, open.unshadowed);
}

// Every pixel of a frame whose row length is not a multiple of the packet: packets of eight
// against one ray per pixel, on the Cornell box (background around it, and from its camera), the
// textured demo, and the demo with single-sided walls from outside (back faces in front).
TEST(CpuKernels, RayPacketsFindTheSurfacesOfSingleRays) {
  Scene box;
  const GltfResult r = load_gltf_file(
      std::string(AREALIGHT_SHARED_SCENES) + "/cornell-box-original/CornellBox-Original.glb", box);
  ASSERT_TRUE(r.ok) << r.error;
  const Scene demo = make_demo_scene();
  // The demo room with single-sided walls seen from outside: its rays step through back faces.
  Scene one_sided = demo;
  for (Material& m : one_sided.materials) m.double_sided = false;
  Camera outside = frame_bounds(demo.bounds);
  outside.target = demo.bounds.center();
  outside.eye = outside.target + 1.5f * glm::length(demo.bounds.extent()) *
                                     glm::normalize(glm::vec3(0.3f, 0.4f, 1.0f));
  // The validation's camera on the box: at a square size its symmetry puts pixel centres exactly on
  // the line where the floor meets a wall, where packet and single ray may break the tie apart.
  Camera centred;
  centred.eye = {0.0f, 1.0f, 3.4f};
  centred.target = {0.0f, 1.0f, 0.0f};
  centred.yfov_deg = 40.0f;
  struct View {
    const Scene* scene;
    Camera camera;
    int w, h;
  };
  const View views[] = {
      {&box, frame_bounds(box.bounds), 61, 47},
      {&box, box.cameras.empty() ? frame_bounds(box.bounds) : box.cameras[0], 61, 47},
      {&box, centred, 64, 64},
      {&box, centred, 256, 256},
      {&one_sided, outside, 61, 47},
      {&demo, demo.cameras.empty() ? frame_bounds(demo.bounds) : demo.cameras[0], 61, 47}};
  int misses = 0, stepped = 0;
  for (const View& view : views) {
    const Scene& s = *view.scene;
    RayScene rs(s);
    const int w = view.w, h = view.h;
    const PixelRays rays(camera_matrices(view.camera, s.bounds, float(w) / float(h)), w, h);
    for (const testing::PixelPacket& p : testing::pixel_packets(w, h)) {
      SurfacePoint got[8];
      bool hit[8];
      rs.primary8(s, rays, p.px, p.py, p.n, got, hit);
      for (int i = 0; i < p.n; ++i) {
        SurfacePoint want;
        const bool want_hit = rs.primary(s, rays, p.px[i], p.py[i], want);
        ASSERT_EQ(hit[i], want_hit) << "pixel " << p.x0 + i << ", " << p.y;
        misses += !want_hit;
        if (!want_hit) continue;
        glm::vec3 org, dir;
        rays.ray(p.px[i], p.py[i], org, dir);
        stepped += rs.occluded(org, dir, glm::length(want.position - org) * 0.999f);
        const float scale = glm::length(s.bounds.extent());
        EXPECT_LT(glm::length(got[i].position - want.position), 1e-5f * scale);
        EXPECT_LT(glm::length(got[i].normal - want.normal), 1e-4f);
        EXPECT_LT(glm::length(got[i].base_color - want.base_color), 1e-4f);
        EXPECT_LT(glm::length(got[i].emission - want.emission),
                  1e-4f * (1.0f + glm::length(want.emission)));
        EXPECT_EQ(got[i].metallic, want.metallic);
        EXPECT_NEAR(got[i].roughness, want.roughness, 1e-5f);
      }
    }
  }
  EXPECT_GT(misses, 100) << "some rays leave the scene";
  EXPECT_GT(stepped, 100) << "some rays pass a back face before the surface they find";
}

TEST(CpuKernels, Srgb8EncoderIsTheDirectEncoding) {
  const Srgb8Encoder& enc = srgb8_encoder();
  auto direct = [](float c) {
    return std::uint8_t(std::lround(std::clamp(linear_to_srgb(c), 0.0f, 1.0f) * 255.0f));
  };
  // Every float from 0 to 1 around each code's step, a million random values, and out of range.
  int steps = 0;
  std::uint8_t last = 0;
  for (std::uint32_t bits = 0; bits <= std::bit_cast<std::uint32_t>(1.0f); bits += 997) {
    const float c = std::bit_cast<float>(bits);
    const std::uint8_t want = direct(c);
    ASSERT_EQ(enc(c), want) << "c = " << c;
    if (want != last) {
      ++steps;
      // Near the step: the floats just below and above it.
      for (std::uint32_t b = bits > 2000 ? bits - 2000 : 0; b <= bits; ++b)
        ASSERT_EQ(enc(std::bit_cast<float>(b)), direct(std::bit_cast<float>(b))) << "bits " << b;
      last = want;
    }
  }
  EXPECT_EQ(steps, 255);
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (int i = 0; i < 1000000; ++i) {
    const float c = u(rng);
    ASSERT_EQ(enc(c), direct(c)) << "c = " << c;
  }
  for (float c : {-1.0f, -0.0f, 0.0f, 1.0f, 1.5f, 1e30f, std::numeric_limits<float>::infinity()})
    EXPECT_EQ(enc(c), direct(c)) << "c = " << c;
  // The table and the search it replaced agree: every 31st float in [0, 1], and every float
  // within 4096 of each step and of each bucket's edges (a bucket is 2^15 floats).
  std::uint32_t differ = 0, tried = 0;
  auto check = [&](std::uint32_t bits) {
    const float c = std::bit_cast<float>(bits);
    differ += enc(c) != enc.by_search(c);
    ++tried;
  };
  const std::uint32_t one = std::bit_cast<std::uint32_t>(1.0f);
  for (std::uint32_t bits = 0; bits <= one; bits += 31) check(bits);
  for (std::uint32_t edge = 0; edge <= one; edge += 1u << 15)
    for (std::uint32_t b = edge > 4096 ? edge - 4096 : 0; b < std::min(edge + 4096, one); ++b)
      check(b);
  std::uint8_t code = 0;
  for (std::uint32_t bits = 0; bits <= one; bits += 997) {
    const std::uint8_t k = enc.by_search(std::bit_cast<float>(bits));
    if (k != code)
      for (std::uint32_t b = bits - 4096; b < bits + 4096; ++b) check(b);
    code = k;
  }
  EXPECT_EQ(differ, 0u) << "of " << tried;
  EXPECT_EQ(enc(std::numeric_limits<float>::quiet_NaN()), 0);
}

}  // namespace
}  // namespace arealight
