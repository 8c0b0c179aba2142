// keep_freed_frame_memory: a frame-sized block freed and allocated again stays in the process
// (glibc), instead of going back to the kernel and being faulted in page by page.
#include <gtest/gtest.h>

#include <vector>

#include "renderer/frame.h"

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace arealight {
namespace {

// AddressSanitizer's allocator replaces glibc's (its mallopt does nothing): the CI's sanitizer
// stage skips this test.
#if defined(__SANITIZE_ADDRESS__)
#define AREALIGHT_GLIBC_MALLOC 0
#elif defined(__GLIBC__)
#define AREALIGHT_GLIBC_MALLOC 1
#else
#define AREALIGHT_GLIBC_MALLOC 0
#endif

TEST(FrameMemory, AFreedFrameSizedBlockStaysInTheHeap) {
#if AREALIGHT_GLIBC_MALLOC
  ASSERT_TRUE(keep_freed_frame_memory());
  const std::size_t frame_bytes = std::size_t(512) * 512 * 16;  // 512² RGBA32F radiance
  for (int i = 0; i < 3; ++i) {
    std::vector<float> radiance(frame_bytes / sizeof(float), 1.0f);
    // Not a mapping of its own (glibc's default threshold, 128 KiB to 32 MiB, would map it).
    EXPECT_LT(mallinfo2().hblkhd, frame_bytes) << "frame " << i << " was given its own mapping";
  }
  // Freed, it is kept in the heap for the next frame, not trimmed away.
  EXPECT_GE(mallinfo2().fordblks, frame_bytes);
#else
  GTEST_SKIP() << "not glibc's allocator";
#endif
}

}  // namespace
}  // namespace arealight
