// The passes' one shape: binding points from one table, stages timed by their names, debug views
// as named outputs shown by one blit.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "gl/gl_fixture.h"
#include "renderer/gl/program.h"
#include "renderer/gl/bindings.h"
#include "renderer/passes/pass.h"
#include "renderer/scene/demo.h"
#include "renderer/stages.h"

namespace arealight {
namespace {

class PassesTest : public testing::GlTest {};

GLint sampler_unit(const gl::Program& p, const char* name) {
  GLint unit = -1;
  const GLint loc = p.uniform(name);
  EXPECT_GE(loc, 0) << name << " is not an active uniform";
  if (loc >= 0) glGetUniformiv(p.id(), loc, &unit);
  return unit;
}

GLint storage_binding(const gl::Program& p, const char* block) {
  const GLuint index = glGetProgramResourceIndex(p.id(), GL_SHADER_STORAGE_BLOCK, block);
  EXPECT_NE(index, GL_INVALID_INDEX) << block;
  const GLenum prop = GL_BUFFER_BINDING;
  GLint binding = -1;
  glGetProgramResourceiv(p.id(), GL_SHADER_STORAGE_BLOCK, index, 1, &prop, 1, nullptr, &binding);
  return binding;
}

TEST_F(PassesTest, ShadersBindWhereTheTableSays) {
  gl::ProgramCache programs;
  // Units that differ from their neighbours' in the table, so a shader left on a literal number
  // or on another name would show.
  const gl::Program& compose = programs.get({"fullscreen.vert", "compose.frag"});
  EXPECT_EQ(sampler_unit(compose, "u_irradiance"), bind::TEX_IRRADIANCE);
  EXPECT_EQ(sampler_unit(compose, "u_specular"), bind::TEX_SPECULAR);
  EXPECT_EQ(sampler_unit(compose, "u_emission"), bind::TEX_EMISSION);
  const gl::Program& upsample = programs.get({"fullscreen.vert", "upsample.frag"});
  EXPECT_EQ(sampler_unit(upsample, "u_up_irradiance"), bind::TEX_UPSAMPLED_IRRADIANCE);
  EXPECT_EQ(sampler_unit(upsample, "u_marks"), bind::TEX_MARKS);
  EXPECT_EQ(sampler_unit(upsample, "u_normal_max"), bind::TEX_NORMAL_MAX);
  const gl::Program& view = programs.get({"fullscreen.vert", "view.frag"}, {"SHOW_VISIBILITY"});
  EXPECT_EQ(sampler_unit(view, "u_view"), bind::TEX_VIEW);
  EXPECT_EQ(sampler_unit(view, "u_view_second"), bind::TEX_VIEW_SECOND);
  const gl::Program& gather =
      programs.get({"fullscreen.vert", "gather.frag"}, {"VISIBILITY", "VOXEL_WORLD", "MARCH_DDA"});
  EXPECT_EQ(sampler_unit(gather, "u_voxels"), bind::TEX_VOXELS);
  EXPECT_EQ(sampler_unit(gather, "u_occupancy"), bind::TEX_OCCUPANCY);
  EXPECT_EQ(storage_binding(gather, "Vpls"), bind::SSBO_VPLS);
  const gl::Program& compute_gather =
      programs.get({"gather.comp"}, {"VISIBILITY", "VOXEL_WORLD", "MARCH_DDA"});
  EXPECT_EQ(sampler_unit(compute_gather, "u_specular_out"), bind::IMG_GATHERED_SPECULAR);
  EXPECT_EQ(sampler_unit(compute_gather, "u_voxels"), bind::TEX_VOXELS);
  EXPECT_EQ(storage_binding(compute_gather, "Vpls"), bind::SSBO_VPLS);
  EXPECT_EQ(storage_binding(compute_gather, "MarkedTexels"), bind::SSBO_MARKED_TEXELS);
  EXPECT_EQ(storage_binding(compute_gather, "MarkedCounts"), bind::SSBO_MARKED_COUNTS);
  const gl::Program& refine = programs.get({"fullscreen.vert", "refine.frag"}, {"MARKED_LIST"});
  EXPECT_EQ(storage_binding(refine, "MarkedTexels"), bind::SSBO_MARKED_TEXELS);
  EXPECT_EQ(storage_binding(refine, "MarkedCounts"), bind::SSBO_MARKED_COUNTS);
  const gl::Program& reduce = programs.get({"discontinuity_reduce.comp"});
  EXPECT_EQ(sampler_unit(reduce, "u_marks_out"), bind::IMG_MARKS_OUT);
  EXPECT_EQ(sampler_unit(reduce, "u_nmax_in"), bind::IMG_NORMAL_MAX_IN);
  const gl::Program& range = programs.get({"depth_range.comp"});
  EXPECT_EQ(storage_binding(range, "SliceRange"), bind::SSBO_SLICE_RANGE);
}

TEST_F(PassesTest, FindOutputTakesTheLatestOfAName) {
  const NamedOutputs outputs = {
      {"irradiance", 1, 8, 8}, {"marks", 2, 8, 8}, {"irradiance", 3, 16, 8}};
  ASSERT_NE(find_output(outputs, "irradiance"), nullptr);
  EXPECT_EQ(find_output(outputs, "irradiance")->texture, 3u);
  EXPECT_EQ(find_output(outputs, "marks")->texture, 2u);
  EXPECT_EQ(find_output(outputs, "albedo"), nullptr);
}

TEST_F(PassesTest, AFrameIsTimedByItsStagesNamesInOrder) {
  const Scene s = make_demo_scene();
  RenderSettings rs = testing::small_settings(48, 16);
  rs.voxel_res = 32;
  rs.samples = 2;  // stages run per sample are reported once
  std::vector<std::string> names;
  for (const StageTiming& t : pipeline().render(s, s.cameras[0], rs).timings)
    names.push_back(t.name);
  // The final image upsamples inside compose: no upsample stage (ComposeTest has the views').
  const std::vector<std::string> multires = {stage::light_samples, stage::gbuffer, stage::voxelize,
                                             stage::discontinuity, stage::refine,  stage::gather,
                                             stage::compose,       stage::readback};
  EXPECT_EQ(names, multires);

  rs.mode = RenderMode::full;
  rs.visibility = Visibility::none;
  names.clear();
  for (const StageTiming& t : pipeline().render(s, s.cameras[0], rs).timings)
    names.push_back(t.name);
  const std::vector<std::string> full = {stage::light_samples, stage::gbuffer, stage::gather,
                                         stage::compose, stage::readback};
  EXPECT_EQ(names, full);
}

TEST_F(PassesTest, EveryDebugViewIsShown) {
  const Scene s = make_demo_scene();
  RenderSettings rs = testing::small_settings(48, 16);
  rs.height = 32;
  rs.coarsest_texels = 4;  // levels 0 to 3 at this size
  rs.visibility = Visibility::none;
  const Frame final_frame = pipeline().render(s, s.cameras[0], rs);
  for (const std::string& name : view_names()) {
    ASSERT_TRUE(parse(name, rs.view));
    const Frame f = pipeline().render(s, s.cameras[0], rs);
    EXPECT_EQ(f.image.height, 32) << name;
    if (rs.view == View::refinement) {
      EXPECT_GT(f.image.width, 48) << "the flattened buffer";
    } else {
      EXPECT_EQ(f.image.width, 48) << name;
    }
    if (rs.view != View::final) {
      EXPECT_NE(f.image.rgba8, final_frame.image.rgba8) << name;
    }
  }
  // A full-resolution frame has no refinement: that view shows the final image.
  rs.mode = RenderMode::full;
  rs.view = View::final;
  const Frame full_final = pipeline().render(s, s.cameras[0], rs);
  rs.view = View::refinement;
  EXPECT_EQ(pipeline().render(s, s.cameras[0], rs).image.rgba8, full_final.image.rgba8);
}

}  // namespace
}  // namespace arealight
