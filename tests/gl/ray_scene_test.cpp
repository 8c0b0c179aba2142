// Moving geometry in the CPU ray casting (renderer/reference/raycast.*): a posed copy is two
// levels, one BVH per group of primitives that move together, built at rest and placed by an
// instance. It finds the surfaces one geometry over the posed vertices finds; moving a node
// rebuilds no BVH; and it renders as a RayScene built afresh from the same posed copy.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <vector>

#include "gl/gl_fixture.h"
#include "gl/pixel_packets.h"
#include "renderer/cpu/cpu_pipeline.h"
#include "renderer/reference/raycast.h"
#include "renderer/scene/build.h"
#include "renderer/scene/demo.h"
#include "renderer/scene/pose.h"

namespace arealight {
namespace {

using testing::look_at;

// The demo's room with a field of spheres (about 3000 triangles) on a node of their own, and an
// alpha-masked quad on that node (its vertex alphas mask one half) in front of them, so hits on a
// moving group go through the mask filter. The demo's own box keeps its animation.
Scene field_on_a_node(int& node) {
  Scene s = make_sphere_field(3000);
  Node spheres;
  spheres.name = "spheres";
  s.nodes.push_back(spheres);
  node = int(s.nodes.size()) - 1;
  for (Primitive& p : s.primitives)
    if (p.name.rfind("sphere_", 0) == 0) p.node = node;
  const int blue = add_material(s, "masked", {0.1f, 0.2f, 0.9f}, 0.8f);
  s.materials[std::size_t(blue)].alpha_mask = true;
  s.materials[std::size_t(blue)].double_sided = true;
  const std::size_t first = s.vertices.size();
  add_quad(s, "masked_quad", blue, {-0.5f, 0.05f, 0.4f}, {0.5f, 0.05f, 0.4f}, {0.5f, 0.5f, 0.4f},
           {-0.5f, 0.5f, 0.4f});
  s.vertices[first].color.a = s.vertices[first + 3].color.a = 0.0f;  // the left half is a hole
  s.primitives.back().node = node;
  s.finalize();
  ++s.geometry_version;
  return s;
}

// Places `node` by a turn about +Y and a slide along x.
void place(Scene& s, int node, float x, float degrees) {
  NodeTransform t;
  t.translation = {x, 0.0f, 0.0f};
  t.rotation = glm::angleAxis(glm::radians(degrees), glm::vec3(0.0f, 1.0f, 0.0f));
  s.nodes[std::size_t(node)].placed = t;
}

// `posed` as a scene at rest: the same vertices, without the rest pose and motions.
Scene flattened(const Scene& posed) {
  Scene flat = posed;
  flat.rest_positions.reset();
  flat.motions.clear();
  return flat;
}

struct Hits {
  std::vector<bool> hit;
  std::vector<SurfacePoint> at;
  std::vector<float> shadow_tfar;  // per pixel, a shadow ray to the room's lamp (tfar < 0: blocked)
};

// Primary rays over a w x h image (single rays, or packets of eight), and from every surface they
// meet a shadow ray towards a point under the ceiling, as one occlusion stream.
Hits cast(const RayScene& rs, const Scene& s, const Camera& cam, int w, int h, bool packets) {
  const PixelRays rays(camera_matrices(cam, s.bounds, float(w) / float(h)), w, h);
  Hits out;
  out.hit.assign(std::size_t(w) * std::size_t(h), false);
  out.at.resize(out.hit.size());
  for (const testing::PixelPacket& p : testing::pixel_packets(w, h)) {
    SurfacePoint got[8];
    bool hit[8];
    if (packets) {
      rs.primary8(s, rays, p.px, p.py, p.n, got, hit);
    } else {
      for (int i = 0; i < p.n; ++i) hit[i] = rs.primary(s, rays, p.px[i], p.py[i], got[i]);
    }
    for (int i = 0; i < p.n; ++i) {
      out.hit[std::size_t(p.y) * std::size_t(w) + std::size_t(p.x0 + i)] = hit[i];
      out.at[std::size_t(p.y) * std::size_t(w) + std::size_t(p.x0 + i)] = got[i];
    }
  }
  const glm::vec3 lamp(0.0f, s.bounds.max.y - 0.05f, 0.0f);
  std::vector<RTCRay> stream;
  for (std::size_t i = 0; i < out.hit.size(); ++i) {
    if (!out.hit[i]) continue;
    const glm::vec3 o = out.at[i].position + out.at[i].normal * (4.0f * rs.epsilon());
    const float reach = glm::length(lamp - o);
    stream.push_back(shadow_ray(o, (lamp - o) / reach, reach * 0.999f));
  }
  rs.occluded(stream.data(), unsigned(stream.size()));
  for (const RTCRay& r : stream) out.shadow_tfar.push_back(r.tfar);
  return out;
}

bool same_point(const SurfacePoint& a, const SurfacePoint& b) {
  return a.position == b.position && a.normal == b.normal && a.base_color == b.base_color &&
         a.metallic == b.metallic && a.roughness == b.roughness && a.emission == b.emission;
}

// Every pixel's hit and surface, and every shadow ray's answer, the same bit for bit.
void expect_same_hits(const Hits& a, const Hits& b, const char* what) {
  ASSERT_EQ(a.hit, b.hit) << what;
  int differ = 0;
  for (std::size_t i = 0; i < a.hit.size(); ++i)
    differ += a.hit[i] && !same_point(a.at[i], b.at[i]);
  EXPECT_EQ(differ, 0) << what << ": surfaces";
  ASSERT_EQ(a.shadow_tfar.size(), b.shadow_tfar.size()) << what;
  int blocked = 0;
  for (std::size_t i = 0; i < a.shadow_tfar.size(); ++i)
    blocked += (a.shadow_tfar[i] < 0.0f) != (b.shadow_tfar[i] < 0.0f);
  EXPECT_EQ(blocked, 0) << what << ": shadow rays";
}

// The same pixels hit, on surfaces that agree to a millionth of the scene's size `scale`, normals
// to 1e-4 (as CpuKernels.RayPacketsFindTheSurfacesOfSingleRays holds packets to single rays).
void expect_close_hits(const Hits& a, const Hits& b, float scale, const char* what) {
  ASSERT_EQ(a.hit, b.hit) << what;
  for (std::size_t i = 0; i < a.hit.size(); ++i) {
    if (!a.hit[i]) continue;
    const SurfacePoint &p = a.at[i], &q = b.at[i];
    EXPECT_LT(glm::length(p.position - q.position), 1e-6f * scale) << what << ", pixel " << i;
    EXPECT_LT(glm::length(p.normal - q.normal), 1e-4f) << what << ", pixel " << i;
    EXPECT_LT(glm::length(p.base_color - q.base_color), 1e-5f) << what << ", pixel " << i;
    EXPECT_EQ(p.roughness, q.roughness) << what << ", pixel " << i;
  }
}

Camera field_camera() { return look_at({0.0f, 0.9f, 1.9f}, {0.0f, 0.2f, 0.0f}, 55.0f); }

TEST(RaycastTest, APosedCopyFindsTheSurfacesOfOneGeometryOverItsPosedVertices) {
  int node = -1;
  Scene s = field_on_a_node(node);
  place(s, node, 0.15f, 25.0f);
  ScenePoser poser;
  const Scene& posed = poser.pose(s, 3.0);  // the demo's box moved too
  ASSERT_NE(&posed, &s);
  ASSERT_TRUE(posed.rest_positions);
  const Scene flat_scene = flattened(posed);
  const RayScene instanced(posed, 0), flat(flat_scene);
  EXPECT_EQ(instanced.bvh_count(), 3u) << "the rest, the spheres' node, the demo's box";
  EXPECT_EQ(flat.bvh_count(), 1u);
  const int w = 96, h = 96;
  const Hits a = cast(instanced, posed, field_camera(), w, h, false);
  const Hits b = cast(flat, flat_scene, field_camera(), w, h, false);
  // The ray meets a moved triangle in its instance's space, not in the world's: distances and
  // barycentrics differ in their last bits (more at grazing angles: interpolated normals by up to
  // 5e-5 here), so the surfaces agree to a millionth of the scene,
  // and a shadow ray grazing an edge may (one in a thousand at most) answer the other way.
  expect_close_hits(a, b, glm::length(posed.bounds.extent()), "one geometry");
  int differ = 0, blocked = 0;
  for (std::size_t i = 0; i < a.shadow_tfar.size(); ++i) {
    differ += (a.shadow_tfar[i] < 0.0f) != (b.shadow_tfar[i] < 0.0f);
    blocked += a.shadow_tfar[i] < 0.0f;
  }
  EXPECT_LE(differ, int(a.shadow_tfar.size() / 1000)) << "shadow rays";
  EXPECT_GT(blocked, 100);
  EXPECT_LT(blocked, int(a.shadow_tfar.size()) - 100);
  int masked_quad = 0, hits = 0;
  for (std::size_t i = 0; i < a.hit.size(); ++i) {
    hits += a.hit[i];
    masked_quad += a.hit[i] && a.at[i].base_color == glm::vec3(0.1f, 0.2f, 0.9f);
  }
  EXPECT_GT(masked_quad, 200) << "the masked quad's solid half is seen";
  EXPECT_LT(masked_quad, hits / 4) << "its masked half is not";
  // The packets find what the single rays find, on two levels as on one (as close as on one).
  expect_close_hits(cast(instanced, posed, field_camera(), w, h, true), a,
                    glm::length(posed.bounds.extent()), "packets");
}

TEST(RaycastTest, MovingANodeRebuildsNoBvhAndStartingToMoveRebuildsItsGroupAndTheRest) {
  int node = -1;
  Scene s = field_on_a_node(node);
  s.animations.clear();  // the demo's box holds still until it is placed below
  int box = -1;
  for (std::size_t n = 0; n < s.nodes.size(); ++n)
    if (s.nodes[n].name == "moving_box") box = int(n);
  ASSERT_GE(box, 0);
  const Camera cam = field_camera();
  RayScene kept(s, 0);  // two levels however few the triangles
  EXPECT_EQ(kept.bvh_builds(), 1u);
  ScenePoser poser;
  auto check = [&](const char* what) {
    const Scene& posed = poser.pose(s, 0.0);
    kept.sync(posed);
    const RayScene fresh(posed, 0);
    expect_same_hits(cast(kept, posed, cam, 64, 64, false), cast(fresh, posed, cam, 64, 64, false),
                     what);
    return kept.bvh_builds();
  };
  place(s, node, 0.1f, 10.0f);
  EXPECT_EQ(check("the spheres placed"), 3u) << "the rest group and the spheres' group";
  for (float x : {0.12f, -0.05f, 0.3f}) {
    place(s, node, x, 40.0f * x);
    EXPECT_EQ(check("the spheres moved"), 3u) << "x = " << x << ": only the top level";
  }
  EXPECT_EQ(kept.bvh_count(), 2u);
  s.nodes[std::size_t(box)].placed = NodeTransform{{0.0f, 0.2f, 0.0f}};
  EXPECT_EQ(check("the box placed"), 5u) << "the box's group and the rest, the spheres' kept";
  EXPECT_EQ(kept.bvh_count(), 3u);
  s.nodes[std::size_t(node)].placed.reset();
  EXPECT_EQ(check("the spheres at rest"), 6u) << "only the rest group, which takes them back";
  EXPECT_EQ(kept.bvh_count(), 2u);
  s.nodes[std::size_t(box)].placed.reset();
  ASSERT_EQ(&poser.pose(s, 0.0), &s) << "nothing moved: the scene itself";
  kept.sync(s);
  EXPECT_EQ(kept.bvh_builds(), 7u) << "one geometry again";
  EXPECT_EQ(kept.bvh_count(), 1u);
  expect_same_hits(cast(kept, s, cam, 64, 64, false), cast(RayScene(s), s, cam, 64, 64, false),
                   "at rest");
}

TEST(RaycastTest, ASmallPosedCopyIsOneGeometryRebuiltWhenItMoves) {
  int node = -1;
  Scene s = field_on_a_node(node);
  s.animations.clear();
  ASSERT_LE(s.triangle_count(), RayScene::kFlatRebuildTriangles);
  const Camera cam = field_camera();
  RayScene kept(s);
  ScenePoser poser;
  std::size_t builds = kept.bvh_builds();
  for (float x : {0.1f, 0.12f, -0.05f}) {
    place(s, node, x, 40.0f * x);
    const Scene& posed = poser.pose(s, 0.0);
    ASSERT_TRUE(posed.rest_positions);
    kept.sync(posed);
    EXPECT_EQ(kept.bvh_count(), 1u) << "x = " << x << ": one geometry over the posed vertices";
    EXPECT_EQ(kept.bvh_builds(), ++builds) << "x = " << x << ": rebuilt, as the vertices moved";
    const Scene flat_scene = flattened(posed);
    expect_same_hits(cast(kept, posed, cam, 64, 64, false), cast(RayScene(flat_scene), flat_scene, cam, 64, 64, false),
                     "one geometry");
  }
  // Above the bound the same copy is two levels: the rest and the spheres' node.
  RayScene large(poser.pose(s, 0.0), s.triangle_count() - 1);
  EXPECT_EQ(large.bvh_count(), 2u);
}

bool same_frame(const Frame& a, const Frame& b) {
  return a.image.rgba8 == b.image.rgba8 && a.radiance.rgba32f == b.radiance.rgba32f;
}

TEST(RaycastTest, TheCpuBackendRendersMovingGeometryAsARaySceneBuiltAfreshEachFrame) {
  RenderSettings rs = testing::small_settings(64, 64);
  rs.backend = Backend::cpu;
  // The demo's animation, frame by frame, on one cached copy as the daemon's render thread keeps
  // it, against a copy built for each frame: the same bytes.
  const Scene demo = make_demo_scene();
  ScenePoser poser;
  std::shared_ptr<RayScene> cache;
  int moved = 0;
  for (double t : {0.0, 1.0, 1.5, 4.0, 7.25, double(kDemoLoopSeconds)}) {
    const Scene& posed = poser.pose(demo, t);
    moved += &posed != &demo;
    const Frame kept = render_cpu(posed, demo.cameras[0], rs, &cache);
    const Frame fresh = render_cpu(posed, demo.cameras[0], rs);
    EXPECT_TRUE(same_frame(kept, fresh)) << "t = " << t;
  }
  EXPECT_EQ(moved, 4) << "the box is at rest at 0 and at the loop's end";
  // A placed node: the field's spheres, moved every frame.
  int node = -1;
  Scene s = field_on_a_node(node);
  s.animations.clear();
  std::shared_ptr<RayScene> field_cache;
  Frame previous;
  for (int i = 0; i < 4; ++i) {
    place(s, node, 0.05f * float(i + 1), 6.0f * float(i));
    const Scene& posed = poser.pose(s, 0.0);
      // Two levels, as a scene of more than RayScene::kFlatRebuildTriangles has.
    if (!field_cache) field_cache = std::make_shared<RayScene>(posed, 0);
    const Frame kept = render_cpu(posed, field_camera(), rs, &field_cache);
    std::shared_ptr<RayScene> fresh_copy = std::make_shared<RayScene>(posed, 0);
    const Frame fresh = render_cpu(posed, field_camera(), rs, &fresh_copy);
    EXPECT_TRUE(same_frame(kept, fresh)) << "placement " << i;
    if (i > 0) {
      EXPECT_FALSE(same_frame(kept, previous)) << "placement " << i << ": the spheres moved";
    }
    previous = kept;
  }
}

TEST(RaycastTest, BytesCountTheGroupsTriangleMapsAndIndices) {
  int node = -1;
  Scene s = field_on_a_node(node);
  place(s, node, 0.1f, 0.0f);
  ScenePoser poser;
  const Scene& posed = poser.pose(s, 0.0);
  const Scene flat_scene = flattened(posed);
  const RayScene instanced(posed, 0), flat(flat_scene);
  // Each triangle: its group's map entry and its three corners, besides the flat triangle map.
  EXPECT_GE(instanced.bytes(), flat.bytes() + posed.triangle_count() * 4 * sizeof(std::uint32_t));
  EXPECT_GE(cpu_scene_bytes(instanced, posed),
            instanced.bytes() + posed.triangle_count() * kEmbreeBytesPerTriangle);
}

}  // namespace
}  // namespace arealight
