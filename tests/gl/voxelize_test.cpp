// The world grid's compute path (shaders/voxelize_world.comp) against the rasterising path it
// stands in for: the same voxels, up to the rasteriser's own rounding at triangle edges. Its upkeep
// by bricks (shaders/voxel_bricks.comp) against the whole-grid clear and the level-by-level
// pyramid: the same bits, on every level, frame after frame of moving geometry.
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "gl/gl_fixture.h"
#include "renderer/gl/bindings.h"
#include "renderer/gl/gpu_scene.h"
#include "renderer/gl/program.h"
#include "renderer/passes/voxelize.h"
#include "renderer/scene/build.h"
#include "renderer/scene/demo.h"
#include "renderer/scene/pose.h"
#include "renderer/technique/camera.h"

namespace arealight {
namespace {

using testing::GlTest;

class VoxelizeTest : public GlTest {};

struct Built {
  std::vector<std::uint32_t> words;  // res x res x res/32, one bit a voxel
  std::size_t rasterised = 0;        // triangles the compute path left to the rasteriser
};

Built build_world_grid(gl::ProgramCache& programs, const Scene& scene, GpuScene& gpu, int res, int compute_pixels) {
  const CameraMatrices cam = camera_matrices(scene.cameras.empty() ? Camera{} : scene.cameras[0], scene.bounds, 1.0f);
  VoxelizePass pass;
  VoxelizePass::Inputs in{{scene, gpu, cam}, 1.0f, 0, {}, VoxelSpace::world, res, false, compute_pixels};
  pass.run(programs, in);
  glMemoryBarrier(GL_ALL_BARRIER_BITS);
  Built b;
  b.words.resize(std::size_t(res) * std::size_t(res) * std::size_t(res / 32));
  glGetTextureImage(pass.grid.texture.id(), 0, GL_RED_INTEGER, GL_UNSIGNED_INT, GLsizei(b.words.size() * 4),
                    b.words.data());
  if (pass.grid.large_draw) {
    std::uint32_t count = 0;
    glGetNamedBufferSubData(pass.grid.large_draw.id(), 0, 4, &count);
    b.rasterised = count / 3;
  } else {
    b.rasterised = scene.indices.size() / 3;
  }
  return b;
}

bool voxel(const Built& b, int res, int x, int y, int z) {
  if (x < 0 || y < 0 || z < 0 || x >= res || y >= res || z >= res) return false;
  const std::size_t w = (std::size_t(z >> 5) * std::size_t(res) + std::size_t(y)) * std::size_t(res) + std::size_t(x);
  return (b.words[w] >> (z & 31)) & 1u;
}

std::size_t count(const Built& b) {
  std::size_t n = 0;
  for (std::uint32_t w : b.words) n += std::size_t(std::popcount(w));
  return n;
}

// Voxels of `a` with no voxel of `b` in their 3x3x3 neighbourhood: holes (or strays) that the
// rasteriser's rounding at edges cannot explain.
std::size_t unexplained(const Built& a, const Built& b, int res) {
  std::size_t n = 0;
  for (int z = 0; z < res; ++z)
    for (int y = 0; y < res; ++y)
      for (int x = 0; x < res; ++x) {
        if (!voxel(a, res, x, y, z)) continue;
        bool near = false;
        for (int dz = -1; dz <= 1 && !near; ++dz)
          for (int dy = -1; dy <= 1 && !near; ++dy)
            for (int dx = -1; dx <= 1 && !near; ++dx) near = voxel(b, res, x + dx, y + dy, z + dz);
        n += near ? 0 : 1;
      }
  return n;
}

// The share of voxels set by one grid and not the other.
double differing(const Built& a, const Built& b) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < a.words.size(); ++i) n += std::size_t(std::popcount(a.words[i] ^ b.words[i]));
  return double(n) / double(std::max<std::size_t>(1, count(a)));
}

