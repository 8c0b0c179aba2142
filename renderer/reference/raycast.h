// Ray casting shared by the CPU reference and the CPU pipeline: the scene's triangles in Embree,
// its textures as mip chains, the surface a primary ray meets (what the G-buffer holds for that
// pixel) and shadow rays, one at a time or as a stream.
#pragma once

#include <embree3/rtcore.h>

#include <cstdint>
#include <glm/glm.hpp>
#include <memory>
#include <vector>

#include "renderer/technique/camera.h"
#include "renderer/scene/scene.h"

namespace arealight {

// Rays through the pixels of a w x h image from `cam` (pixel (0, 0) is the top left corner).
struct PixelRays {
  PixelRays(const CameraMatrices& cam, int w, int h);
  // The ray through image point (px, py), in pixels from the top left corner.
  void ray(float px, float py, glm::vec3& org, glm::vec3& dir) const;
  glm::mat4 inverse_view_proj;
  int width, height;
};

// The G-buffer's values at one surface point.
struct SurfacePoint {
  glm::vec3 position{0.0f};
  glm::vec3 normal{0.0f};  // unit, turned towards the viewer on double-sided back faces
  glm::vec3 base_color{0.0f};
  float metallic = 0.0f;
  float roughness = 1.0f;
  glm::vec3 emission{0.0f};  // one-sided, like the VPLs that stand for it
  float dielectric_f0 = 0.04f;
};

// A scene at rest is one Embree geometry over all its triangles. A posed copy (Scene::motions) of
// more than `flat_rebuild_triangles` triangles is two levels: one BVH per group of primitives that
// move together (one per moving node, one for everything at rest), built over the rest positions,
// each placed by an instance carrying its motion. A frame that only moves nodes sets the
// instances' transforms and rebuilds the top level; a node that starts or stops moving rebuilds its
// group's BVH and the rest group's. A smaller posed copy is one geometry over its posed vertices,
// rebuilt whenever they move: there the rebuild costs less than the rays lose to two levels.
class RayScene {
 public:
  // What one group's instance and its Embree scene hold besides the BVH's nodes (an estimate:
  // Embree does not report it).
  static constexpr std::size_t kEmbreeBytesPerInstance = 4096;
  // Measured here (render_bench --moving, 256², 256 VPLs, 2 cores, loaded): one geometry rebuilt
  // every frame cost +8% at 11k triangles and +21-27% at 28k against +26-36% and +33% on two
  // levels, about the same at 47k, and +78-94% against +30-38% at 97k (docs/benchmarks.md).
  static constexpr std::size_t kFlatRebuildTriangles = 50000;

  // Builds the BVH and the textures' mips. Throws std::runtime_error if Embree fails.
  explicit RayScene(const Scene& scene, std::size_t flat_rebuild_triangles = kFlatRebuildTriangles);
  ~RayScene();
  RayScene(const RayScene&) = delete;
  RayScene& operator=(const RayScene&) = delete;

  // Rebuilds what changed since the last build (geometry version, texture versions): for a posed
  // copy of the same shape, only the groups whose primitives changed and the top level.
  void sync(const Scene& scene);

  // The first surface along pixel (px, py)'s ray that the GPU's rasteriser would draw (single-sided
  // back faces are stepped through); texture filtering follows the footprint of one pixel. False:
  // the ray leaves the scene.
  bool primary(const Scene& scene, const PixelRays& rays, float px, float py,
               SurfacePoint& out) const;
  // Up to eight pixels' primary rays as one coherent packet (rtcIntersect8): the same surfaces as
  // primary() gives each; hit[i] false where pixel i's ray leaves the scene.
  void primary8(const Scene& scene, const PixelRays& rays, const float* px, const float* py, int n,
                SurfacePoint* out, bool* hit) const;

  // True when something lies on the segment org + t dir, 0 < t < tfar (dir unit).
  bool occluded(glm::vec3 org, glm::vec3 dir, float tfar) const;
  // A stream of shadow rays (rtcOccluded1M): a ray whose tfar comes back negative is blocked.
  void occluded(RTCRay* rays, unsigned count) const;

