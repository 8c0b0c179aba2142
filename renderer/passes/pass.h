// The one shape of every stage in renderer/passes (after Falcor's render passes, smaller):
//   static constexpr const char* name   the stage's name (renderer/stages.h), which the pipeline
//                                       times it by
//   struct Inputs                       what it reads, handed in by the pipeline each frame
//   its outputs                         members the pass writes and keeps between frames;
//                                       outputs() names the textures among them
//   void run(gl::ProgramCache&, const Inputs&)
// A debug view is any named output of the frame, shown by one blit (passes/view.h).
#pragma once

#include <vector>

namespace arealight {

// A texture a pass wrote this frame, by name ("albedo", "marks", "gathered_irradiance", ...).
struct NamedOutput {
  const char* name = "";
  unsigned texture = 0;
  int width = 0, height = 0;
};
using NamedOutputs = std::vector<NamedOutput>;

// The texture of the output called `name` (the latest of that name), or none.
const NamedOutput* find_output(const NamedOutputs& outputs, const char* name);

}  // namespace arealight
