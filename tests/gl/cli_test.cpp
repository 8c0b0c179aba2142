// The arealight command line, run as a process: its default render, its outputs, its errors.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "renderer/image/image.h"
#include "renderer/settings.h"

namespace arealight {
namespace {

namespace fs = std::filesystem;

struct Result {
  int status = -1;
  std::string output;  // stdout and stderr
};

// Runs `arealight ARGS` in `dir`.
Result run_cli(const std::string& args, const fs::path& dir) {
  const std::string cmd = "cd '" + dir.string() + "' && '" AREALIGHT_BINARY_DIR "/server/arealight' " + args + " 2>&1";
  Result r;
  FILE* p = popen(cmd.c_str(), "r");
  if (p == nullptr) return r;
  char buf[4096];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) r.output.append(buf, n);
  const int raw = pclose(p);
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  return r;
}

class CliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("arealight_cli_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  Image read(const std::string& name) {
    std::vector<std::uint8_t> bytes;
    std::string error;
    Image im;
    EXPECT_TRUE(read_file_bytes((dir_ / name).string(), bytes, error)) << error;
    EXPECT_TRUE(decode_image(bytes.data(), bytes.size(), im, error)) << error;
    return im;
  }
  fs::path dir_;
};

TEST_F(CliTest, RenderWithNoArgumentsWritesTheDemoAt512) {
  const Result r = run_cli("render", dir_);
  ASSERT_EQ(r.status, 0) << r.output;
  const Image im = read("render.png");
  EXPECT_EQ(im.width, 512);
  EXPECT_EQ(im.height, 512);
  // The demo is lit: colourful (the screen and what it lights), not black.
  int coloured = 0;
  for (std::size_t i = 0; i < im.pixel_count(); ++i) {
    const int r8 = im.rgba8[i * 4], g8 = im.rgba8[i * 4 + 1], b8 = im.rgba8[i * 4 + 2];
    coloured += std::max({r8, g8, b8}) - std::min({r8, g8, b8}) > 40;
  }
  EXPECT_GT(coloured, 512 * 512 / 50);
}

TEST_F(CliTest, WritesExrRadianceAndTimings) {
  const Result r = run_cli("render --size 64x48 --vpls 16 --mode full --backend gl -o out.exr --timings t.json", dir_);
  ASSERT_EQ(r.status, 0) << r.output;
  const Image im = read("out.exr");
  EXPECT_EQ(im.width, 64);
  EXPECT_EQ(im.height, 48);
  EXPECT_TRUE(im.is_float());
  EXPECT_GT(max_rgb(im), 1.0) << "EXR holds linear radiance, the screen is brighter than 1";
  std::ifstream f(dir_ / "t.json");
  const nlohmann::json j = nlohmann::json::parse(f);
  for (const char* stage : {"gbuffer", "light_samples", "voxelize", "gather", "compose", "readback"}) {
    ASSERT_TRUE(j.contains(stage)) << stage << " in " << j.dump();
    EXPECT_GE(j[stage].get<double>(), 0.0);
  }
  // The CPU backend: the same image file, its own stages (no voxels, nothing to read back).
  const Result c = run_cli("render --size 64x48 --vpls 16 --backend cpu -o cpu.exr --timings c.json", dir_);
  ASSERT_EQ(c.status, 0) << c.output;
  EXPECT_NE(c.output.find("backend cpu"), std::string::npos) << c.output;
  EXPECT_GT(max_rgb(read("cpu.exr")), 1.0);
  std::ifstream fc(dir_ / "c.json");
  const nlohmann::json jc = nlohmann::json::parse(fc);
  for (const char* stage : {"light_samples", "gbuffer", "discontinuity", "refine", "gather", "upsample", "compose"}) {
    EXPECT_TRUE(jc.contains(stage)) << stage << " in " << jc.dump();
  }
  EXPECT_FALSE(jc.contains("voxelize")) << jc.dump();
}

TEST_F(CliTest, ViewsAndExplicitCameraAndJpeg) {
  const Result a = run_cli("render --size 64x64 --vpls 16 --view albedo -o a.png", dir_);
  const Result b = run_cli("render --size 64x64 --vpls 16 --eye 0,1,3 --target 0,1,0 --fov 60 -o b.jpg", dir_);
  ASSERT_EQ(a.status, 0) << a.output;
  ASSERT_EQ(b.status, 0) << b.output;
  EXPECT_EQ(read("a.png").width, 64);
  EXPECT_EQ(read("b.jpg").height, 64);
}

TEST_F(CliTest, SharedSceneFromFile) {
  const Result r = run_cli("render --size 64x64 --vpls 16 --scene '" AREALIGHT_SHARED_SCENES
                           "/emission-strength/14_emission_strength.gltf' -o e.png",
                           dir_);
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(read("e.png").width, 64);
}