  // A length small against the scene (offsets that stop a surface shadowing itself).
  float epsilon() const { return eps_; }
  // Bytes it holds besides Embree's BVHs: the textures' mips, the triangle maps and the groups'
  // index buffers (the rest positions belong to the posed copy: ScenePoser::bytes).
  std::size_t bytes() const;
  // The BVHs it holds now (one for a scene at rest, one per group for a posed copy), and how many
  // it has built since it was made, top levels of instances aside (tests).
  std::size_t bvh_count() const;
  std::size_t bvh_builds() const { return bvh_builds_; }

 private:
  struct Mips;
  struct Group;
  struct GroupKey;
  static std::vector<GroupKey> group_keys(const Scene& scene);
  // The triangles' BVHs: built, or synced to the scene's new pose.
  void sync_geometry(const Scene& scene);
  std::size_t geometry_bytes() const;
  // One geometry over every triangle, sharing the scene's arrays.
  void build_geometry(const Scene& scene);
  // A triangle geometry over shared arrays (`positions`: float3 every `stride` bytes; `corners`:
  // three indices a triangle), with the alpha-mask filter where the scene has masks, attached to
  // `into` (not committed).
  void attach_triangles(RTCScene into, const void* positions, std::size_t stride,
                        std::size_t vertex_count, const std::uint32_t* corners, std::size_t triangles);
  // Releases the BVHs (the top level first).
  void drop_geometry();
  // Triangle -> primitive, and the triangles no primitive owns.
  void map_triangles(const Scene& scene);
  // The groups of a posed copy: their BVHs (kept where a group holds the same primitives as
  // before) and the top level of instances.
  void build_groups(const Scene& scene, std::vector<GroupKey> keys);
  void build_group_bvh(const Scene& scene, Group& g);
  void build_top_level();
  // The scene triangle of a hit: its instance's group's triangle, or the flat geometry's.
  std::uint32_t triangle(unsigned instance, unsigned prim) const;
  // The G-buffer's values where pixel (px, py)'s ray (org, dir) meets triangle `tri` at
  // `distance`, barycentrics (u, v); false on a single-sided back face (the rasteriser culls it).
  bool surface_at(const Scene& scene, const PixelRays& rays, float px, float py, glm::vec3 org,
                  glm::vec3 dir, float distance, std::uint32_t tri, float u, float v,
                  SurfacePoint& out) const;
  bool masked_out(std::uint32_t tri, float u, float v) const;
  static void mask_filter(const RTCFilterFunctionNArguments* args);
  RTCDevice device_ = nullptr;
  RTCScene scene_ = nullptr;  // the flat geometry, or the top level of instances
  std::vector<int> prim_of_;  // triangle -> primitive
  std::vector<std::uint32_t> loose_;  // triangles no primitive owns (they stay at rest)
  bool instanced_ = false;
  std::size_t flat_rebuild_triangles_ = kFlatRebuildTriangles;
  std::vector<std::unique_ptr<Group>> groups_;  // instanced: instance i places groups_[i]
  std::shared_ptr<const std::vector<glm::vec3>> rest_;  // the posed copy's rest positions
  std::size_t bvh_builds_ = 0;
  std::vector<std::unique_ptr<Mips>> mips_;
  std::vector<std::uint64_t> texture_versions_;
  std::uint64_t geometry_version_ = 0;
  // Embree reads the scene's own arrays: a scene whose arrays moved is rebuilt too.
  const void* vertices_ = nullptr;
  const void* indices_ = nullptr;
  std::size_t vertex_count_ = 0, index_count_ = 0;
  float eps_ = 1e-4f;
  // Alpha-masked materials (the scene's has_alpha_mask() at the last build): an Embree filter
  // drops hits where the alpha is under the cutoff; it reads the scene last given to sync().
  bool masks_ = false;
  const Scene* mask_scene_ = nullptr;
};

// A ray for rtcOccluded1M from org towards dir (unit), over (0, tfar).
inline RTCRay shadow_ray(glm::vec3 org, glm::vec3 dir, float tfar) {
  RTCRay r{};
  r.org_x = org.x;
  r.org_y = org.y;
  r.org_z = org.z;
  r.dir_x = dir.x;
  r.dir_y = dir.y;
  r.dir_z = dir.z;
  r.tnear = 0.0f;
  r.tfar = tfar;
  r.mask = 0xFFFFFFFFu;
  return r;
}

}  // namespace arealight