void expect_same_voxels(gl::ProgramCache& programs, const Scene& scene, int res, const std::string& what) {
  GpuScene gpu(scene);
  const Built raster = build_world_grid(programs, scene, gpu, res, 0);
  const std::size_t triangles = scene.indices.size() / 3;
  ASSERT_GT(count(raster), 100u) << what;
  // The default, and a bound that sends most of a room's faces through the compute path too (a
  // 64x64-pixel face stays within llvmpipe's loop limit).
  for (int pixels : {kWorldComputePixels, 4096}) {
    const Built hybrid = build_world_grid(programs, scene, gpu, res, pixels);
    SCOPED_TRACE(what + ", compute_pixels " + std::to_string(pixels));
    if (pixels == 4096) {
      EXPECT_LT(hybrid.rasterised, triangles / 2) << "the compute path voxelized too few";
    }
    // Rounding at edges moves a voxel by one at most, and rarely.
    EXPECT_EQ(unexplained(raster, hybrid, res), 0u) << "a hole where the rasteriser set a voxel";
    EXPECT_EQ(unexplained(hybrid, raster, res), 0u) << "a voxel where the rasteriser set none near";
    EXPECT_LT(differing(raster, hybrid), 0.01) << count(raster) << " voxels rasterised, " << count(hybrid);
  }
}

TEST_F(VoxelizeTest, TheComputePathSetsTheVoxelsTheRasteriserSets) {
  gl::ProgramCache programs;
  // Small triangles (spheres of about 100 triangles each) and the room's large walls.
  const Scene field = make_sphere_field(10000);
  expect_same_voxels(programs, field, 128, "sphere field");
  GpuScene gpu(field);
  const Built hybrid = build_world_grid(programs, field, gpu, 128, kWorldComputePixels);
  EXPECT_LT(hybrid.rasterised, field.indices.size() / 3 / 10) << "most of the field's triangles are small";
  EXPECT_GT(hybrid.rasterised, 0u) << "the walls are large: rasterised";
  expect_same_voxels(programs, make_demo_scene(), 128, "demo");
  expect_same_voxels(programs, testing::cornell_box(), 128, "Cornell box");
}

// The compute path's storage blocks and buffer textures sit where the binding table says
// (renderer/gl/bindings.h), in both ways of reading the triangles.
TEST_F(VoxelizeTest, TheComputePathBindsWhereTheTableSays) {
  gl::ProgramCache programs;
  auto expect_block = [](const gl::Program& p, const char* block, int point) {
    const GLuint index = glGetProgramResourceIndex(p.id(), GL_SHADER_STORAGE_BLOCK, block);
    ASSERT_NE(index, GL_INVALID_INDEX) << block;
    const GLenum prop = GL_BUFFER_BINDING;
    GLint binding = -1;
    glGetProgramResourceiv(p.id(), GL_SHADER_STORAGE_BLOCK, index, 1, &prop, 1, nullptr, &binding);
    EXPECT_EQ(binding, point) << block;
  };
  auto expect_unit = [](const gl::Program& p, const char* uniform, int unit) {
    const GLint location = glGetUniformLocation(p.id(), uniform);
    ASSERT_GE(location, 0) << uniform;
    GLint bound = -1;
    glGetUniformiv(p.id(), location, &bound);
    EXPECT_EQ(bound, unit) << uniform;
  };
  const gl::Program& texels = programs.get({"voxelize_world.comp"});
  const gl::Program& storage = programs.get({"voxelize_world.comp"}, {"VERTEX_STORAGE"});
  expect_unit(texels, "u_vertex_texels", bind::TEX_VOXEL_VERTICES);
  expect_unit(texels, "u_index_texels", bind::TEX_VOXEL_INDICES);
  expect_block(storage, "Vertices", bind::SSBO_VOXEL_VERTICES);
  expect_block(storage, "Indices", bind::SSBO_VOXEL_INDICES);
  for (const gl::Program* p : {&texels, &storage}) {
    expect_block(*p, "Large", bind::SSBO_VOXEL_LARGE);
    expect_block(*p, "Draw", bind::SSBO_VOXEL_DRAW);
    expect_unit(*p, "u_grid", bind::IMG_VOXEL_GRID);
  }
}

