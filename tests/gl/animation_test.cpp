// Moving geometry: node animations and placed nodes move primitives, their shadows and their
// light, on the GL pipeline, the CPU backend and the exact reference alike; a scene that does
// not move renders exactly as before.
#include <gtest/gtest.h>

#include <cmath>

#include "gl/gl_fixture.h"
#include "renderer/cpu/cpu_pipeline.h"
#include "renderer/technique/light_sampling.h"
#include "renderer/reference/raycast.h"
#include "renderer/reference/reference.h"
#include "renderer/scene/demo.h"
#include "renderer/scene/gltf.h"
#include "renderer/scene/pose.h"

namespace arealight {
namespace {

using testing::GlTest;
using testing::look_at;
using testing::pixel;

class AnimationTest : public GlTest {};

// Adds a node and an animation moving it along x, linearly from x0 at t = 0 to x1 at t = 2.
int add_sliding_node(Scene& s, const std::string& name, float x0, float x1) {
  Node n;
  n.name = name;
  s.nodes.push_back(n);
  const int node = int(s.nodes.size()) - 1;
  AnimationChannel c;
  c.node = node;
  c.path = AnimationChannel::Path::translation;
  c.times = {0.0f, 2.0f};
  c.values = {glm::vec4(x0, 0, 0, 0), glm::vec4(x1, 0, 0, 0)};
  Animation a;
  a.name = name;
  a.channels.push_back(c);
  a.duration = 2.0f;
  s.animations.push_back(a);
  return node;
}

// The mean image column of the pixels of row `y` whose red channel is below `below`; -1 if none.
float dark_centre(const Image& im, int y, float below) {
  double sum = 0.0;
  int n = 0;
  for (int x = 0; x < im.width; ++x) {
    if (pixel(im, x, y).r < below) {
      sum += x;
      ++n;
    }
  }
  return n > 0 ? float(sum / n) : -1.0f;
}

TEST_F(AnimationTest, AnimatedBoxMovesItsShadowAcrossTheFloorAsTheReferenceDoes) {
  // A lamp at height 2.5 over the origin, a 0.6-wide slab at height 1.2 sliding from x = -0.6 to
  // x = 0.6 in 2 s: its shadow crosses the floor under the camera, from left to right (the slab
  // itself hides part of it from the camera above, on the side towards the centre).
  Scene s;
  const int white = add_material(s, "white", {0.8f, 0.8f, 0.8f}, 1.0f);
  add_quad(s, "floor", white, {-3, 0, 3}, {3, 0, 3}, {3, 0, -3}, {-3, 0, -3});
  add_box(s, "slab", white, {0.0f, 0.0f}, {0.3f, 0.3f}, 0.1f, 0.0f);
  for (std::size_t v = s.vertices.size() - 24; v < s.vertices.size(); ++v)
    s.vertices[v].position.y += 1.2f;
  s.primitives.back().node = add_sliding_node(s, "slab", -0.6f, 0.6f);
  s.add_rect_light("lamp", {0.0f, 2.5f, 0.0f}, {0, -1, 0}, {0, 0, -1}, {0.4f, 0.4f},
                   glm::vec3(1.0f), 20.0f);
  const Camera cam = look_at({0.0f, 4.5f, 0.01f}, {0.0f, 0.0f, 0.0f}, 60.0f, {0.0f, 0.0f, -1.0f});
  RenderSettings rs = testing::small_settings(128, 64);
  rs.view = View::visibility;
  const int row = 64;  // z = 0
  ScenePoser poser;
  std::shared_ptr<GpuScene> gpu;
  std::vector<float> gl, ref;
  std::shared_ptr<RayScene> rays;
  for (double t : {0.0, 1.0, 2.0}) {
    const Scene& posed = poser.pose(s, t);
    if (!gpu) gpu = pipeline().upload(posed);
    const Frame f = pipeline().render(*gpu, posed, cam, rs);  // one GPU copy, re-synced per time
    RenderSettings cpu_rs = rs;
    cpu_rs.backend = Backend::cpu;
    const Frame cpu = render_cpu(posed, cam, cpu_rs);
    // With the Embree copy kept from time to time (as the daemon's render thread keeps it, synced
    // to the moved vertices), the same picture as one built afresh.
    const Frame kept = render_cpu(posed, cam, cpu_rs, &rays);
    int differ = 0;
    for (std::size_t i = 0; i < cpu.radiance.rgba32f.size(); ++i)
      differ += std::abs(cpu.radiance.rgba32f[i] - kept.radiance.rgba32f[i]) > 1e-4f;
    EXPECT_LT(differ, int(cpu.radiance.rgba32f.size() / 200)) << "t = " << t;
    const ReferenceImage exact = render_reference(posed, cam, rs);
    gl.push_back(dark_centre(f.radiance, row, 0.5f));
    ref.push_back(dark_centre(exact.visibility, row, 0.5f));
    const float cpu_centre = dark_centre(cpu.radiance, row, 0.5f);
    ASSERT_GE(ref.back(), 0.0f) << "t = " << t << ": the reference shows a shadow";
    EXPECT_NEAR(gl.back(), ref.back(), 3.0f) << "t = " << t << ": GL pipeline";
    EXPECT_NEAR(cpu_centre, ref.back(), 3.0f) << "t = " << t << ": CPU backend";
  }
  // The slab's path is symmetric about the lamp: the shadow is under it at t = 1, and at t = 0 and
  // t = 2 as far to the left as to the right.
  EXPECT_NEAR(ref[1], 63.5f, 2.0f);
  EXPECT_NEAR(ref[0] + ref[2], 127.0f, 3.0f);
  // It moved on by the slab's step (0.6 * 2.5 / 1.3 = 1.15 on the floor: over 25 pixels).
  EXPECT_GT(gl[1] - gl[0], 25.0f);
  EXPECT_GT(gl[2] - gl[1], 25.0f);
}

TEST_F(AnimationTest, AnimatedEmitterMovesTheLightItCasts) {
  // A small panel 0.8 over the floor, facing down, sliding from x = -1 to x = 1: the bright spot
  // under it follows, and so do its VPLs.
  Scene s;
  const int white = add_material(s, "white", {0.8f, 0.8f, 0.8f}, 1.0f);
  add_quad(s, "floor", white, {-3, 0, 3}, {3, 0, 3}, {3, 0, -3}, {-3, 0, -3});
  s.add_rect_light("panel", {0.0f, 0.8f, 0.0f}, {0, -1, 0}, {0, 0, -1}, {0.3f, 0.3f},
                   glm::vec3(1.0f), 30.0f);
  s.primitives.back().node = add_sliding_node(s, "panel", -1.0f, 1.0f);
  const Camera cam = look_at({0.0f, 4.5f, 0.01f}, {0.0f, 0.0f, 0.0f}, 60.0f, {0.0f, 0.0f, -1.0f});
  RenderSettings rs = testing::small_settings(96, 64);
  rs.view = View::irradiance;
  rs.visibility = Visibility::none;
  ScenePoser poser;
  auto bright_centre = [](const Image& im) {
    // The irradiance-weighted mean column over the middle row band.
    double sum = 0.0, weight = 0.0;
    for (int y = 40; y < 56; ++y)
      for (int x = 0; x < im.width; ++x) {
        const double w = pixel(im, x, y).r;
        sum += w * x;
        weight += w;
      }
    return weight > 0.0 ? float(sum / weight) : -1.0f;
  };
  const Frame left = pipeline().render(poser.pose(s, 0.0), cam, rs);
  const LightSampling vpls_left = place_vpls(poser.pose(s, 0.0), rs.vpls);
  const Frame right = pipeline().render(poser.pose(s, 2.0), cam, rs);
  const LightSampling vpls_right = place_vpls(poser.pose(s, 2.0), rs.vpls);
  const float cl = bright_centre(left.radiance), cr = bright_centre(right.radiance);
  EXPECT_LT(cl, 40.0f) << "lit left of the centre at t = 0";
  EXPECT_GT(cr, 56.0f) << "lit right of the centre at t = 2";
  auto mean_x = [](const LightSampling& l) {
    double x = 0.0;
    for (const VplRecord& v : l.vpls) x += v.position_area.x;
    return l.vpls.empty() ? 0.0 : x / double(l.vpls.size());
  };
  ASSERT_FALSE(vpls_left.vpls.empty());
  EXPECT_NEAR(mean_x(vpls_left), -1.0, 0.01);
  EXPECT_NEAR(mean_x(vpls_right), 1.0, 0.01);
}

bool same_pixels(const Image& a, const Image& b) {
  return a.width == b.width && a.height == b.height && a.rgba8 == b.rgba8 && a.rgba32f == b.rgba32f;
}

TEST_F(AnimationTest, ASceneWithNoAnimationsRendersExactlyAsBefore) {
  // A real scene with its node hierarchy and no animations: every scene time gives the image of
  // the scene as loaded, bit for bit, on one GPU copy as the daemon keeps it.
  Scene s;
  const GltfResult r = load_gltf_file(
      std::string(AREALIGHT_SHARED_SCENES) + "/cornell-box-original/CornellBox-Original.glb", s);
  ASSERT_TRUE(r.ok) << r.error;
  ASSERT_FALSE(s.nodes.empty());
  ASSERT_TRUE(s.animations.empty());
  RenderSettings rs = testing::small_settings(64, 64);
  const Camera cam = s.cameras.empty() ? frame_bounds(s.bounds) : s.cameras[0];
  std::shared_ptr<GpuScene> gpu = pipeline().upload(s);
  const Frame before = pipeline().render(*gpu, s, cam, rs);
  ScenePoser poser;
  for (double t : {0.0, 0.5, 3.0}) {
    const Scene& posed = poser.pose(s, t);
    EXPECT_EQ(&posed, &s) << "t = " << t;
    const Frame f = pipeline().render(*gpu, posed, cam, rs);
    EXPECT_TRUE(same_pixels(f.image, before.image)) << "t = " << t;
    EXPECT_TRUE(same_pixels(f.radiance, before.radiance)) << "t = " << t;
  }
  // The demo at time 0 is in its rest pose: the frame of the demo without its animation.
  Scene still = make_demo_scene();
  still.animations.clear();
  const Scene demo = make_demo_scene();
  const Frame a = pipeline().render(still, still.cameras[0], rs);
  const Frame b = pipeline().render(poser.pose(demo, 0.0), demo.cameras[0], rs);
  EXPECT_TRUE(same_pixels(a.image, b.image));
  // And later it is not: the box moved.
  const Frame c = pipeline().render(poser.pose(demo, kDemoLoopSeconds * 0.5), demo.cameras[0], rs);
  EXPECT_FALSE(same_pixels(a.image, c.image));
}

}  // namespace
}  // namespace arealight
