// The built-in demo scene, made in code: a Cornell-style room, two boxes and a large textured quad
// light (a "video screen" showing a colourful test pattern), with a default camera.
#pragma once

#include "renderer/scene/scene.h"

namespace arealight {

Scene make_demo_scene();
// The screen's test pattern (colour bars over a gradient), RGBA8 sRGB, size x size.
Image make_test_pattern(int size = 256);

}  // namespace arealight
