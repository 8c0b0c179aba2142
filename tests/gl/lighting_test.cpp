// The first lit frame: irradiance against the closed form, VPL power, textured light colour.
#include <gtest/gtest.h>

#include <cmath>
#include <glm/gtc/matrix_transform.hpp>

#include "gl/gl_fixture.h"
#include "renderer/gl/gpu_scene.h"
#include "renderer/gl/program.h"
#include "renderer/passes/gbuffer.h"
#include "renderer/technique/light_sampling.h"
#include "renderer/passes/light_samples_pass.h"
#include "renderer/scene/demo.h"

namespace arealight {
namespace {

using testing::GlTest;
using testing::look_at;
using testing::mean_rgb;
using testing::pixel;

// Irradiance at x (normal n) from a uniform Lambertian polygon of radiance L: the closed form
// E = L/2 * sum_k angle(v_k, v_k+1) * n . normalize(v_k x v_k+1)  (Lambert, 1760).
double polygon_irradiance(const std::vector<glm::dvec3>& poly, glm::dvec3 x, glm::dvec3 n, double L) {
  double sum = 0.0;
  for (std::size_t k = 0; k < poly.size(); ++k) {
    const glm::dvec3 a = glm::normalize(poly[k] - x), b = glm::normalize(poly[(k + 1) % poly.size()] - x);
    const double angle = std::acos(std::clamp(glm::dot(a, b), -1.0, 1.0));
    sum += angle * glm::dot(n, glm::normalize(glm::cross(a, b)));
  }
  return 0.5 * L * std::abs(sum);
}

class LightingTest : public GlTest {};

TEST_F(LightingTest, IrradianceFromAUniformRectangleMatchesTheClosedFormWithin2Percent) {
  Scene s;
  const int white = add_material(s, "white", {1.0f, 1.0f, 1.0f}, 1.0f);
  add_quad(s, "floor", white, {-3, 0, 3}, {3, 0, 3}, {3, 0, -3}, {-3, 0, -3});
  const glm::vec3 centre(0.2f, 1.0f, -0.1f);
  const glm::vec2 size(1.2f, 0.8f);
  s.add_rect_light("panel", centre, {0, -1, 0}, {0, 0, -1}, size, glm::vec3(1.0f), 1.0f);
  ASSERT_EQ(s.lights.size(), 1u);

  const Camera cam = look_at({0.0f, 4.0f, 0.0f}, {0.0f, 0.0f, 0.0f}, 60.0f, {0.0f, 0.0f, -1.0f});
  RenderSettings rs = testing::small_settings(96, 1024);
  rs.view = View::irradiance;
  rs.mode = RenderMode::full;
  rs.visibility = Visibility::none;
  const Frame f = pipeline().render(s, cam, rs);
  ASSERT_EQ(f.stats.vpl_count, 1024);
  ASSERT_EQ(f.radiance.width, 96);

  // Corners of the light as world points (its orientation: normal -Y, up -Z).
  const glm::dvec3 c(centre), right(1, 0, 0), up(0, 0, -1);
  const double hw = size.x / 2.0, hh = size.y / 2.0;
  const std::vector<glm::dvec3> poly = {c - right * hw - up * hh, c + right * hw - up * hh,
                                        c + right * hw + up * hh, c - right * hw + up * hh};
  const CameraMatrices m = camera_matrices(cam, s.bounds, 1.0f);
  const glm::mat4 inv = glm::inverse(m.view_proj);
  int checked = 0;
  for (int py = 8; py < 96; py += 20) {
    for (int px = 8; px < 96; px += 20) {
      const glm::vec2 ndc((px + 0.5f) / 96.0f * 2.0f - 1.0f, 1.0f - (py + 0.5f) / 96.0f * 2.0f);
      glm::vec4 a = inv * glm::vec4(ndc, -1.0f, 1.0f), b = inv * glm::vec4(ndc, 1.0f, 1.0f);
      const glm::vec3 p0 = glm::vec3(a) / a.w, p1 = glm::vec3(b) / b.w;
      const glm::vec3 x = p0 + (-p0.y / (p1.y - p0.y)) * (p1 - p0);
      const double expected = polygon_irradiance(poly, glm::dvec3(x), {0, 1, 0}, 1.0);
      const double got = pixel(f.radiance, px, py).r;
      EXPECT_NEAR(got, expected, 0.02 * expected) << "at " << x.x << "," << x.z;
      ++checked;
    }
  }
  EXPECT_EQ(checked, 25);
}

TEST_F(LightingTest, VplPowerEqualsTextureMeanTimesAreaTimesStrength) {
  const Scene s = make_demo_scene();
  ASSERT_EQ(s.lights.size(), 1u);
  const Texture& tex = s.textures[0];
  glm::dvec3 mean(0.0);
  for (std::size_t i = 0; i < tex.image.pixel_count(); ++i) {
    for (int k = 0; k < 3; ++k) mean[k] += srgb_to_linear(tex.image.rgba8[i * 4 + std::size_t(k)] / 255.0f);
  }
  mean /= double(tex.image.pixel_count());
  const Material& mat = s.materials[std::size_t(s.primitives[std::size_t(s.lights[0].primitive)].material)];
  const glm::dvec3 expected = mean * double(s.lights[0].area) * double(mat.emissive_strength) *
                              glm::dvec3(mat.emissive_factor);

  const LightSampling sampling = place_vpls(s, 256);
  ASSERT_EQ(sampling.vpls.size(), 256u);
  ASSERT_EQ(sampling.ranges.size(), 1u);
  EXPECT_EQ(sampling.ranges[0].grid_x * sampling.ranges[0].grid_y, 256);
  // A 16x16 grid over a 256x256 texture reads the 16x16 mip (level 4).
  EXPECT_FLOAT_EQ(sampling.vpls[0].normal_lod.w, 4.0f);

  GpuScene gpu(s);
  gl::ProgramCache programs;
  LightSamplesPass pass;
  pass.run(programs, {s, gpu, sampling});
  const std::vector<VplRecord> vpls = read_vpls(pass, sampling.vpls.size());
  glm::dvec3 power(0.0), area(0.0);
  for (const VplRecord& v : vpls) {
    power += glm::dvec3(glm::vec3(v.radiance)) * double(v.position_area.w);
    area.x += v.position_area.w;
  }
  EXPECT_NEAR(area.x, s.lights[0].area, 1e-4 * s.lights[0].area);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(power[k], expected[k], 0.01 * expected[k]) << "channel " << k;
  // The VPLs differ: they carry their patches' colours, not the mean.
  float min_r = 1e9f, max_r = 0.0f;
  for (const VplRecord& v : vpls) {
    min_r = std::min(min_r, v.radiance.r);
    max_r = std::max(max_r, v.radiance.r);
  }
  EXPECT_LT(min_r, 0.1f * max_r);

  // The CPU fill (used by the reference) agrees with the GPU's mip lookup.
  LightSampling cpu = sampling;
  fill_vpl_radiance_cpu(s, cpu);
  for (std::size_t i = 0; i < vpls.size(); i += 17) {
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(cpu.vpls[i].radiance[k], vpls[i].radiance[k], 2e-3f + 2e-3f * vpls[i].radiance[k]);
  }
}

TEST_F(LightingTest, VplsFollowLightPower) {
  Scene s;
  const int white = add_material(s, "white", {1.0f, 1.0f, 1.0f}, 1.0f);
  add_quad(s, "floor", white, {-3, 0, 3}, {3, 0, 3}, {3, 0, -3}, {-3, 0, -3});
  s.add_rect_light("bright", {-1, 1, 0}, {0, -1, 0}, {0, 0, -1}, {1, 1}, glm::vec3(1.0f), 3.0f);
  s.add_rect_light("dim", {1, 1, 0}, {0, -1, 0}, {0, 0, -1}, {1, 1}, glm::vec3(1.0f), 1.0f);
  const LightSampling sampling = place_vpls(s, 256);
  ASSERT_EQ(sampling.ranges.size(), 2u);
  EXPECT_NEAR(double(sampling.ranges[0].count) / double(sampling.ranges[1].count), 3.0, 0.35);
}

// A ceiling light whose texture is red on one half and white on the other: the wall under the
// red half comes out redder than the wall under the white half.
TEST_F(LightingTest, HalfRedLightTextureMakesTheNearerWallRedder) {
  Scene s;
  const int white = add_material(s, "white", {0.8f, 0.8f, 0.8f}, 1.0f);
  add_quad(s, "floor", white, {-1, 0, 1}, {1, 0, 1}, {1, 0, -1}, {-1, 0, -1});
  add_quad(s, "back", white, {-1, 0, -1}, {1, 0, -1}, {1, 2, -1}, {-1, 2, -1});
  add_quad(s, "left", white, {-1, 0, 1}, {-1, 0, -1}, {-1, 2, -1}, {-1, 2, 1});
  add_quad(s, "right", white, {1, 0, -1}, {1, 0, 1}, {1, 2, 1}, {1, 2, -1});
  Texture t;
  t.name = "half_red";
  t.image = Image::make_u8(32, 32);
  for (int y = 0; y < 32; ++y) {
    for (int x = 0; x < 32; ++x) {
      std::uint8_t* p = &t.image.rgba8[(std::size_t(y) * 32 + std::size_t(x)) * 4];
      const bool red = x < 16;
      p[0] = 255;
      p[1] = red ? 0 : 255;
      p[2] = red ? 0 : 255;
      p[3] = 255;
    }
  }
  s.textures.push_back(t);
  const int light = s.add_rect_light("ceiling", {0, 1.95f, 0}, {0, -1, 0}, {0, 0, -1}, {1.6f, 1.0f},
                                     glm::vec3(1.0f), 2.0f, 0);
  // Which side of the room the red half (texture u < 0.5) lies on, from the light's own vertices.
  const Primitive& lp = s.primitives[std::size_t(s.lights[std::size_t(light)].primitive)];
  float red_x = 0.0f;
  for (std::uint32_t i = 0; i < lp.index_count; ++i) {
    const Vertex& v = s.vertices[s.indices[lp.first_index + i]];
    red_x += (v.uv.x < 0.5f ? 1.0f : -1.0f) * v.position.x;
  }
  ASSERT_NE(red_x, 0.0f);

  const Camera cam = look_at({0.0f, 1.0f, 3.0f}, {0.0f, 1.0f, 0.0f}, 55.0f);
  RenderSettings rs = testing::small_settings(128, 256);
  rs.mode = RenderMode::full;
  rs.visibility = Visibility::none;
  const Frame f = pipeline().render(s, cam, rs);
  // Left and right walls, at mid height, near the camera's edges of view.
  const glm::vec3 left = mean_rgb(f.radiance, 4, 50, 16, 80);
  const glm::vec3 right = mean_rgb(f.radiance, 112, 50, 124, 80);
  auto redness = [](glm::vec3 c) { return c.r / std::max(1e-6f, 0.5f * (c.g + c.b)); };
  ASSERT_GT(left.r, 0.0f);
  ASSERT_GT(right.r, 0.0f);
  const glm::vec3 red_wall = red_x < 0.0f ? left : right;
  const glm::vec3 white_wall = red_x < 0.0f ? right : left;
  EXPECT_GT(redness(red_wall), 1.3f * redness(white_wall))
      << "red side " << red_wall.r << "," << red_wall.g << " other " << white_wall.r << "," << white_wall.g;
}

// The demo: surfaces facing the screen take on its colours. A red screen makes the lit floor and
// right wall red; a blue one makes them blue.
TEST_F(LightingTest, DemoSceneTakesOnTheScreensColours) {
  auto render_with = [&](glm::u8vec3 colour) {
    Scene s = make_demo_scene();
    Image& im = s.textures[0].image;
    for (std::size_t i = 0; i < im.pixel_count(); ++i) {
      for (int k = 0; k < 3; ++k) im.rgba8[i * 4 + std::size_t(k)] = colour[k];
    }
    s.textures[0].version++;
    RenderSettings rs = testing::small_settings(96, 64);
    rs.mode = RenderMode::full;
    return pipeline().render(s, s.cameras[0], rs);
  };
  const Frame red = render_with({255, 0, 0});
  const Frame blue = render_with({0, 0, 255});
  // The floor in front of the screen and the right wall facing it.
  const glm::vec3 red_floor = mean_rgb(red.radiance, 20, 80, 60, 95);
  const glm::vec3 blue_floor = mean_rgb(blue.radiance, 20, 80, 60, 95);
  EXPECT_GT(red_floor.r, 5.0f * std::max(red_floor.g, red_floor.b));
  EXPECT_GT(blue_floor.b, 5.0f * std::max(blue_floor.r, blue_floor.g));
  EXPECT_GT(red_floor.r, 0.01f);
}

TEST_F(LightingTest, DemoFrameHasEveryStageTimedAndIsLit) {
  const Scene s = make_demo_scene();
  RenderSettings rs = testing::small_settings(96, 64);
  const Frame f = pipeline().render(s, s.cameras[0], rs);
  ASSERT_EQ(f.image.width, 96);
  ASSERT_EQ(f.image.rgba8.size(), 96u * 96u * 4u);
  std::vector<std::string> names;
  for (const StageTiming& t : f.timings) {
    names.push_back(t.name);
    EXPECT_GE(t.ms, 0.0);
  }
  for (const char* stage : {"gbuffer", "light_samples", "gather", "compose", "readback"}) {
    EXPECT_NE(std::find(names.begin(), names.end(), stage), names.end()) << stage;
  }
  // Lit, not black: a good share of pixels is brighter than a dim threshold.
  int bright = 0;
  for (std::size_t i = 0; i < f.image.pixel_count(); ++i) bright += f.image.rgba8[i * 4 + 1] > 40;
  EXPECT_GT(bright, int(f.image.pixel_count() / 4));
}

}  // namespace
}  // namespace arealight
