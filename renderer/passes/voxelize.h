// Voxelization: a coarse binary grid of the scene.
// Frustum grid (the paper's): depth slices as bits of RGBA32UI layers, filled by rasterising from
// the camera with a bitwise-OR logic op, every frame (it follows the camera). World grid: the
// scene's bounds, filled by rasterising each triangle along its dominant axis with atomic ORs, so
// it holds occluders outside the view; it depends on the geometry alone, so it is rebuilt only when
// the geometry (or an alpha-masked material's texture) changed since it was built, and of a posed
// scene whose nodes move, only the moving primitives are voxelized again over a kept copy of the
// others.
#pragma once

#include <memory>
#include <vector>
#include <glm/glm.hpp>

#include "renderer/gl/objects.h"
#include "renderer/passes/gbuffer.h"
#include "renderer/passes/pass.h"
#include "renderer/scene/scene.h"
#include "renderer/settings.h"
#include "renderer/stages.h"

namespace arealight {

class GpuScene;
struct CameraMatrices;
namespace gl {
class ProgramCache;
}

struct VoxelGrid {
  VoxelSpace space = VoxelSpace::frustum;
  int res = 0;
  gl::Texture texture;  // frustum: 2D array RGBA32UI (res/128 layers); world: 3D R32UI
  gl::Framebuffer fbo;
  // Frustum grid. Its depth range (near, far view depth: shaders/slices.glsl) is reduced on the
  // GPU into `slice_range`, two floats as bits, bound at SSBO_SLICE_RANGE.
  glm::mat4 view{1.0f}, view_proj{1.0f};
  gl::Buffer slice_range;
  float tan_half_fov = 1.0f;
  // World grid, and its occupancy pyramid: mip m of `occupancy` is level m + 1 (cells of
  // 2^(m+1) voxels on a side), down to cells of kOccupancyTop voxels' levels.
  glm::vec3 grid_min{0.0f}, grid_size{1.0f};
  gl::Texture occupancy;  // R8UI 3D
  int occupancy_levels = 0;
  // What the world grid was built from: the GpuScene (its identity, held weakly: a later copy at a
  // freed one's address is another scene), its geometry version, and the versions of the
  // alpha-masked materials' textures. Empty: nothing (rebuild).
  std::weak_ptr<const int> built_scene;
  std::uint64_t built_geometry = 0, built_masks = 0;
  int builds = 0;  // voxelizations run into this grid, either space (tests and benchmarks)
  // The world grid's compute path: the indices of the triangles it leaves to the rasteriser
  // (room for every triangle of the scene) and their indirect draw command.
  gl::Buffer large_indices, large_draw;
  std::size_t large_capacity = 0;
  // Their vertex array (Vertex records, `large_indices` as elements), made once; each build binds
  // the scene's vertex buffer for its draw and unbinds it after, so the grid holds no scene's
  // buffer alive.
  gl::VertexArray large_vao;
  // Compute passes that read the triangles through buffer textures (tests): the textures are made
  // for a pass and deleted after it, so that the grid holds no view of a scene's buffers (and the
  // context no texture whose parameters cannot be queried).
  int texel_passes = 0;
  // World grid of a posed scene (Scene::motions) whose primitives do not all move: the voxels of
  // the ones that held still, kept, so that a build copies them and voxelizes only the others.
  // `static_motions`: each primitive's motion when the last build recorded them (the copy holds
  // those still at theirs); `static_moving`: the primitives left out of the copy (moved since).
  // Valid for one GpuScene, shape (geometry_shape), voxel_res and grid placement.
  gl::Texture static_words;  // R32UI 3D, as `texture`
  bool static_built = false;
  std::weak_ptr<const int> static_scene;
  std::uint64_t static_shape = 0;
  int static_res = 0;
  glm::vec3 static_min{0.0f}, static_size{0.0f};
  std::vector<glm::mat4> static_motions;
  std::vector<bool> static_moving;
  int static_builds = 0;  // builds of `static_words` (tests)
  // World grid, per brick of 32^3 voxels (shaders/voxel_bricks.comp): 1 where the last build set
  // any voxel of it (all 1 after allocation: the pyramid's content is undefined), so the next
  // pyramid rewrites only those bricks and the ones it sets.
  gl::Buffer bricks;
  glm::ivec3 brick_counts{0};

  int layers() const { return (res + 127) / 128; }
  // World grid: its depth in R32UI words (32 voxels a word along z), and its bricks' along a side.
  int word_layers() const { return (res + 31) / 32; }
};

// What the frustum grid's depth range must hold besides the surfaces seen: the view depths of the
// VPLs, where every visibility segment ends.
struct DepthRange {
  float near = 1e30f, far = 0.0f;
  void add(float d) {
    near = d < near ? d : near;
    far = d > far ? d : far;
  }
};

// World grid: a triangle whose dominant-axis projection covers at most this many pixel centres is
// voxelized by a compute pass (one invocation per triangle) instead of the rasteriser, whose set-up
// cost per triangle dominates meshes of small triangles on llvmpipe. Measured: docs/benchmarks.md.
inline constexpr int kWorldComputePixels = 16;

// Builds the frame's voxel grid. `position` is the G-buffer's position texture (linear depth in
// alpha), for the frustum grid's depth range. A world grid already built from this scene's current
// geometry is kept, and a posed scene's still primitives' voxels (VoxelGrid::static_words) are,
// unless `reuse_world` is false.
struct VoxelizePass {
  static constexpr const char* name = stage::voxelize;
  struct Inputs {
    SceneDraw draw;
    float aspect = 1.0f;
    unsigned position = 0;
    DepthRange lights;
    VoxelSpace space = VoxelSpace::world;
    int res = 0;
    bool reuse_world = true;
    // World grid, a scene without alpha masks: triangles covering at most this many pixel centres
    // go through the compute path (0: every triangle is rasterised).
    int compute_pixels = kWorldComputePixels;
    // World grid: build the occupancy pyramid in one dispatch by bricks, only where voxels were or
    // are set (shaders/voxel_bricks.comp), at every voxel_res (a last brick may be partial). False:
    // level by level over the whole grid (shaders/voxel_mip.comp), the same bits: the reference
    // the tests hold it to.
    bool by_bricks = true;
    // The compute path reads the triangles through buffer textures (false: from storage blocks, as
    // it does anyway for buffers past GL_MAX_TEXTURE_BUFFER_SIZE texels; the same bits, slower on
    // llvmpipe: shaders/voxelize_world.comp).
    bool texel_reads = true;
  };
  VoxelGrid grid;  // the output: read through bind_voxel_grid (a 3D grid: no view shows it)

  void run(gl::ProgramCache& programs, const Inputs& in);
  NamedOutputs outputs() const { return {}; }
};

// Sets the uniforms of shaders/voxel.glsl on `program` and binds the grid at TEX_VOXELS (and
// TEX_OCCUPANCY, or the frustum grid's depth range at SSBO_SLICE_RANGE).
void bind_voxel_grid(unsigned program, const VoxelGrid& grid, int march_samples);

// The defines a program including voxel.glsl needs for this grid and march.
std::vector<std::string> voxel_defines(const VoxelGrid& grid, March march);

}  // namespace arealight
