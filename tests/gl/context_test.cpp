#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

#include "renderer/gl/context.h"

namespace arealight {
namespace {

TEST(Context, CreatesHeadlessGl45CoreAndReportsIt) {
  std::unique_ptr<gl::Context> ctx = gl::Context::create();
  const gl::ContextInfo& info = ctx->info();
  EXPECT_FALSE(info.vendor.empty());
  EXPECT_FALSE(info.renderer.empty());
  int major = 0, minor = 0;
  ASSERT_EQ(std::sscanf(info.version.c_str(), "%d.%d", &major, &minor), 2) << info.version;
  EXPECT_GE(major * 10 + minor, 45) << info.version;
  EXPECT_NE(info.version.find("Core"), std::string::npos) << info.version;
  EXPECT_TRUE(info.platform == "device" || info.platform == "surfaceless") << info.platform;
}

TEST(Context, SoftwareRendererIsRecognised) {
  std::unique_ptr<gl::Context> ctx = gl::Context::create();
  if (ctx->info().renderer.find("llvmpipe") == std::string::npos) GTEST_SKIP() << "not llvmpipe";
  EXPECT_TRUE(ctx->info().software);
}

TEST(Context, UnknownGpuIndexSaysHowManyDevicesThereAre) {
  try {
    gl::ContextOptions o;
    o.gpu_index = 97;
    gl::Context::create(o);
    FAIL() << "--gpu 97 was accepted";
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("97"), std::string::npos) << m;
    EXPECT_NE(m.find("device"), std::string::npos) << m;
  }
}

TEST(Context, TwoContextsCanLiveInOneProcess) {
  std::unique_ptr<gl::Context> a = gl::Context::create();
  std::unique_ptr<gl::Context> b = gl::Context::create();
  b->make_current();
  a->make_current();
  EXPECT_EQ(a->info().renderer, b->info().renderer);
}

}  // namespace
}  // namespace arealight