// An alpha-masked scene is rasterised whole: its holes need the texture per fragment.
TEST_F(VoxelizeTest, AnAlphaMaskedSceneIsRasterised) {
  gl::ProgramCache programs;
  Scene s = make_sphere_field(10000);
  ASSERT_FALSE(s.materials.empty());
  s.materials[0].alpha_mask = true;
  s.materials[0].alpha_cutoff = 0.5f;
  ASSERT_TRUE(s.has_alpha_mask());
  GpuScene gpu(s);
  const Built b = build_world_grid(programs, s, gpu, 64, kWorldComputePixels);
  EXPECT_EQ(b.rasterised, s.indices.size() / 3);
}


// The grid's words and every level of its occupancy pyramid, as read back.
struct GridBits {
  std::vector<std::uint32_t> words;
  std::vector<std::vector<std::uint8_t>> levels;
};

GridBits read_grid(const VoxelGrid& grid) {
  glMemoryBarrier(GL_ALL_BARRIER_BITS);
  GridBits g;
  const int res = grid.res, depth = (res + 31) / 32;
  g.words.resize(std::size_t(res) * std::size_t(res) * std::size_t(depth));
  glGetTextureImage(grid.texture.id(), 0, GL_RED_INTEGER, GL_UNSIGNED_INT, GLsizei(g.words.size() * 4),
                    g.words.data());
  glPixelStorei(GL_PACK_ALIGNMENT, 1);  // rows of one byte a cell, unpadded
  for (int m = 0; m < grid.occupancy_levels; ++m) {
    const std::size_t n = std::size_t(std::max(1, (res / 2) >> m));
    g.levels.emplace_back(n * n * n, std::uint8_t(7));  // not a cell value: a level left unread shows
    glGetTextureImage(grid.occupancy.id(), m, GL_RED_INTEGER, GL_UNSIGNED_BYTE, GLsizei(n * n * n),
                      g.levels.back().data());
  }
  glPixelStorei(GL_PACK_ALIGNMENT, 4);
  EXPECT_EQ(glGetError(), GLenum(GL_NO_ERROR));
  return g;
}

std::size_t set_cells(const std::vector<std::uint8_t>& level) {
  std::size_t n = 0;
  for (std::uint8_t c : level) n += c != 0;
  return n;
}

// Builds `pass`'s world grid from the scene's current geometry by bricks or by the whole-grid path.
// `texel_reads`: the compute path reads the triangles through buffer textures, or storage blocks.
// `reuse`: the pass may keep what it built (the grid of unchanged geometry, a posed scene's still
// primitives); else it builds the whole grid.
GridBits voxelize(gl::ProgramCache& programs, VoxelizePass& pass, const Scene& scene, GpuScene& gpu, int res,
                  bool by_bricks, bool texel_reads = true, bool reuse = false) {
  const CameraMatrices cam = camera_matrices(testing::first_camera(scene), scene.bounds, 1.0f);
  VoxelizePass::Inputs in{{scene, gpu, cam}, 1.0f, 0, {}, VoxelSpace::world, res, reuse, kWorldComputePixels,
                          by_bricks, texel_reads};
  pass.run(programs, in);
  return read_grid(pass.grid);
}

// The cells that differ between two reads of one level (every cell when their sizes differ), and
// where the first of them is, so that a failure says how much and where.
struct LevelDiff {
  std::size_t cells = 0;
  std::string first;
};

LevelDiff differing_cells(const std::vector<std::uint8_t>& bricks, const std::vector<std::uint8_t>& whole) {
  LevelDiff d;
  if (bricks.size() != whole.size()) {
    d.cells = std::max(bricks.size(), whole.size());
    d.first = "(the sizes differ)";
    return d;
  }
  const std::size_t n = std::size_t(std::llround(std::cbrt(double(whole.size()))));  // cells a side
  for (std::size_t i = 0; i < whole.size(); ++i) {
    if (bricks[i] == whole[i]) continue;
    if (d.cells++ == 0) {
      d.first = "(" + std::to_string(i % n) + ", " + std::to_string(i / n % n) + ", " + std::to_string(i / (n * n)) +
                ") of " + std::to_string(n) + " a side: " + std::to_string(bricks[i]) + " by bricks, " +
                std::to_string(whole[i]) + " level by level";
    }
  }
  return d;
}

