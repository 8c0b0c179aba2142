// The multiresolution passes' GL side of the flattened buffer's layout (renderer/technique/
// multires_layout.h holds the layout itself).
#pragma once

#include "renderer/gl/objects.h"
#include "renderer/technique/multires_layout.h"

namespace arealight {

// Binds the layout uniforms of shaders/multires.glsl on the current program.
void set_layout_uniforms(unsigned program, const MultiresLayout& layout);

// Points the viewport and `program`'s u_level at level L of the flattened buffer (the per-level
// draws of refine, gather and upsample).
void select_level(unsigned program, const MultiresLayout& layout, int L);

}  // namespace arealight
