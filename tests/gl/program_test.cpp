// The program cache's programs: a stage that is missing or does not compile is an error naming it,
// and leaves no shader object behind.
#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

#include "gl/gl_fixture.h"
#include "renderer/gl/program.h"

namespace arealight {
namespace {

class ProgramTest : public testing::GlTest {};

// Shader names from `first` on that are still shader objects.
int live_shaders_from(GLuint first) {
  int n = 0;
  for (GLuint id = first; id < first + 64; ++id) n += glIsShader(id) ? 1 : 0;
  return n;
}

TEST_F(ProgramTest, AFailedProgramNamesItsStageAndLeaksNoShader) {
  const GLuint probe = glCreateShader(GL_VERTEX_SHADER);  // names after this one are new
  glDeleteShader(probe);
  try {
    gl::Program p({"fullscreen.vert", "no_such_stage.frag"}, {});
    FAIL() << "a missing stage built a program";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("no_such_stage.frag"), std::string::npos) << e.what();
  }
  try {
    // A define that turns every vec3 constructor into float(x, y, z) breaks the compile.
    gl::Program p({"fullscreen.vert", "compose.frag"}, {"vec3 float"});
    FAIL() << "a stage that cannot compile built a program";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("does not compile"), std::string::npos) << e.what();
  }
  EXPECT_EQ(live_shaders_from(probe), 0) << "the stages compiled before the failure were not deleted";
}

}  // namespace
}  // namespace arealight
