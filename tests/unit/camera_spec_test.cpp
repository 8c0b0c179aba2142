// The one camera rule shared by the daemon and the command line (renderer/scene/camera_spec.h).
#include "renderer/scene/camera_spec.h"

#include <gtest/gtest.h>

#include <string>

namespace arealight {
namespace {

Camera named(const std::string& name, glm::vec3 eye, float fov) {
  Camera c;
  c.name = name;
  c.eye = eye;
  c.target = glm::vec3(0.0f);
  c.up = glm::vec3(0.0f, 0.0f, 1.0f);
  c.yfov_deg = fov;
  c.znear = 0.5f;
  c.zfar = 50.0f;
  return c;
}

Scene two_cameras() {
  Scene s;
  s.cameras.push_back(named("front", {0.0f, 0.0f, 4.0f}, 40.0f));
  s.cameras.push_back(named("side", {4.0f, 0.0f, 0.0f}, 30.0f));
  return s;
}

Scene no_cameras() {
  Scene s;
  s.bounds.min = glm::vec3(-1.0f);
  s.bounds.max = glm::vec3(1.0f);
  return s;
}

TEST(CameraSpec, ANameChoosesThatCamera) {
  CameraSpec spec;
  spec.name = "side";
  const Camera c = resolve_camera(two_cameras(), spec, 1.0f);
  EXPECT_EQ(c.name, "side");
  EXPECT_EQ(c.eye, glm::vec3(4.0f, 0.0f, 0.0f));
  EXPECT_FLOAT_EQ(c.yfov_deg, 30.0f);
}

TEST(CameraSpec, NoNameChoosesTheFirstCamera) {
  const Camera c = resolve_camera(two_cameras(), CameraSpec{}, 1.0f);
  EXPECT_EQ(c.name, "front");
  EXPECT_FLOAT_EQ(c.yfov_deg, 40.0f);
}

TEST(CameraSpec, ASceneWithoutCamerasIsFramedWithTheGivenFov) {
  const Scene s = no_cameras();
  CameraSpec spec;
  spec.fov = 60.0f;
  const Camera c = resolve_camera(s, spec, 2.0f);
  const Camera framed = frame_bounds(s.bounds, 60.0f, 2.0f);
  EXPECT_EQ(c.eye, framed.eye);
  EXPECT_EQ(c.target, framed.target);
  EXPECT_FLOAT_EQ(c.yfov_deg, 60.0f);
  EXPECT_FLOAT_EQ(c.znear, framed.znear);
  EXPECT_FLOAT_EQ(c.zfar, framed.zfar);
  EXPECT_FLOAT_EQ(resolve_camera(s, CameraSpec{}, 1.0f).yfov_deg, 45.0f);
}

TEST(CameraSpec, OverridesReplaceTheChosenCamerasPartsAndKeepTheRest) {
  CameraSpec spec;
  spec.name = "side";
  spec.eye = glm::vec3(1.0f, 2.0f, 3.0f);
  spec.up = glm::vec3(0.0f, 3.0f, 0.0f);
  spec.fov = 70.0f;
  const Camera c = resolve_camera(two_cameras(), spec, 1.0f);
  EXPECT_EQ(c.eye, glm::vec3(1.0f, 2.0f, 3.0f));
  EXPECT_EQ(c.target, glm::vec3(0.0f));          // the camera's own
  EXPECT_EQ(c.up, glm::vec3(0.0f, 1.0f, 0.0f));  // normalised
  EXPECT_FLOAT_EQ(c.yfov_deg, 70.0f);
  EXPECT_FLOAT_EQ(c.znear, 0.5f);  // the camera's clip planes stay
  EXPECT_FLOAT_EQ(c.zfar, 50.0f);
}

TEST(CameraSpec, AnEyeOnTheFramingTakesTheDefaultClipPlanes) {
  CameraSpec spec;
  spec.eye = glm::vec3(0.0f, 0.0f, 1.2f);  // nearer than the framing's near plane allows
  const Camera c = resolve_camera(no_cameras(), spec, 1.0f);
  EXPECT_EQ(c.eye, glm::vec3(0.0f, 0.0f, 1.2f));
  EXPECT_FLOAT_EQ(c.znear, Camera{}.znear);
  EXPECT_FLOAT_EQ(c.zfar, Camera{}.zfar);
}

TEST(CameraSpec, AnUnknownNameIsRefusedNamingItAndTheCamerasThereAre) {
  CameraSpec spec;
  spec.name = "nobody";
  try {
    resolve_camera(two_cameras(), spec, 1.0f);
    FAIL() << "an unknown camera was accepted";
  } catch (const CameraError& e) {
    EXPECT_EQ(e.field, "camera");
    const std::string m = e.what();
    EXPECT_NE(m.find("'nobody'"), std::string::npos) << m;
    EXPECT_NE(m.find("front, side"), std::string::npos) << m;
  }
  try {
    resolve_camera(no_cameras(), spec, 1.0f);
    FAIL() << "a camera name was accepted on a scene without cameras";
  } catch (const CameraError& e) {
    EXPECT_NE(std::string(e.what()).find("it has none"), std::string::npos) << e.what();
  }
}

std::string field_refused(const Scene& s, const CameraSpec& spec) {
  try {
    resolve_camera(s, spec, 1.0f);
  } catch (const CameraError& e) {
    return e.field;
  }
  return "accepted";
}

TEST(CameraSpec, EyeEqualToTargetAZeroUpAndABadFovAreRefused) {
  CameraSpec same;
  same.eye = glm::vec3(0.0f);  // the first camera's target
  EXPECT_EQ(field_refused(two_cameras(), same), "target");
  same.eye = glm::vec3(1.0f);
  same.target = glm::vec3(1.0f);
  EXPECT_EQ(field_refused(no_cameras(), same), "target");
  CameraSpec up;
  up.up = glm::vec3(0.0f);
  EXPECT_EQ(field_refused(two_cameras(), up), "up");
  CameraSpec fov;
  fov.fov = 180.0f;
  EXPECT_EQ(field_refused(two_cameras(), fov), "fov");
  fov.fov = 0.0f;
  EXPECT_EQ(field_refused(no_cameras(), fov), "fov");
  fov.fov = 179.0f;
  EXPECT_EQ(field_refused(no_cameras(), fov), "accepted");
}

}  // namespace
}  // namespace arealight
