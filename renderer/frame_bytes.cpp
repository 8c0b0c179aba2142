#include "renderer/frame_bytes.h"

#include <algorithm>

#include "renderer/cpu/frame_state.h"
#include "renderer/technique/multires_layout.h"

namespace arealight {

namespace {

// Texels of levels [0, levels) of a w x h mip chain.
std::size_t chain_texels(int w, int h, int levels) {
  std::size_t n = 0;
  for (int L = 0; L < levels; ++L)
    n += std::size_t(std::max(1, w >> L)) * std::size_t(std::max(1, h >> L));
  return n;
}

// Bytes per texel of the passes' formats (renderer/passes/*.cpp).
constexpr std::size_t kRgba32f = 16, kRgba16f = 8, kRgba8 = 4, kDepthStencil = 4, kR32ui = 4;

std::size_t voxel_grid_bytes(const RenderSettings& s) {
  const std::size_t res = std::size_t(s.voxel_res);
  if (s.voxels == VoxelSpace::frustum) {
    // RGBA32UI layers of 128 slices (VoxelGrid::layers).
    return res * res * ((res + 127) / 128) * 16;
  }
  // A bit a voxel in R32UI words, twice: the grid, and the copy of a posed scene's still
  // primitives' words (VoxelGrid::static_words; counted for every scene, since the estimate does
  // not know whether the scene moves). Then the occupancy pyramid: R8UI levels from res / 2, at
  // most 4, each at least 2 cells across (voxelize.cpp's allocate).
  std::size_t bytes = 2 * res * res * ((res + 31) / 32) * kR32ui;
  for (int k = 0; k < 4 && (int(res) >> (k + 1)) >= 2; ++k) {
    const std::size_t side = std::max<std::size_t>(1, (res / 2) >> k);
    bytes += side * side * side;
  }
  return bytes;
}

}  // namespace

std::size_t gl_frame_bytes(const RenderSettings& s) {
  const int w = std::max(1, s.width), h = std::max(1, s.height);
  const std::size_t pixels = std::size_t(w) * std::size_t(h);
  const bool multires = s.mode == RenderMode::multires;
  // The G-buffer: its full mip chain (down to 1x1) of position (RGBA32F) and normal, albedo and
  // emission (RGBA16F), and a depth-stencil at level 0.
  int gb_levels = 1;
  while ((w >> gb_levels) > 0 || (h >> gb_levels) > 0) ++gb_levels;
  const std::size_t gbuffer =
      chain_texels(w, h, gb_levels) * (kRgba32f + 3 * kRgba16f) + pixels * kDepthStencil;
  std::size_t bytes = gbuffer;
  std::size_t lighting_texels = pixels;  // the buffer the gather writes
  // Anti-aliasing samples: the final view's only (pipeline.cpp).
  const int samples = s.view == View::final ? s.samples : 1;
  if (multires) {
    const MultiresLayout layout = make_multires_layout(w, h, s.levels, s.coarsest_texels);
    const int levels = layout.levels();
    // The discontinuity pyramid: marks (RGBA8), the normals' min and max (RGBA16F).
    bytes += chain_texels(w, h, levels) * (kRgba8 + 2 * kRgba16f);
    const int vis_level = std::min(s.visibility_level, levels - 1);
    if (s.visibility == Visibility::voxel && s.visibility_threshold > 0.0f && vis_level >= 1) {
      bytes += std::size_t(std::max(1, w >> vis_level)) * std::size_t(std::max(1, h >> vis_level)) *
               kR32ui;
    }
    lighting_texels = std::size_t(layout.width) * std::size_t(layout.height);
    // The refinement's stencil over the buffer and its list of marked texels (one word each).
    bytes += lighting_texels * kDepthStencil + chain_texels(w, h, levels) * 4;
    // Upsampled lighting (irradiance and specular, RGBA32F) over the buffer.
    bytes += lighting_texels * 2 * kRgba32f;
    if (s.temporal && samples == 1) {
      // Temporal reuse (passes/temporal.*): the history's G-buffer and lighting, the frame's and
      // the history's origins and eye directions (RGBA32F each), and the list of fresh texels.
      bytes += gbuffer + lighting_texels * (2 + 4) * kRgba32f + chain_texels(w, h, levels) * 4;
    }
  }
  // Gathered lighting: irradiance and specular.
  bytes += lighting_texels * 2 * kRgba32f;
  // A full-resolution frame shows the final image for the refinement view (pipeline.cpp).
  const View view = !multires && s.view == View::refinement ? View::final : s.view;
  if (view == View::final) {
    // Composed: radiance (RGBA32F) and display (RGBA8); the anti-aliasing's sum, the same again.
    const std::size_t composed = pixels * (kRgba32f + kRgba8);
    bytes += composed;
    if (samples > 1) bytes += composed;
    // Read back: the image and its radiance.
    bytes += pixels * (kRgba8 + kRgba32f);
  } else {
    // A debug view (one sample, no compose): its target, the size of what it shows (the
    // refinement view: the whole buffer), read back as an image, with its radiance for the
    // irradiance and visibility views.
    const std::size_t shown = view == View::refinement ? lighting_texels : pixels;
    bytes += shown * (kRgba32f + kRgba8) + shown * kRgba8;
    if (view == View::irradiance || view == View::visibility) bytes += shown * kRgba32f;
  }
  if (s.visibility == Visibility::voxel) bytes += voxel_grid_bytes(s);
  return bytes;
}

std::size_t cpu_frame_bytes(const RenderSettings& s) {
  const int w = std::max(1, s.width), h = std::max(1, s.height);
  const bool multires = s.mode == RenderMode::multires;
  const int levels =
      multires ? make_multires_layout(w, h, s.levels, s.coarsest_texels).levels() : 1;
  const std::size_t pixels = std::size_t(w) * std::size_t(h);
  // Anti-aliasing (the final view's): temporal reuse is off within such a frame (render_cpu).
  const bool aa = s.view == View::final && s.samples > 1;
  const bool temporal = s.temporal && !aa;
  const std::size_t texels = chain_texels(w, h, levels);  // of every level
  // Planes of one vec4 per texel: the G-buffer's four, irradiance and specular.
  std::size_t planes = 6 * texels;
  // The discontinuity pyramid's three; the upsampled lighting's two above level 0 (compose
  // blends level 0 as it writes it).
  if (multires) planes += 3 * texels + 2 * (texels - pixels);
  // Temporal reuse: origin and eye direction, and the history's G-buffer, lighting, origin and
  // eye direction (swapped with the frame's, so both sets are held).
  if (temporal) planes += 2 * texels + 8 * texels;
  std::size_t bytes = planes * sizeof(glm::vec4);
  // The texel lists (at most one texel per pixel: the refinement's texels tile the image), each
  // up to twice its length by growth: the frame's and the last frame's, with temporal reuse the
  // fresh ones and the history's.
  const std::size_t lists = temporal ? 4 : 2;
  bytes += lists * 2 * pixels * sizeof(cpu::Texel);
  // Interleaved sampling (lighting.cpp): each texel's place in the list, of every level, and the
  // filter's joined irradiance and specular per listed texel.
  if (s.interleave > 1) bytes += texels * sizeof(int) + 2 * pixels * sizeof(glm::vec4);
  // The frame: RGBA8 image and RGBA32F radiance; with anti-aliasing also the samples' sum and the
  // last sample's image while the resolved one is written (cpu::accumulate).
  bytes += pixels * (4 + 4 * sizeof(float));
  if (aa) bytes += pixels * (4 + 4 * sizeof(float));
  return bytes;
}

std::size_t frame_bytes(const RenderSettings& settings, bool software_gl) {
  return resolve_backend(settings, software_gl) == Backend::cpu ? cpu_frame_bytes(settings)
                                                                : gl_frame_bytes(settings);
}

}  // namespace arealight
