// Building scenes in code (the demo scene, tests, generated benchmark scenes).
#pragma once

#include <string>

#include "renderer/scene/scene.h"

namespace arealight {

// Appends a material and returns its index.
int add_material(Scene& s, const std::string& name, glm::vec3 colour, float roughness,
                 float metallic = 0.0f);
// A quad with corners c0..c3 counter-clockwise seen from the side its normal faces; uv (0,1) at
// c0, (1,1) at c1, (1,0) at c2, (0,0) at c3.
void add_quad(Scene& s, const std::string& name, int material, glm::vec3 c0, glm::vec3 c1,
              glm::vec3 c2, glm::vec3 c3);
// A closed box standing on y = 0: centre (x, z), half sizes, height, rotation about +Y in degrees;
// one primitive whose six faces face outwards.
void add_box(Scene& s, const std::string& name, int material, glm::vec2 centre, glm::vec2 half,
             float height, float degrees);

}  // namespace arealight

namespace arealight {

// A closed UV sphere (one primitive): `rings` latitude bands, 2 x rings longitude segments.
void add_sphere(Scene& s, const std::string& name, int material, glm::vec3 centre, float radius,
                int rings);
// The demo room with a square field of spheres on its floor, tessellated so the scene holds about
// `target_triangles` triangles (benchmarks of voxelization against triangle count).
Scene make_sphere_field(int target_triangles);

}  // namespace arealight
