// Camera paths without HTTP: keys are met, motion is smooth, glTF camera animations are followed.
#include "renderer/scene/camera_path.h"

#include <gtest/gtest.h>

namespace arealight {
namespace {

CameraKeyframe key(float t, glm::vec3 eye, glm::vec3 target, float fov = 45.0f) {
  CameraKeyframe k;
  k.time = t;
  k.eye = eye;
  k.target = target;
  k.yfov_deg = fov;
  return k;
}

TEST(CameraPath, PassesThroughItsKeysAndHoldsTheEnds) {
  CameraPath p;
  std::string error;
  ASSERT_TRUE(CameraPath::make({key(0, {0, 0, 5}, {0, 0, 0}, 40), key(1, {5, 0, 0}, {0, 0, 0}, 60),
                                key(3, {0, 0, -5}, {0, 1, 0})},
                               p, error))
      << error;
  EXPECT_FLOAT_EQ(p.duration(), 3.0f);
  for (const auto& k : p.keys()) {
    const Camera c = p.evaluate(k.time);
    EXPECT_NEAR(glm::length(c.eye - k.eye), 0.0f, 1e-5f);
    EXPECT_NEAR(c.yfov_deg, k.yfov_deg, 1e-4f);
  }
  EXPECT_NEAR(glm::length(p.evaluate(-1).eye - glm::vec3(0, 0, 5)), 0.0f, 1e-5f);
  EXPECT_NEAR(glm::length(p.evaluate(9).eye - glm::vec3(0, 0, -5)), 0.0f, 1e-5f);
  EXPECT_NEAR(p.evaluate(0.5f).yfov_deg, 50.0f, 1e-4f);
  // Smooth: small time steps give small, steady moves (no jump at the middle key).
  float worst = 0.0f;
  for (float t = 0.01f; t < 3.0f; t += 0.01f) {
    worst = std::max(worst, glm::length(p.evaluate(t).eye - p.evaluate(t - 0.01f).eye));
  }
  EXPECT_LT(worst, 0.2f);
}

TEST(CameraPath, OrientationKeysSlerp) {
  CameraKeyframe a, b;
  a.time = 0;
  a.eye = {0, 0, 0};
  a.orientation = glm::quat(1, 0, 0, 0);  // looks down -Z
  b.time = 1;
  b.eye = {0, 0, 0};
  b.orientation = glm::angleAxis(glm::radians(90.0f), glm::vec3(0, 1, 0));  // looks down -X
  CameraPath p;
  std::string error;
  ASSERT_TRUE(CameraPath::make({a, b}, p, error)) << error;
  const glm::vec3 mid = glm::normalize(p.evaluate(0.5f).target - p.evaluate(0.5f).eye);
  EXPECT_NEAR(mid.x, -std::sqrt(0.5f), 1e-4f);
  EXPECT_NEAR(mid.z, -std::sqrt(0.5f), 1e-4f);
}

TEST(CameraPath, RejectsBadKeys) {
  CameraPath p;
  std::string error;
  EXPECT_FALSE(CameraPath::make({}, p, error));
  EXPECT_FALSE(
      CameraPath::make({key(1, {0, 0, 1}, {0, 0, 0}), key(0, {0, 0, 2}, {0, 0, 0})}, p, error));
  EXPECT_NE(error.find("keyframes[1].time"), std::string::npos) << error;
  CameraKeyframe none;
  EXPECT_FALSE(CameraPath::make({none}, p, error));
  EXPECT_FALSE(CameraPath::make({key(0, {1, 1, 1}, {1, 1, 1})}, p, error));
}

TEST(CameraPath, FollowsAGltfCameraAnimation) {
  Scene s;
  Node parent;
  parent.name = "rig";
  Node cam_node;
  cam_node.name = "cam";
  cam_node.parent = 0;
  cam_node.camera = 0;
  cam_node.translation = {0, 0, 4};
  s.nodes = {parent, cam_node};
  Camera cam;
  cam.name = "animated";
  cam.node = 1;
  s.cameras = {cam};
  Animation anim;
  anim.name = "dolly";
  AnimationChannel ch;
  ch.node = 0;  // moves the parent: the camera follows
  ch.path = AnimationChannel::Path::translation;
  ch.times = {0, 2};
  ch.values = {glm::vec4(0, 0, 0, 0), glm::vec4(2, 0, 0, 0)};
  anim.channels = {ch};
  anim.duration = 2;
  ASSERT_EQ(animated_camera(s, anim), 0);
  const Camera c0 = evaluate_camera_animation(s, anim, 0, 0.0f);
  const Camera c1 = evaluate_camera_animation(s, anim, 0, 1.0f);
  EXPECT_NEAR(glm::length(c0.eye - glm::vec3(0, 0, 4)), 0.0f, 1e-5f);
  EXPECT_NEAR(glm::length(c1.eye - glm::vec3(1, 0, 4)), 0.0f, 1e-5f);
  EXPECT_NEAR(glm::length(glm::normalize(c1.target - c1.eye) - glm::vec3(0, 0, -1)), 0.0f, 1e-5f);
  Animation none;
  EXPECT_EQ(animated_camera(s, none), -1);
}

}  // namespace
}  // namespace arealight
