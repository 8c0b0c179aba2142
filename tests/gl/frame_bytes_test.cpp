// frame_bytes (renderer/frame_bytes.h) against what the two backends allocate for real frames:
// the CPU backend's heap growth on a fresh render thread, and the GL pipeline's textures and
// buffers read back by GL queries.
#include "renderer/frame_bytes.h"

#include <epoxy/gl.h>
#include <gtest/gtest.h>
#include <malloc.h>

#include <memory>
#include <thread>

#include "gl/gl_fixture.h"
#include "renderer/cpu/cpu_pipeline.h"
#include "renderer/reference/raycast.h"
#include "renderer/scene/demo.h"
#include "renderer/scene/pose.h"

#if defined(__SANITIZE_ADDRESS__)
#define AREALIGHT_GLIBC_MALLOC 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define AREALIGHT_GLIBC_MALLOC 0
#endif
#endif
#ifndef AREALIGHT_GLIBC_MALLOC
#if defined(__GLIBC__)
#define AREALIGHT_GLIBC_MALLOC 1
#else
#define AREALIGHT_GLIBC_MALLOC 0
#endif
#endif

namespace arealight {
namespace {

using testing::cornell_box;
using testing::first_camera;
using testing::GlTest;

class FrameBytes : public GlTest {};

// Bytes the heap has handed out (all arenas, mapped blocks included).
std::size_t heap_in_use() {
  const struct mallinfo2 m = mallinfo2();
  return m.uordblks + m.hblkhd;
}

// Heap growth held after `frames` CPU frames of `s` on a fresh thread (so a fresh Workspace), the
// last frame still alive; the scene's Embree copy is built before.
std::size_t cpu_frame_growth(const Scene& scene, const RenderSettings& s, int frames) {
  std::shared_ptr<RayScene> cache;
  render_cpu(scene, first_camera(scene), s, &cache, 2);
  std::size_t grown = 0;
  std::thread t([&] {
    const std::size_t before = heap_in_use();
    Camera cam = first_camera(scene);
    Frame last;
    for (int i = 0; i < frames; ++i) {
      last = Frame{};
      last = render_cpu(scene, cam, s, &cache, 2);
      cam.eye += glm::vec3(0.01f, 0.0f, 0.0f);  // temporal reuse then has a moved view
    }
    const std::size_t after = heap_in_use();
    grown = after > before ? after - before : 0;
  });
  t.join();
  return grown;
}

// The CPU bound holds what the frame keeps and is within 30% of it (measured 16-21% over: the
// texel lists' growth slack it counts, and lists as long as every pixel).
TEST_F(FrameBytes, TheCpuBackendsFrameIsWhatItsWorkspaceHolds) {
#if AREALIGHT_GLIBC_MALLOC
  const Scene scene = cornell_box();
  struct Case {
    int w, h;
    bool temporal;
    RenderMode mode;
    int samples;
    int interleave = 1;
  };
  for (const Case c :
       {Case{128, 128, false, RenderMode::multires, 1}, Case{256, 160, false, RenderMode::multires, 1},
        Case{256, 160, true, RenderMode::multires, 1}, Case{160, 96, false, RenderMode::full, 1},
        Case{256, 160, false, RenderMode::multires, 4}, Case{256, 160, false, RenderMode::full, 1, 2}}) {
    RenderSettings s;
    s.backend = Backend::cpu;
    s.width = c.w;
    s.height = c.h;
    s.temporal = c.temporal;
    s.mode = c.mode;
    s.samples = c.samples;
    s.interleave = c.interleave;
    s.vpls = 64;
    const std::size_t measured = cpu_frame_growth(scene, s, c.temporal ? 3 : 1);
    const std::size_t bound = cpu_frame_bytes(s);
    SCOPED_TRACE(std::to_string(c.w) + "x" + std::to_string(c.h) + (c.temporal ? " temporal" : "") +
                 (c.mode == RenderMode::full ? " full" : "") + " samples " + std::to_string(c.samples) +
                 " interleave " + std::to_string(c.interleave));
    EXPECT_GE(bound, measured);
    EXPECT_LE(double(bound), 1.3 * double(measured));
    EXPECT_EQ(frame_bytes(s, true), bound);
  }
#else
  GTEST_SKIP() << "not glibc's allocator";
#endif
}

// Bytes of every texture and buffer the context holds, by GL queries.
std::size_t gl_held_bytes() {
  std::size_t bytes = 0;
  for (GLuint name = 1; name < 20000; ++name) {
    if (glIsTexture(name)) {
      GLint levels = 0;
      glGetTextureParameteriv(name, GL_TEXTURE_IMMUTABLE_LEVELS, &levels);
      for (GLint L = 0; L < std::max(1, levels); ++L) {
        GLint w = 0, h = 0, d = 0, bits = 0;
        glGetTextureLevelParameteriv(name, L, GL_TEXTURE_WIDTH, &w);
        glGetTextureLevelParameteriv(name, L, GL_TEXTURE_HEIGHT, &h);
        glGetTextureLevelParameteriv(name, L, GL_TEXTURE_DEPTH, &d);
        for (GLenum q : {GL_TEXTURE_RED_SIZE, GL_TEXTURE_GREEN_SIZE, GL_TEXTURE_BLUE_SIZE,
                         GL_TEXTURE_ALPHA_SIZE, GL_TEXTURE_DEPTH_SIZE, GL_TEXTURE_STENCIL_SIZE}) {
          GLint b = 0;
          glGetTextureLevelParameteriv(name, L, q, &b);
          bits += b;
        }
        bytes +=
            std::size_t(w) * std::size_t(h) * std::size_t(std::max(1, d)) * std::size_t(bits) / 8;
      }
    }
    if (glIsBuffer(name)) {
      GLint64 size = 0;
      glGetNamedBufferParameteri64v(name, GL_BUFFER_SIZE, &size);
      bytes += std::size_t(size);
    }
  }
  return bytes;
}

// The GL bound is what a fresh pipeline holds after the frame (less the scene's GPU copy), plus
// the frame read back, within 5% (the VPL buffer and the small count buffers are not counted).
// A render thread's CPU working memory follows its frames: a large frame's stays through frames a
// little smaller, and a much smaller frame lets it go (the heap gives back at least half of it).
TEST_F(FrameBytes, AMuchSmallerCpuFrameLetsALargeOnesWorkingMemoryGo) {
#if AREALIGHT_GLIBC_MALLOC
  const Scene scene = cornell_box();
  auto settings = [](int size) {
    RenderSettings s;
    s.backend = Backend::cpu;
    s.width = s.height = size;
    s.vpls = 16;
    s.visibility = Visibility::none;
    return s;
  };
  const RenderSettings large = settings(1024), near = settings(800), small = settings(64);
  ASSERT_GT(cpu_frame_bytes(large), 2 * cpu_frame_bytes(small) + kCpuWorkspaceSlack);
  ASSERT_LT(cpu_frame_bytes(large), 2 * cpu_frame_bytes(near));
  std::shared_ptr<RayScene> cache;
  render_cpu(scene, first_camera(scene), small, &cache, 2);
  std::thread t([&] {  // a thread of its own: its working memory starts empty
    EXPECT_EQ(cpu_workspace_held(), 0u);
    render_cpu(scene, first_camera(scene), large, &cache, 2);
    EXPECT_EQ(cpu_workspace_held(), cpu_frame_bytes(large));
    render_cpu(scene, first_camera(scene), near, &cache, 2);
    EXPECT_EQ(cpu_workspace_held(), cpu_frame_bytes(large)) << "a frame a little smaller keeps it";
    const std::size_t before = heap_in_use();
    render_cpu(scene, first_camera(scene), small, &cache, 2);
    EXPECT_EQ(cpu_workspace_held(), cpu_frame_bytes(small));
    const std::size_t after = heap_in_use();
    EXPECT_LT(after + cpu_frame_bytes(large) / 2, before) << "the heap holds the large frame's planes still";
  });
  t.join();
#else
  GTEST_SKIP() << "not glibc's allocator";
#endif
}

TEST_F(FrameBytes, TheGlPipelinesFrameIsWhatItsTargetsHold) {
  const Scene scene = cornell_box();
  struct Case {
    int w, h;
    VoxelSpace voxels;
    int samples;
    RenderMode mode;
    View view;
    bool temporal = false;
  };
  for (const Case c : {Case{128, 128, VoxelSpace::world, 1, RenderMode::multires, View::final},
                       Case{256, 160, VoxelSpace::frustum, 2, RenderMode::multires, View::final},
                       Case{256, 160, VoxelSpace::world, 1, RenderMode::multires, View::refinement},
                       Case{128, 96, VoxelSpace::world, 1, RenderMode::multires, View::irradiance},
                       Case{160, 96, VoxelSpace::world, 1, RenderMode::full, View::final},
                       Case{256, 160, VoxelSpace::world, 1, RenderMode::multires, View::final, true}}) {
    RenderSettings s;
    s.backend = Backend::gl;
    s.width = c.w;
    s.height = c.h;
    s.voxels = c.voxels;
    s.voxel_res = 64;
    s.samples = c.samples;
    s.mode = c.mode;
    s.view = c.view;
    s.temporal = c.temporal;
    s.vpls = 64;
    SCOPED_TRACE(std::to_string(c.w) + "x" + std::to_string(c.h) + " samples " +
                 std::to_string(c.samples) + " view " + to_string(c.view) +
                 (c.temporal ? " temporal" : ""));
    glFinish();
    const std::size_t before = gl_held_bytes();
    std::size_t measured = 0;
    {
      Pipeline pipeline(context());
      std::shared_ptr<GpuScene> gpu = pipeline.upload(scene);
      Frame f = pipeline.render(*gpu, scene, first_camera(scene), s);
      // Temporal reuse holds the last frame's set beside the frame's from the second frame on.
      if (c.temporal) f = pipeline.render(*gpu, scene, first_camera(scene), s);
      ASSERT_FALSE(f.image.rgba8.empty());
      glFinish();
      const std::size_t held = gl_held_bytes() - before;
      ASSERT_GT(held, gpu_bytes(*gpu));
      measured =
          held - gpu_bytes(*gpu) + f.image.rgba8.size() + f.radiance.rgba32f.size() * sizeof(float);
    }
    const std::size_t estimate = gl_frame_bytes(s);
    EXPECT_NEAR(double(estimate), double(measured), 0.05 * double(measured));
    EXPECT_EQ(frame_bytes(s, false), estimate);
  }
}

// A posed scene's world grid also holds the copy of its still primitives' voxels: the demo's box
// moving through its animation, the rest kept. Without the copy counted the estimate falls short
// by its bytes (a grid's words), beyond the tolerance.
TEST_F(FrameBytes, APosedScenesFrameHoldsTheStillPrimitivesCopy) {
  const Scene demo = make_demo_scene();
  RenderSettings s;
  s.backend = Backend::gl;
  s.width = s.height = 128;
  s.voxel_res = 256;
  s.vpls = 64;
  glFinish();
  const std::size_t before = gl_held_bytes();
  std::size_t measured = 0;
  {
    Pipeline pipeline(context());
    std::shared_ptr<GpuScene> gpu = pipeline.upload(demo);
    ScenePoser poser;
    Frame f;
    for (double t : {1.0, 1.5, 2.0}) {
      const Scene& posed = poser.pose(demo, t);
      ASSERT_NE(&posed, &demo) << "t = " << t << ": the box moves";
      f = pipeline.render(*gpu, posed, first_camera(demo), s);
    }
    ASSERT_FALSE(f.image.rgba8.empty());
    glFinish();
    const std::size_t held = gl_held_bytes() - before;
    ASSERT_GT(held, gpu_bytes(*gpu));
    measured = held - gpu_bytes(*gpu) + f.image.rgba8.size() + f.radiance.rgba32f.size() * sizeof(float);
  }
  EXPECT_NEAR(double(gl_frame_bytes(s)), double(measured), 0.05 * double(measured));
}

// The estimates grow with the frame and the settings that size it.
TEST_F(FrameBytes, GrowsWithWhatSizesTheFrame) {
  RenderSettings s;
  const std::size_t base_gl = gl_frame_bytes(s), base_cpu = cpu_frame_bytes(s);
  RenderSettings big = s;
  big.width *= 2;
  EXPECT_GT(gl_frame_bytes(big), base_gl);
  EXPECT_GT(cpu_frame_bytes(big), base_cpu);
  RenderSettings voxels = s;
  voxels.voxel_res = 512;
  EXPECT_GT(gl_frame_bytes(voxels), base_gl);
  RenderSettings temporal = s;
  temporal.temporal = true;
  EXPECT_GT(cpu_frame_bytes(temporal), base_cpu);
  // 4096^2 on the CPU backend with temporal reuse: over 6 GiB.
  RenderSettings huge = temporal;
  huge.width = huge.height = 4096;
  EXPECT_GT(cpu_frame_bytes(huge), std::size_t(6) << 30);
}

}  // namespace
}  // namespace arealight
