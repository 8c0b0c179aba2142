// Texture units, image units and shader storage bindings, in one table. C++ binds by these
// constants; the program cache defines the same names in every shader (`#define TEX_POSITION 0`),
// and the build checks the shaders with them (cmake/shaders.cmake reads this table). A unit may
// serve two roles only in programs that never use both.
#pragma once

#include <string>
#include <vector>

// clang-format off
#define AREALIGHT_BINDINGS(X)                                                                      \
  /* The G-buffer, read by the gather, compose, the views, the discontinuities, the visibility   \
     marks and the frustum grid's depth range. */                                                \
  X(TEX_POSITION, 0)                                                                               \
  X(TEX_NORMAL, 1)                                                                                 \
  X(TEX_ALBEDO, 2)                                                                                 \
  X(TEX_EMISSION, 3)                                                                               \
  /* A material's textures (gbuffer.frag; alpha_mask.glsl reads the base colour), and the light  \
     texture of vpl_radiance.comp. */                                                            \
  X(TEX_BASE_COLOR, 0)                                                                             \
  X(TEX_METALLIC_ROUGHNESS, 1)                                                                     \
  X(TEX_EMISSIVE, 2)                                                                               \
  X(TEX_NORMAL_MAP, 3)                                                                             \
  X(TEX_OCCLUSION, 4)                                                                              \
  X(TEX_LIGHT, 0)                                                                                  \
  /* The discontinuity pyramid (multires.glsl). */                                               \
  X(TEX_MARKS, 10)                                                                                 \
  X(TEX_NORMAL_MIN, 11)                                                                            \
  X(TEX_NORMAL_MAX, 12)                                                                            \
  /* Full-resolution lighting (compose). */                                                      \
  X(TEX_IRRADIANCE, 4)                                                                             \
  X(TEX_SPECULAR, 5)                                                                               \
  /* The upsampling: the gathered flattened buffer, and the levels already upsampled. */         \
  X(TEX_GATHERED_IRRADIANCE, 13)                                                                   \
  X(TEX_GATHERED_SPECULAR, 14)                                                                     \
  X(TEX_UPSAMPLED_IRRADIANCE, 6)                                                                   \
  X(TEX_UPSAMPLED_SPECULAR, 7)                                                                     \
  /* A debug view's named outputs (view.frag), and the anti-aliasing's radiance (accumulate). */ \
  X(TEX_VIEW, 6)                                                                                   \
  X(TEX_VIEW_SECOND, 7)                                                                            \
  X(TEX_RADIANCE, 0)                                                                               \
  /* The voxel grid and its occupancy pyramid (voxel.glsl). */                                   \
  X(TEX_VOXELS, 8)                                                                                 \
  X(TEX_OCCUPANCY, 9)                                                                              \
  /* Images: the discontinuity pyramid, level by level (discontinuity*.comp). */                 \
  X(IMG_MARKS_IN, 0)                                                                               \
  X(IMG_NORMAL_MIN_IN, 1)                                                                          \
  X(IMG_NORMAL_MAX_IN, 2)                                                                          \
  X(IMG_MARKS_OUT, 3)                                                                              \
  X(IMG_NORMAL_MIN_OUT, 4)                                                                         \
  X(IMG_NORMAL_MAX_OUT, 5)                                                                         \
  /* Images: the visibility refinement (visibility_marks.comp, visibility_edges.comp). */        \
  X(IMG_VISIBILITY_BITS, 0)                                                                        \
  X(IMG_MARKS, 1)                                                                                  \
  /* Images: the world voxel grid and its occupancy levels (voxelize_world, voxel_mip). */       \
  X(IMG_VOXEL_GRID, 0)                                                                             \
  X(IMG_OCCUPANCY_BELOW, 0)                                                                        \
  X(IMG_OCCUPANCY_LEVEL, 1)                                                                        \
  /* Shader storage of the world voxelizer's compute path (voxelize_world.comp): the scene's     \
     vertices and indices, the triangles it leaves to the rasteriser and their indirect draw. */ \
  X(SSBO_VOXEL_VERTICES, 1)                                                                        \
  X(SSBO_VOXEL_INDICES, 2)                                                                         \
  X(SSBO_VOXEL_LARGE, 3)                                                                           \
  X(SSBO_VOXEL_DRAW, 4)                                                                            \
  /* The same vertices and indices as buffer textures, which the compute path reads unless the  \
     buffers pass GL_MAX_TEXTURE_BUFFER_SIZE texels (voxelize_world.comp says why). */           \
  X(TEX_VOXEL_VERTICES, 0)                                                                         \
  X(TEX_VOXEL_INDICES, 1)                                                                          \
  /* Images: the compute gather's lighting targets (gather.comp). */                             \
  X(IMG_GATHERED_IRRADIANCE, 0)                                                                    \
  X(IMG_GATHERED_SPECULAR, 1)                                                                      \
  /* Shader storage: the VPLs (common.glsl's Vpl), the compacted list of marked texels and its   \
     counts (marked_list.glsl), the frustum grid's depth range. */                               \
  X(SSBO_VPLS, 0)                                                                                  \
  X(SSBO_MARKED_TEXELS, 1)                                                                         \
  X(SSBO_MARKED_COUNTS, 2)                                                                         \
  X(SSBO_SLICE_RANGE, 7)                                                                           \
  /* Temporal reuse (reproject.comp): the previous frame's G-buffer, lighting, and where and       \
     from which eye direction each of its values was gathered; this frame's origins and eye        \
     directions; the marked texels left to gather (a MarkedList) and their counts. */              \
  X(TEX_PREV_POSITION, 15)                                                                         \
  X(TEX_PREV_NORMAL, 16)                                                                           \
  X(TEX_PREV_IRRADIANCE, 17)                                                                       \
  X(TEX_PREV_SPECULAR, 18)                                                                         \
  X(TEX_PREV_ORIGIN, 19)                                                                           \
  X(TEX_PREV_EYE_DIR, 20)                                                                          \
  X(IMG_ORIGIN, 2)                                                                                 \
  X(IMG_EYE_DIR, 3)                                                                                \
  X(SSBO_FRESH_TEXELS, 5)                                                                          \
  X(SSBO_FRESH_COUNTS, 6)
// clang-format on

namespace arealight::bind {

#define AREALIGHT_BINDING_CONSTANT(name, point) inline constexpr int name = point;
AREALIGHT_BINDINGS(AREALIGHT_BINDING_CONSTANT)
#undef AREALIGHT_BINDING_CONSTANT

// The table as #define bodies ("TEX_POSITION 0", ...), for every program.
inline std::vector<std::string> defines() {
  std::vector<std::string> out;
#define AREALIGHT_BINDING_DEFINE(name, point) out.push_back(#name " " #point);
  AREALIGHT_BINDINGS(AREALIGHT_BINDING_DEFINE)
#undef AREALIGHT_BINDING_DEFINE
  return out;
}

}  // namespace arealight::bind
