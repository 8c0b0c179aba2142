#include "renderer/scene/demo.h"

#include "renderer/scene/build.h"

#include <algorithm>
#include <cmath>

namespace arealight {
namespace {

glm::vec3 hsv(float h, float sat, float v) {
  const glm::vec3 k = glm::clamp(glm::abs(glm::mod(h * 6.0f + glm::vec3(0, 4, 2), 6.0f) - 3.0f) - 1.0f,
                                 0.0f, 1.0f);
  return v * glm::mix(glm::vec3(1.0f), k, sat);
}

// A small box between the screen and the floor that slides slowly along the screen, from the
// back of the room to the front and back (a looping glTF-style node animation), so the demo's
// shadows move. At time 0 it stands at the back in its rest pose, where its vertices are built,
// so a frame at time 0 is the static scene's (where the tests of the demo's fidelity look, its
// shadow falls on none of their sample points).
void add_moving_box(Scene& s, int material) {
  const glm::vec3 rest{-0.72f, 0.0f, -0.6f};
  Node node;
  node.name = "moving_box";
  node.translation = rest;
  s.nodes.push_back(node);
  add_box(s, "moving_box", material, {rest.x, rest.z}, {0.12f, 0.12f}, 0.45f, 0.0f);
  s.primitives.back().node = int(s.nodes.size()) - 1;
  AnimationChannel slide;
  slide.node = int(s.nodes.size()) - 1;
  slide.path = AnimationChannel::Path::translation;
  slide.interpolation = AnimationChannel::Interpolation::linear;
  slide.times = {0.0f, kDemoLoopSeconds * 0.5f, kDemoLoopSeconds};
  slide.values = {glm::vec4(rest, 0.0f), glm::vec4(rest.x, rest.y, 0.45f, 0.0f),
                  glm::vec4(rest, 0.0f)};
  Animation anim;
  anim.name = "moving_box";
  anim.channels.push_back(slide);
  anim.duration = kDemoLoopSeconds;
  s.animations.push_back(anim);
}

}  // namespace

Image make_test_pattern(int size) {
  Image im = Image::make_u8(size, size);
  // Top two thirds: seven colour bars; below: a hue sweep over a brightness ramp.
  const glm::vec3 bars[7] = {{1, 1, 1}, {1, 1, 0}, {0, 1, 1}, {0, 1, 0},
                             {1, 0, 1}, {1, 0, 0}, {0, 0, 1}};
  for (int y = 0; y < size; ++y) {
    for (int x = 0; x < size; ++x) {
      const float u = (float(x) + 0.5f) / float(size), v = (float(y) + 0.5f) / float(size);
      glm::vec3 c;
      if (v < 2.0f / 3.0f) {
        c = bars[std::min(6, int(u * 7.0f))];
      } else {
        c = hsv(u, 1.0f, 0.25f + 0.75f * (v - 2.0f / 3.0f) * 3.0f);
      }
      std::uint8_t* px = &im.rgba8[(std::size_t(y) * std::size_t(size) + std::size_t(x)) * 4];
      for (int k = 0; k < 3; ++k) px[k] = std::uint8_t(std::lround(std::clamp(c[k], 0.0f, 1.0f) * 255.0f));
      px[3] = 255;
    }
  }
  return im;
}

Scene make_demo_scene() {
  Scene s;
  s.name = "demo";
  // The room spans x in [-1, 1], y in [0, 2], z in [-1, 1]; it is open towards +Z.
  const int wall = add_material(s, "wall", {0.78f, 0.78f, 0.76f}, 0.9f);
  const int floor_m = add_material(s, "floor", {0.72f, 0.68f, 0.62f}, 0.55f);
  const int left = add_material(s, "left_wall", {0.75f, 0.55f, 0.5f}, 0.9f);
  const int right = add_material(s, "right_wall", {0.5f, 0.7f, 0.55f}, 0.9f);
  const int box = add_material(s, "box", {0.8f, 0.8f, 0.8f}, 0.6f);
  const int glossy = add_material(s, "glossy_box", {0.85f, 0.85f, 0.9f}, 0.3f);
  add_quad(s, "floor", floor_m, {-1, 0, 1}, {1, 0, 1}, {1, 0, -1}, {-1, 0, -1});
  add_quad(s, "ceiling", wall, {-1, 2, -1}, {1, 2, -1}, {1, 2, 1}, {-1, 2, 1});
  add_quad(s, "back_wall", wall, {-1, 0, -1}, {1, 0, -1}, {1, 2, -1}, {-1, 2, -1});
  add_quad(s, "left_wall", left, {-1, 0, 1}, {-1, 0, -1}, {-1, 2, -1}, {-1, 2, 1});
  add_quad(s, "right_wall", right, {1, 0, -1}, {1, 0, 1}, {1, 2, 1}, {1, 2, -1});
  add_box(s, "tall_box", box, {0.35f, -0.35f}, {0.24f, 0.24f}, 1.1f, 20.0f);
  add_box(s, "short_box", glossy, {-0.2f, 0.3f}, {0.25f, 0.25f}, 0.5f, -18.0f);
  add_moving_box(s, box);

  // The video screen: a 16:9 quad just in front of the left wall, facing into the room, so the
  // floor, the right wall and the boxes' sides the camera sees take on its colours.
  Texture pattern;
  pattern.name = "test_pattern";
  pattern.image = make_test_pattern(256);
  pattern.srgb = true;
  pattern.wrap_s = pattern.wrap_t = Wrap::clamp;
  s.textures.push_back(std::move(pattern));
  s.add_rect_light("screen", {-0.97f, 1.1f, -0.15f}, {1, 0, 0}, {0, 1, 0}, {1.5f, 0.84f},
                   glm::vec3(1.0f), 4.0f, 0);

  Camera cam;
  cam.name = "default";
  cam.eye = {0.35f, 1.05f, 3.3f};
  cam.target = {0.0f, 0.9f, 0.0f};
  cam.up = {0, 1, 0};
  cam.yfov_deg = 38.0f;
  s.cameras.push_back(cam);
  s.finalize();
  return s;
}

}  // namespace arealight
