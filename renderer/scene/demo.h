// The built-in demo scene, made in code: a Cornell-style room, two boxes, a small box that slides
// to and fro in front of a large textured quad light (a "video screen" showing a colourful test
// pattern; the moving box's shadow crosses the floor), with a default camera.
#pragma once

#include "renderer/scene/scene.h"

namespace arealight {

// How long the moving box takes to slide along the screen (back to front) and back; its
// animation loops.
constexpr float kDemoLoopSeconds = 12.0f;

Scene make_demo_scene();
// The screen's test pattern (colour bars over a gradient), RGBA8 sRGB, size x size.
Image make_test_pattern(int size = 256);

}  // namespace arealight
