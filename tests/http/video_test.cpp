// A video on a light's texture plays by scene time: an MP4 that turns from red to blue lights the
// room red early, blue late, and red again when asked for an early time after a late one.
#include <gtest/gtest.h>

#include <cstdlib>

#include "support.h"

namespace arealight::test {
namespace {

TEST(HttpVideo, LightVideoPlaysByTime) {
  const std::string mp4 = std::string(AREALIGHT_BINARY_DIR) + "/tests/red_blue.mp4";
  // -bf 0: no B-frames here (HttpHardening.MovWithBFramesAndWebmDecodeEveryFrame has them).
  const std::string cmd =
      "ffmpeg -loglevel error -y -f lavfi -i color=c=red:size=32x32:rate=4:duration=1 -f lavfi -i "
      "color=c=blue:size=32x32:rate=4:duration=1 -filter_complex "
      "'[0][1]concat=n=2:v=1,format=yuv420p' "
      "-bf 0 -c:v libx264 '" +
      mp4 + "' 2>/dev/null";
  if (std::system(cmd.c_str()) != 0) GTEST_SKIP() << "no ffmpeg with libx264";
  DaemonProcess d({"--quiet"});
  ASSERT_TRUE(d.ok());
  auto c = d.client();
  auto t = c->Put("/v1/scenes/demo/lights/screen/texture", read_file(mp4), "video/mp4");
  ASSERT_EQ(t->status, 200) << t->body;
  const json light = json::parse(t->body);
  ASSERT_TRUE(light["texture"]["video"].is_object());
  EXPECT_EQ(light["texture"]["video"]["frames"], 8);
  EXPECT_NEAR(light["texture"]["video"]["fps"].get<double>(), 4.0, 1e-6);
  auto at = [&](double time) {
    auto r = c->Post(
        "/v1/scenes/demo/render",
        json{{"width", 64}, {"height", 64}, {"settings", {{"vpls", 16}}}, {"time", time}}.dump(),
        "application/json");
    EXPECT_EQ(r->status, 200) << r->body;
    return mean_rgb(decode(r->body));
  };
  const auto early = at(0.1), late = at(1.6);
  EXPECT_GT(early[0] / (early[2] + 1), late[0] / (late[2] + 1)) << "red early, blue late";
  EXPECT_GT(late[2], early[2]);
  // Frames are decoded when a render asks for them: an earlier time decodes from the start again.
  const auto again = at(0.1);
  EXPECT_GT(again[0] / (again[2] + 1), late[0] / (late[2] + 1)) << "red again after a rewind";
}

}  // namespace
}  // namespace arealight::test
