#include "renderer/settings.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>

namespace arealight {
namespace {

TEST(Settings, DefaultsAreValid) {
  std::string field, message;
  EXPECT_TRUE(validate(RenderSettings{}, field, message)) << field << ": " << message;
}

TEST(Settings, EachOutOfRangeFieldIsNamed) {
  struct Case {
    const char* field;
    std::function<void(RenderSettings&)> spoil;
  };
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  const Case cases[] = {
      {"width", [](RenderSettings& s) { s.width = 0; }},
      {"width", [](RenderSettings& s) { s.width = limits::kMaxSize + 1; }},
      {"height", [](RenderSettings& s) { s.height = -3; }},
      {"vpls", [](RenderSettings& s) { s.vpls = 0; }},
      {"vpls", [](RenderSettings& s) { s.vpls = limits::kMaxVpls + 1; }},
      {"levels", [](RenderSettings& s) { s.levels = -1; }},
      {"levels", [](RenderSettings& s) { s.levels = limits::kMaxLevels + 1; }},
      {"depth_threshold", [](RenderSettings& s) { s.depth_threshold = 0.0f; }},
      {"depth_threshold", [nan](RenderSettings& s) { s.depth_threshold = nan; }},
      {"normal_threshold", [inf](RenderSettings& s) { s.normal_threshold = inf; }},
      {"normal_threshold", [](RenderSettings& s) { s.normal_threshold = -0.1f; }},
      {"voxel_res", [](RenderSettings& s) { s.voxel_res = limits::kMinVoxelRes - 1; }},
      {"voxel_res", [](RenderSettings& s) { s.voxel_res = limits::kMaxVoxelRes + 1; }},
      {"march_samples", [](RenderSettings& s) { s.march_samples = 0; }},
      {"march_samples", [](RenderSettings& s) { s.march_samples = limits::kMaxMarchSamples + 1; }},
      {"exposure", [](RenderSettings& s) { s.exposure = 0.0f; }},
      {"exposure", [nan](RenderSettings& s) { s.exposure = nan; }},
      {"interleave", [](RenderSettings& s) { s.interleave = 0; }},
      {"interleave", [](RenderSettings& s) { s.interleave = limits::kMaxInterleave + 1; }},
  };
  for (const Case& c : cases) {
    RenderSettings s;
    c.spoil(s);
    std::string field, message;
    EXPECT_FALSE(validate(s, field, message)) << c.field;
    EXPECT_EQ(field, c.field);
    EXPECT_NE(message.find(c.field), std::string::npos) << message;
  }
  RenderSettings edge;
  edge.width = limits::kMaxSize;
  edge.height = 1;
  edge.vpls = limits::kMaxVpls;
  edge.levels = 0;
  edge.march_samples = limits::kMaxMarchSamples;
  edge.voxel_res = limits::kMaxVoxelRes;
  edge.interleave = limits::kMaxInterleave;
  std::string field, message;
  EXPECT_TRUE(validate(edge, field, message)) << field;
}

template <typename E>
void expect_round_trip(std::initializer_list<std::pair<E, const char*>> all) {
  for (const auto& [value, name] : all) {
    EXPECT_STREQ(to_string(value), name);
    E parsed{};
    ASSERT_TRUE(parse(name, parsed)) << name;
    EXPECT_EQ(parsed, value) << name;
  }
  E dummy{};
  EXPECT_FALSE(parse("nonsense", dummy));
  EXPECT_FALSE(parse("", dummy));
}

TEST(Settings, EnumNamesRoundTrip) {
  expect_round_trip<RenderMode>({{RenderMode::multires, "multires"}, {RenderMode::full, "full"}});
  expect_round_trip<View>({{View::final, "final"},
                           {View::albedo, "albedo"},
                           {View::normal, "normal"},
                           {View::depth, "depth"},
                           {View::emission, "emission"},
                           {View::levels, "levels"},
                           {View::refinement, "refinement"},
                           {View::discontinuities, "discontinuities"}});
  expect_round_trip<Visibility>({{Visibility::none, "none"}, {Visibility::voxel, "voxel"}});
  expect_round_trip<VoxelSpace>({{VoxelSpace::frustum, "frustum"}, {VoxelSpace::world, "world"}});
  expect_round_trip<March>({{March::jitter, "jitter"}, {March::dda, "dda"}});
  View v;
  EXPECT_FALSE(parse("FINAL", v));  // names are exact, lowercase
}

TEST(Settings, BackendNamesAndTheAutoRule) {
  for (Backend b : {Backend::automatic, Backend::gl, Backend::cpu}) {
    Backend back = Backend::gl;
    EXPECT_TRUE(parse(to_string(b), back)) << to_string(b);
    EXPECT_EQ(back, b);
  }
  Backend b = Backend::gl;
  EXPECT_FALSE(parse("vulkan", b));
  EXPECT_STREQ(to_string(Backend::automatic), "auto");
  RenderSettings s;
  EXPECT_EQ(s.backend, Backend::automatic);
  EXPECT_EQ(resolve_backend(s, true), Backend::cpu) << "software GL: the CPU pipeline";
  EXPECT_EQ(resolve_backend(s, false), Backend::gl) << "a GPU: the GL pipeline";
  s.samples = 4;
  EXPECT_EQ(resolve_backend(s, true), Backend::cpu) << "the CPU backend anti-aliases too";
  EXPECT_EQ(resolve_backend(s, false), Backend::gl);
  s.samples = 1;
  s.visibility = Visibility::none;
  EXPECT_EQ(resolve_backend(s, true), Backend::cpu) << "and wins without shadows too";
  EXPECT_EQ(resolve_backend(s, false), Backend::gl);
  s.visibility = Visibility::voxel;
  std::string field, message;
  s.backend = Backend::cpu;
  s.samples = 4;
  EXPECT_TRUE(validate(s, field, message)) << field << ": " << message;
  s.samples = 1;
  s.backend = Backend::gl;
  EXPECT_EQ(resolve_backend(s, true), Backend::gl);
  s.backend = Backend::cpu;
  EXPECT_EQ(resolve_backend(s, false), Backend::cpu);
}

}  // namespace
}  // namespace arealight