void expect_same_bits(const GridBits& bricks, const GridBits& whole, const std::string& what) {
  SCOPED_TRACE(what);
  ASSERT_EQ(bricks.levels.size(), whole.levels.size());
  EXPECT_TRUE(bricks.words == whole.words) << "the grid's bits differ";
  for (std::size_t m = 0; m < whole.levels.size(); ++m) {
    EXPECT_GT(set_cells(whole.levels[m]), 0u) << "level " << m + 1;
    EXPECT_TRUE(std::all_of(whole.levels[m].begin(), whole.levels[m].end(), [](std::uint8_t c) { return c <= 1; }))
        << "level " << m + 1 << " holds cells that are neither 0 nor 1";
    const LevelDiff d = differing_cells(bricks.levels[m], whole.levels[m]);
    EXPECT_EQ(d.cells, 0u) << "occupancy level " << m + 1 << " differs, first at " << d.first;
  }
}


// The upkeep by bricks gives the whole-grid path's bits on every level, from a fresh grid (every
// brick marked), when rebuilt into its own last build and into a grid that last held another
// scene: at sizes that are multiples of the brick, and at sizes whose last brick is partial (100
// and 104, whose last brick is 4 and 8 voxels thick, 200, 72, 40; 16 and 17, under one brick; 33,
// a last brick of one voxel; 101 and 17, odd, whose level 1 already ends before the grid does),
// where the partial brick's stores past each level's end must be dropped.
TEST_F(VoxelizeTest, TheBrickUpkeepBuildsTheWholeGridsBits) {
  gl::ProgramCache programs;
  const std::pair<Scene, std::string> scenes[] = {{testing::wall_in_the_last_voxels(), "wall in the last voxels"},
                                                  {make_demo_scene(), "demo"},
                                                  {testing::cornell_box(), "Cornell box"},
                                                  {make_sphere_field(10000), "sphere field"}};
  VoxelizePass across;  // one grid through every scene: its vertex array follows the scene drawn
  for (const auto& [scene, name] : scenes) {
    GpuScene gpu(scene);
    for (int res : {128, 96, 64, 100, 104, 200, 72, 40, 16, 17, 33, 101}) {
      const std::string what = name + ", res " + std::to_string(res);
      VoxelizePass whole_pass, brick_pass;
      const GridBits whole = voxelize(programs, whole_pass, scene, gpu, res, false);
      ASSERT_FALSE(whole.levels.empty()) << what;
      expect_same_bits(voxelize(programs, brick_pass, scene, gpu, res, true), whole, what + ", fresh");
      expect_same_bits(voxelize(programs, brick_pass, scene, gpu, res, true), whole, what + ", rebuilt");
      // After a whole-grid build into the same grid, the bricks' marks are renewed.
      voxelize(programs, brick_pass, scene, gpu, res, false);
      expect_same_bits(voxelize(programs, brick_pass, scene, gpu, res, true), whole, what + ", after whole");
      if (res == 128) {
        expect_same_bits(voxelize(programs, across, scene, gpu, res, true), whole, what + ", after another scene");
      }
    }
  }
}

// Whether any voxel of the box [lo, hi) is set in `g` (`res` voxels a side).
bool any_voxel(const GridBits& g, int res, glm::ivec3 lo, glm::ivec3 hi) {
  for (int z = lo.z; z < hi.z; ++z)
    for (int y = lo.y; y < hi.y; ++y)
      for (int x = lo.x; x < hi.x; ++x) {
        const std::size_t w = (std::size_t(z >> 5) * std::size_t(res) + std::size_t(y)) * std::size_t(res) + std::size_t(x);
        if ((g.words[w] >> (z & 31)) & 1u) return true;
      }
  return false;
}

