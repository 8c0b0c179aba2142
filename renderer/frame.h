// What one rendered frame gives back, whichever backend drew it: the image, the linear radiance,
// the stage timings (named once per stage: the same names reach Server-Timing, the JSON, the
// metrics and the benchmark tables) and the frame's statistics. No GL: the HTTP side, the CPU
// backend and the stage timers all read these types.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "renderer/image/image.h"
#include "renderer/settings.h"

namespace arealight {

struct StageTiming {
  std::string name;  // gbuffer, voxelize, light_samples, discontinuity, refine, gather, upsample,
                     // compose, readback
  double ms = 0.0;
};

struct FrameStats {
  int vpl_count = 0;
  double marked_fraction = 0.0;        // marked texels of the multiresolution buffer / (W x H)
  std::vector<double> level_fraction;  // share of pixels whose lighting came from each level
  bool vpls_reused = false;  // the VPL set of an earlier frame (nothing it depends on changed)
  // Marked texels whose lighting the previous frame gave (settings.temporal).
  std::uint64_t texels_reused = 0;
};

struct Frame {
  Image image;     // RGBA8, sRGB: the requested view, tone mapped where it is radiance
  Image radiance;  // RGBA32F linear radiance before tone mapping (final view only)
  std::vector<StageTiming> timings;
  FrameStats stats;
  Backend backend = Backend::gl;  // where it was rendered (settings.backend resolved)
  double total_ms() const;
};

// Stages run once per anti-aliasing sample reported once each, in first-run order, their times
// summed.
std::vector<StageTiming> merge_stage_timings(const std::vector<StageTiming>& in);

}  // namespace arealight

namespace arealight {

// Keeps the memory of freed frames in the process for the next ones (glibc's malloc: blocks up to
// its largest mmap threshold, 32 MiB, come from the heap, and up to 256 MiB of freed heap is kept
// rather than given back). Every frame allocates its image and radiance anew (5 MiB at 512²);
// given back to the kernel after each frame, they are faulted in page by page on the next, which
// doubled the CPU backend's compose at 512² (19 against 8 ms). The programs call it first thing;
// it does nothing elsewhere than glibc. Returns whether the thresholds were set.
bool keep_freed_frame_memory();

}  // namespace arealight
