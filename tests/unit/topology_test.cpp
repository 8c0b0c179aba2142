#include <gtest/gtest.h>

#include "renderer/scene/build.h"
#include "renderer/scene/topology.h"

namespace arealight {
namespace {

TEST(Topology, ClosedBoxAndSphereAreSolidOpenQuadsAreNot) {
  Scene s;
  const int m = add_material(s, "m", glm::vec3(0.5f), 1.0f);
  add_quad(s, "floor", m, {-1, 0, 1}, {1, 0, 1}, {1, 0, -1}, {-1, 0, -1});
  add_box(s, "box", m, {0, 0}, {0.2f, 0.2f}, 0.5f, 10.0f);
  add_sphere(s, "ball", m, {0.5f, 0.3f, 0.0f}, 0.2f, 6);
  s.finalize();
  const std::vector<std::uint32_t> solid = closed_surface_indices(s);
  // Every triangle of the box and the sphere, none of the floor.
  EXPECT_EQ(solid.size(), s.primitives[1].index_count + s.primitives[2].index_count);
  for (std::uint32_t i : solid) EXPECT_GE(i, 4u) << "a floor vertex is in the solid set";
}

TEST(Topology, BoxWithAFaceMissingIsOpen) {
  Scene s;
  const int m = add_material(s, "m", glm::vec3(0.5f), 1.0f);
  add_box(s, "box", m, {0, 0}, {0.2f, 0.2f}, 0.5f, 0.0f);
  s.primitives[0].index_count -= 6;  // drop the bottom face
  EXPECT_TRUE(closed_surface_indices(s).empty());
}

TEST(Topology, PrimitivesOfOneNodeCloseTogether) {
  Scene s;
  const int m = add_material(s, "m", glm::vec3(0.5f), 1.0f);
  add_box(s, "box", m, {0, 0}, {0.2f, 0.2f}, 0.5f, 0.0f);
  // Split the box into two primitives of the same node: closed only as a pair.
  Primitive second = s.primitives[0];
  s.primitives[0].index_count = 18;
  second.first_index += 18;
  second.index_count = 18;
  s.primitives[0].node = second.node = 3;
  s.primitives.push_back(second);
  EXPECT_EQ(closed_surface_indices(s).size(), 36u);
  s.primitives[1].node = 4;
  EXPECT_TRUE(closed_surface_indices(s).empty());
}

TEST(SphereField, HoldsAboutTheAskedTriangles) {
  for (int target : {10000, 100000}) {
    const Scene s = make_sphere_field(target);
    const double tris = double(s.triangle_count());
    EXPECT_GT(tris, 0.6 * target) << target;
    EXPECT_LT(tris, 1.4 * target) << target;
  }
}

}  // namespace
}  // namespace arealight