TEST_F(CliTest, BadArgumentsSayWhatIsWrongAndFail) {
  struct Case {
    const char* args;
    const char* mentions;
  };
  const Case cases[] = {
      {"render --size 0x5", "width"},
      {"render --size big", "--size"},
      {"render --vpls 5000", "vpls"},
      {"render --mode sideways", "sideways"},
      {"render --view nope", "nope"},
      {"render --eye 1,2", "--eye"},
      {"render --eye 0,0,1", "--target"},
      {"render -o out.bmp", ".png"},
      {"render --camera nobody", "nobody"},
      {"render --eye 0,0,1 --target 0,0,0 --up 0,0,0", "--up"},
      {"render --fov 180", "--fov"},
      {"render --eye 0,1,2 --target 0,1,2", "same point"},
      {"render --scene missing.glb", "missing.glb"},
      {"render --frobnicate", "--frobnicate"},
      {"render --reference sometimes", "sometimes"},
      {"explode", "explode"},
  };
  for (const Case& c : cases) {
    const Result r = run_cli(c.args, dir_);
    EXPECT_NE(r.status, 0) << c.args;
    EXPECT_NE(r.output.find(c.mentions), std::string::npos) << c.args << " said: " << r.output;
  }
  EXPECT_FALSE(fs::exists(dir_ / "render.png"));
}

// Every setting of the table (renderer/settings.h) has its flag: a value out of its range is
// refused naming the flag and what is allowed, and --help lists it with its default.
TEST_F(CliTest, EverySettingHasItsFlagAndItsRange) {
  const Result help = run_cli("--help", dir_);
  EXPECT_EQ(help.status, 0);
  for (const SettingInfo& i : setting_table()) {
    std::string bad = "no-such-value";
    if (i.type == SettingInfo::Type::integer) bad = std::to_string((long long)i.max + 1);
    if (i.type == SettingInfo::Type::number) bad = i.has_max ? "1e9" : "-1";
    const Result r = run_cli("render " + i.flag + " " + bad + " --size 8x8", dir_);
    EXPECT_EQ(r.status, 2) << i.flag;
    EXPECT_NE(r.output.find(i.flag + ":"), std::string::npos) << i.flag << " said: " << r.output;
    EXPECT_NE(r.output.find(i.allowed()), std::string::npos) << i.flag << " said: " << r.output;
    EXPECT_NE(help.output.find("  " + i.flag + " "), std::string::npos) << i.flag;
    EXPECT_NE(help.output.find("(default " + i.default_text()), std::string::npos) << i.flag;
  }
  EXPECT_FALSE(fs::exists(dir_ / "render.png"));
}

// --warm-up renders frames first and drops them: the frame written is the one-shot frame's image
// (the pipeline is deterministic), and a value out of range is refused.
TEST_F(CliTest, WarmUpFramesLeaveTheImageAsAOneShotFrame) {
  for (const char* backend : {"cpu", "gl"}) {
    const std::string common = std::string("render --size 48x32 --vpls 32 --backend ") + backend;
    ASSERT_EQ(run_cli(common + " -o cold.png", dir_).status, 0) << backend;
    const Result warm = run_cli(common + " --warm-up 2 --timings warm.json -o warm.png", dir_);
    ASSERT_EQ(warm.status, 0) << warm.output;
    EXPECT_EQ(read("cold.png").rgba8, read("warm.png").rgba8) << backend;
    std::ifstream t(dir_ / "warm.json");
    const nlohmann::json stages = nlohmann::json::parse(t);
    EXPECT_TRUE(stages.contains("gather")) << stages.dump();
  }
  const Result bad = run_cli("render --warm-up -1", dir_);
  EXPECT_EQ(bad.status, 2);
  EXPECT_NE(bad.output.find("--warm-up"), std::string::npos) << bad.output;
}

TEST_F(CliTest, CpuReferenceRenders) {
  const Result r = run_cli("render --size 48x48 --vpls 16 --reference exact -o ref.png", dir_);
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(read("ref.png").width, 48);
}

}  // namespace
}  // namespace arealight

namespace arealight {
namespace {

TEST_F(CliTest, TimePosesTheScenesAnimations) {
  // The demo's box slides for 6 s and is back at 12 s; the CPU backend, as on software GL.
  const std::string base = "render --size 64x64 --vpls 16 --backend cpu";
  ASSERT_EQ(run_cli(base + " -o t0.png", dir_).status, 0);
  ASSERT_EQ(run_cli(base + " --time 6 -o t6.png", dir_).status, 0);
  ASSERT_EQ(run_cli(base + " --time 12 -o t12.png", dir_).status, 0);
  const Image t0 = read("t0.png"), t6 = read("t6.png"), t12 = read("t12.png");
  EXPECT_NE(t0.rgba8, t6.rgba8) << "the box moved";
  EXPECT_EQ(t0.rgba8, t12.rgba8) << "and came back";
  const Result bad = run_cli(base + " --time -1", dir_);
  EXPECT_EQ(bad.status, 2);
  EXPECT_NE(bad.output.find("--time"), std::string::npos) << bad.output;
}

}  // namespace
}  // namespace arealight