// The compute path reading its triangles through buffer textures sets the bits it sets reading
// them from storage blocks, on every level, for small triangles (the sphere fields), a room's
// large ones and the Cornell box; and a grid rebuilt into after either way keeps none of the
// other's bits.
TEST_F(VoxelizeTest, TheTexelReadsSetTheStorageReadsBits) {
  gl::ProgramCache programs;
  const std::pair<Scene, std::string> scenes[] = {{make_demo_scene(), "demo"},
                                                  {testing::cornell_box(), "Cornell box"},
                                                  {make_sphere_field(10000), "sphere field 10k"},
                                                  {make_sphere_field(100000), "sphere field 100k"}};
  for (const auto& [scene, name] : scenes) {
    GpuScene gpu(scene);
    for (int res : {128, 64}) {
      const std::string what = name + ", res " + std::to_string(res);
      VoxelizePass storage_pass, texel_pass;
      const GridBits storage = voxelize(programs, storage_pass, scene, gpu, res, true, false);
      EXPECT_EQ(storage_pass.grid.texel_passes, 0) << what << ": the storage reads read texels";
      const GridBits texels = voxelize(programs, texel_pass, scene, gpu, res, true, true);
      EXPECT_EQ(texel_pass.grid.texel_passes, 1) << what << ": the texel reads did not run";
      expect_same_bits(texels, storage, what);
      // The same grid, read the other way and back.
      expect_same_bits(voxelize(programs, texel_pass, scene, gpu, res, true, false), storage, what + ", then storage");
      expect_same_bits(voxelize(programs, texel_pass, scene, gpu, res, true, true), storage, what + ", then texels");
    }
  }
}

// The moving-geometry tests' frame: two posts 2 high at the corners (-2, -2) and (2, 2), which hold
// the grid's bounds still while boxes move between them; `white` is their material.
Scene two_posts(int& white) {
  Scene s;
  white = add_material(s, "white", {0.8f, 0.8f, 0.8f}, 1.0f);
  add_box(s, "post", white, {-2.0f, -2.0f}, {0.1f, 0.1f}, 2.0f, 0.0f);
  add_box(s, "post", white, {2.0f, 2.0f}, {0.1f, 0.1f}, 2.0f, 0.0f);
  return s;
}

// Moving geometry: a small box crosses an otherwise empty space (two posts at its corners hold
// the grid's bounds still), frame by frame, into bricks that held nothing and out of bricks it
// leaves empty; then into the grid's last brick along x and y (a partial one at 100 and 72, which
// held nothing), and back to its start. The grid kept and rebuilt by bricks equals a fresh
// whole-grid build of the same frame on every level: a clear that missed a word the last frame
// set, or the pyramid of a brick the box left kept stale, would differ.
TEST_F(VoxelizeTest, AMovedObjectLeavesNoStaleBits) {
  gl::ProgramCache programs;
  int white = -1;
  Scene s = two_posts(white);
  const std::size_t first = s.vertices.size();
  add_box(s, "mover", white, {0.0f, 0.0f}, {0.1f, 0.1f}, 0.2f, 0.0f);
  const std::size_t last = s.vertices.size();
  s.finalize();
  const Bounds still = s.bounds;
  GpuScene gpu(s);
  // At 128 a brick is about 1 x 0.5 x 1 here; at 100 and 72 the last brick is 4 and 8 voxels thick.
  for (int res : {128, 100, 72}) {
    VoxelizePass kept;
    GridBits before;
    for (int frame = 0; frame < 9; ++frame) {
      // Diagonally across, 0.45 a frame in x and z (a brick every two or three frames), and up; then
      // to the far end of x and y at the middle of z, then back to the start.
      const float t = frame < 7 ? float(frame) / 7.0f : 0.0f;
      const glm::vec3 at = frame == 7 ? glm::vec3(1.98f, 1.88f, 0.0f)
                                      : glm::vec3(-1.6f + 3.2f * t, 0.2f + 1.4f * t, -1.6f + 3.2f * t);
      glm::vec3 centre(0.0f);
      for (std::size_t v = first; v < last; ++v) centre += s.vertices[v].position / float(last - first);
      for (std::size_t v = first; v < last; ++v) s.vertices[v].position += at - centre;
      s.finalize();
      ASSERT_TRUE(s.bounds.min == still.min && s.bounds.max == still.max) << "the grid's placement holds";
      ++s.geometry_version;
      gpu.sync(s);
      const std::string what = "res " + std::to_string(res) + ", frame " + std::to_string(frame);
      VoxelizePass fresh;
      const GridBits whole = voxelize(programs, fresh, s, gpu, res, false);
      const GridBits bricks = voxelize(programs, kept, s, gpu, res, true);
      expect_same_bits(bricks, whole, what);
      // The kept grid's compute path reads its triangles through buffer textures; a fresh grid
      // reading them from storage blocks sets the same bits.
      VoxelizePass fresh_storage;
      expect_same_bits(bricks, voxelize(programs, fresh_storage, s, gpu, res, false, false), what + ", storage reads");
      if (frame > 0) {
        EXPECT_FALSE(whole.words == before.words) << what << ": the box did not move";
      }
      if (frame == 7) {  // the box is in the last brick along x and y, a middle one along z
        const int b = (res - 1) / 32 * 32;
        EXPECT_TRUE(any_voxel(whole, res, {b, b, res / 4}, {res, res, 3 * res / 4})) << what;
      }
      before = whole;
    }
  }
}

