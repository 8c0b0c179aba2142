// Temporal reuse on the GL backend (settings.temporal, multiresolution frames): the previous
// frame's G-buffer, lighting, and where (origin) and towards which eye direction each of its values
// was gathered, kept by swapping texture sets with the frame's rather than copying; and the
// reproject stage, a compute pass over the refinement's list (shaders/reproject.comp) that copies
// the history into this frame's lighting where renderer/technique/temporal.h's rule holds and lists
// the other marked texels (`fresh`) for the gather.
#pragma once

#include <cstdint>
#include <glm/glm.hpp>
#include <vector>

#include "renderer/gl/objects.h"
#include "renderer/passes/compact.h"
#include "renderer/passes/gather.h"
#include "renderer/passes/gbuffer.h"
#include "renderer/stages.h"
#include "renderer/technique/camera.h"

namespace arealight {

// What the GL pipeline's temporal reuse did in a frame, for tests (Pipeline::keep_temporal_info).
struct TemporalInfo {
  bool ran = false;          // the reproject stage ran (temporal on, multiresolution, listed)
  std::uint64_t marked = 0;  // texels the refinement listed
  std::uint64_t reused = 0;  // of them, lit by the previous frame
  struct Level {
    int w = 0, h = 0;                 // rows bottom to top, as GL's textures
    std::vector<glm::vec4> position;  // world xyz, view depth (0: background)
    std::vector<glm::vec4> normal;    // xyz, roughness
    std::vector<std::uint8_t> state;  // kNotMarked, kGathered or kReused
  };
  static constexpr std::uint8_t kNotMarked = 0, kGathered = 1, kReused = 2;
  std::vector<Level> levels;  // filled only when asked for
};

// Where each texel's value was gathered and the direction to the eye from there, over the
// flattened buffer.
struct TexelOrigins {
  int width = 0, height = 0;
  gl::Texture origin;   // RGBA32F: world xyz
  gl::Texture eye_dir;  // RGBA32F: unit xyz
  void resize(int w, int h);
};

struct TemporalPass {
  static constexpr const char* name = stage::reproject;
  struct Inputs {
    const MultiresLayout& layout;
    const GBuffer& gbuffer;     // this frame's
    const MarkedList& marked;   // the refinement's list, valid
    LightingTargets& lighting;  // the gather's: cleared here, then the reused texels written
    unsigned stencil = 0;       // the refinement's, attached to `lighting`
    const CameraMatrices& cam;
    float pixel_per_depth = 0.0f;  // a pixel's footprint per unit of view depth
  };
  MarkedList fresh;            // output: the marked texels left to gather
  GatherCounts marked_counts;  // output: the refinement's per-level counts (the frame's marks)

  // Before the G-buffer. Off: drops the history (returns false). On: swaps the last frame's
  // G-buffer, lighting and origins into the history (the frame writes over the ones before), and
  // decides whether the history may be reused this frame: the last frame ran reproject, its key
  // (temporal_history_key) equals `key`, and the VPL set is the same.
  bool begin(bool on, std::vector<std::uint64_t> key, bool vpls_reused, GBuffer& gbuffer,
             LightingTargets& lighting);
  void run(gl::ProgramCache& programs, const Inputs& in);
  // After the frame: whether reproject ran (else the next frame reuses nothing), and its camera.
  void end(bool ran, const CameraMatrices& cam);
  // Texels reused this frame (reads back the lists' counts: after the frame).
  std::uint64_t reused(std::uint64_t marked) const;
  NamedOutputs outputs() const { return {}; }
  bool reusing() const { return reuse_; }

 private:
  struct History {
    GBuffer gbuffer;
    LightingTargets lighting;
    TexelOrigins origins;
    CameraMatrices cam;
    std::vector<std::uint64_t> key;
    bool valid = false;
  };
  History history_;
  TexelOrigins origins_;  // this frame's
  bool reuse_ = false;
};

// Fills info.levels from this frame's G-buffer mips and the two lists (tests).
void read_temporal_levels(const GBuffer& gbuffer, const MultiresLayout& layout,
                          const MarkedList& marked, const MarkedList* fresh, TemporalInfo& info);

}  // namespace arealight
