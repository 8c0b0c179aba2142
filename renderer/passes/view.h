// Debug views: a view is a named output of the frame (NamedOutput, passes/pass.h) shown by one
// blit (shaders/view.frag), encoded as the view's table row says (renderer/passes/view.cpp).
#pragma once

#include "renderer/passes/compose.h"
#include "renderer/passes/pass.h"
#include "renderer/settings.h"
#include "renderer/stages.h"

namespace arealight {

struct MultiresLayout;
namespace gl {
class ProgramCache;
}

struct ViewPass {
  static constexpr const char* name = stage::compose;  // a view is the frame's compose stage
  struct Inputs {
    View view = View::albedo;     // any view but final
    const NamedOutputs& outputs;  // what this frame's passes wrote; a missing output reads black
    int width = 0, height = 0;    // the frame's
    float exposure = 1.0f;
    float max_depth = 1.0f;                  // depth view
    const MultiresLayout* layout = nullptr;  // levels view (none: no level is shown)
  };
  ComposeTargets shown;  // outputs: radiance (final, irradiance and visibility views), display

  void run(gl::ProgramCache& programs, const Inputs& in);
  NamedOutputs outputs() const { return {}; }
};

}  // namespace arealight