// A posed scene whose nodes move one by one: the posts stand still, one box moves from the second
// frame, another from the fifth (a primitive of the kept copy that starts moving). The grid built
// from the kept copy of the still primitives plus the moving ones equals a fresh whole build of
// the same frame on every level: a copy that kept a moved box's old voxels, or one that missed a
// still primitive, would differ. The copy is built twice: once the first box moves, again when
// the second does.
TEST_F(VoxelizeTest, TheStillPrimitivesKeptAndTheMovingOnesVoxelizedGiveTheWholeGridsBits) {
  gl::ProgramCache programs;
  int white = -1;
  Scene s = two_posts(white);
  add_box(s, "first", white, {-1.0f, 0.0f}, {0.1f, 0.1f}, 0.2f, 0.0f);
  const std::size_t first_box = s.primitives.size() - 1;
  add_box(s, "second", white, {1.0f, 0.0f}, {0.1f, 0.1f}, 0.2f, 0.0f);
  const std::size_t second_box = s.primitives.size() - 1;
  for (const char* name : {"first", "second"}) {
    Node n;
    n.name = name;
    s.nodes.push_back(n);
  }
  const int first_node = int(s.nodes.size()) - 2, second_node = int(s.nodes.size()) - 1;
  s.primitives[first_box].node = first_node;
  s.primitives[second_box].node = second_node;
  s.finalize();
  const Bounds still = s.bounds;
  GpuScene gpu(s);
  ScenePoser poser;
  const int res = 128;
  VoxelizePass kept;
  GridBits before;
  for (int frame = 0; frame < 8; ++frame) {
    const float t = float(frame) / 7.0f;
    if (frame >= 1) {
      NodeTransform at;
      at.translation = {2.0f * t, 1.0f * t, 0.5f * t};
      s.nodes[std::size_t(first_node)].placed = at;
    }
    if (frame >= 4) {
      NodeTransform at;
      at.translation = {-1.5f * t, 0.3f, -1.0f * t};
      s.nodes[std::size_t(second_node)].placed = at;
    }
    const Scene& posed = poser.pose(s, 0.0);
    ASSERT_TRUE(posed.bounds.min == still.min && posed.bounds.max == still.max) << "the grid's placement holds";
    ASSERT_EQ(posed.motions.empty(), frame == 0);
    gpu.sync(posed);
    const std::string what = "frame " + std::to_string(frame);
    VoxelizePass fresh;
    const GridBits whole = voxelize(programs, fresh, posed, gpu, res, false);
    const GridBits parts = voxelize(programs, kept, posed, gpu, res, true, true, true);
    expect_same_bits(parts, whole, what);
    if (frame > 0) {
      EXPECT_FALSE(whole.words == before.words) << what << ": nothing moved";
    }
    before = whole;
    EXPECT_EQ(kept.grid.static_builds, frame < 2 ? 0 : (frame < 4 ? 1 : 2)) << what;
  }
}

}  // namespace
}  // namespace arealight
