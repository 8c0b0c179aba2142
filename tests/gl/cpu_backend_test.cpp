// The CPU backend (renderer/cpu/): the hierarchy with primary rays and Embree shadow rays, against
// the exact reference and the GL pipeline on the same frames; where it gathers; which backend
// auto picks; that its cached scene copy follows edits.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <thread>

#include "gl/gl_fixture.h"
#include "renderer/cpu/cpu_pipeline.h"
#include "renderer/image/image.h"
#include "renderer/reference/raycast.h"
#include "renderer/reference/reference.h"
#include "renderer/scene/demo.h"
#include "renderer/scene/gltf.h"
#include "renderer/technique/brdf.h"

namespace arealight {
namespace {

using testing::cornell_box;
using testing::first_camera;
using testing::GlTest;

class CpuBackendTest : public GlTest {};

// PSNR of linear radiance over the lit surfaces: pixels with no emitter in their 8-neighbourhood.
double psnr_lit(const Image& test, const Image& ref, const Image& emission) {
  return testing::psnr_away_from_emitters(test, ref, emission, 1);
}

// Texels drawn (not black) in a refinement view.
std::vector<bool> marked_texels(const Image& view) {
  std::vector<bool> m(view.pixel_count());
  for (std::size_t i = 0; i < m.size(); ++i)
    m[i] = view.rgba8[i * 4] + view.rgba8[i * 4 + 1] + view.rgba8[i * 4 + 2] > 0;
  return m;
}

// Runs `check` on the Cornell box and on the demo, each from its first camera, traced by name.
template <typename Check>
void for_cornell_and_demo(const Check& check) {
  for (const bool cornell : {true, false}) {
    SCOPED_TRACE(cornell ? "cornell box" : "demo");
    const Scene s = cornell ? cornell_box() : make_demo_scene();
    check(s, first_camera(s));
  }
}

TEST_F(CpuBackendTest, AgreesWithTheExactReferenceAndTheGlPipeline) {
  // Both scenes at 128^2, 256 VPLs, shadows on: the CPU hierarchy against the same VPLs with a
  // shadow ray per pixel and VPL (its error is the hierarchy's and the clustered visibility's),
  // and against the GL pipeline (voxel visibility) on the same frame.
  for_cornell_and_demo([&](const Scene& s, const Camera& cam) {
    RenderSettings rs = testing::small_settings(128, 256);
    rs.backend = Backend::cpu;
    const Frame cpu = pipeline().render(s, cam, rs);
    EXPECT_EQ(cpu.backend, Backend::cpu);
    rs.view = View::emission;
    const Image emission = render_cpu(s, cam, rs).image;
    rs.view = View::final;
    rs.backend = Backend::gl;
    const Frame gl = pipeline().render(s, cam, rs);
    EXPECT_EQ(gl.backend, Backend::gl);
    const ReferenceImage exact = render_reference(s, cam, rs);
    const double cpu_exact = psnr_lit(cpu.radiance, exact.radiance, emission);
    const double gl_exact = psnr_lit(gl.radiance, exact.radiance, emission);
    const double cpu_gl = psnr_lit(cpu.radiance, gl.radiance, emission);
    // Measured: cornell 40.4 (gl 40.6), demo 36.6 (gl 36.5); cpu against gl 46.1, 44.1.
    EXPECT_GE(cpu_exact, 34.0);
    EXPECT_GE(cpu_exact, gl_exact - 1.0) << "the CPU backend loses no more than 1 dB to GL";
    EXPECT_GE(cpu_gl, 40.0);
    // Without shadows both backends compute the same sums on nearly the same G-buffer.
    rs.visibility = Visibility::none;
    const Frame gl_open = pipeline().render(s, cam, rs);
    rs.backend = Backend::cpu;
    const Frame cpu_open = pipeline().render(s, cam, rs);
    EXPECT_GE(psnr_lit(cpu_open.radiance, gl_open.radiance, emission),
              44.0);  // measured 48.5, 47.0
  });
}

TEST_F(CpuBackendTest, GathersOnlyAtTheTexelsTheRefinementMarks) {
  const Scene s = cornell_box();
  const Camera cam = first_camera(s);
  RenderSettings rs = testing::small_settings(128, 64);
  rs.backend = Backend::cpu;
  CpuFrameInfo info;
  const Frame f = render_cpu(s, cam, rs, nullptr, 0, &info);
  std::uint64_t marked = 0;
  for (std::uint64_t m : info.marked) marked += m;
  EXPECT_GT(marked, 0u);
  // Covered texels among the marked ones get the gather; no other texel does.
  EXPECT_LE(info.gathered, marked);
  EXPECT_GE(info.gathered, marked * 95 / 100);
  EXPECT_NEAR(f.stats.marked_fraction, double(marked) / (128.0 * 128.0), 1e-9);
  EXPECT_LT(f.stats.marked_fraction, 0.3) << "the hierarchy gathers at a small share of the texels";
  // The refinement view draws exactly the gathered texels.
  rs.view = View::refinement;
  CpuFrameInfo view_info;
  const Image view = render_cpu(s, cam, rs, nullptr, 0, &view_info).image;
  std::uint64_t drawn = 0;
  for (bool m : marked_texels(view)) drawn += m;
  EXPECT_EQ(drawn, view_info.gathered);
  // Visibility: a cluster's ray per facing cluster and gathered texel, plus the refinement's rays.
  EXPECT_GT(info.shadow_rays, 0u);
  EXPECT_LE(info.shadow_rays, info.gathered * std::uint64_t(f.stats.vpl_count) + 128u * 128u * 32u);
  // Full resolution gathers at every pixel.
  rs.view = View::final;
  rs.mode = RenderMode::full;
  CpuFrameInfo full;
  render_cpu(s, cam, rs, nullptr, 0, &full);
  ASSERT_EQ(full.marked.size(), 1u);
  EXPECT_EQ(full.marked[0], 128u * 128u);
  EXPECT_GT(full.gathered, info.gathered * 3);
}

TEST_F(CpuBackendTest, MarksTheTexelsTheGlRefinementMarks) {
  // The same discontinuities and refinement on both backends: the marked texels of the flattened
  // buffer agree but for a G-buffer pixel here and there (rasterised against ray cast edges, and
  // visibility marks from voxels against rays).
  const Scene s = make_demo_scene();
  const Camera cam = first_camera(s);
  RenderSettings rs = testing::small_settings(128, 64);
  rs.view = View::refinement;
  const Image gl = pipeline().render(s, cam, rs).image;
  rs.backend = Backend::cpu;
  const Image cpu = pipeline().render(s, cam, rs).image;
  ASSERT_EQ(gl.width, cpu.width);
  ASSERT_EQ(gl.height, cpu.height);
  const std::vector<bool> a = marked_texels(gl), b = marked_texels(cpu);
  std::size_t both = 0, either = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    both += a[i] && b[i];
    either += a[i] || b[i];
  }
  ASSERT_GT(either, 0u);
  EXPECT_GE(double(both) / double(either), 0.93);  // measured 0.97
}

TEST_F(CpuBackendTest, AutoPicksTheCpuOnSoftwareGl) {
  // docs/benchmarks.md measured the CPU backend faster than llvmpipe on the same frames, and closer
  // to Cycles with shadows: auto picks it on a software context, and GL on a GPU.
  ASSERT_TRUE(context().info().software) << "these tests run on llvmpipe";
  const Scene s = make_demo_scene();
  RenderSettings rs;
  rs.width = rs.height = 64;
  rs.vpls = 16;
  ASSERT_EQ(rs.backend, Backend::automatic) << "auto is the default";
  const Frame f = pipeline().render(s, first_camera(s), rs);
  EXPECT_EQ(f.backend, Backend::cpu);
  bool voxelized = false, gathered = false;
  for (const StageTiming& t : f.timings) {
    voxelized = voxelized || t.name == "voxelize";
    gathered = gathered || t.name == "gather";
  }
  EXPECT_FALSE(voxelized) << "the CPU backend sees occluders through rays, not voxels";
  EXPECT_TRUE(gathered);
  rs.backend = Backend::gl;
  EXPECT_EQ(pipeline().render(s, first_camera(s), rs).backend, Backend::gl);
  // Anti-aliased frames and frames without shadows are the CPU's too: it was measured faster on
  // them as well (docs/benchmarks.md).
  rs.backend = Backend::automatic;
  rs.samples = 2;
  EXPECT_EQ(pipeline().render(s, first_camera(s), rs).backend, Backend::cpu);
  rs.samples = 1;
  rs.visibility = Visibility::none;
  EXPECT_EQ(pipeline().render(s, first_camera(s), rs).backend, Backend::cpu);
}

// The backend keeps its planes from frame to frame (and clears only what the last frame wrote):
// frames of other scenes, sizes and modes in between change nothing in the next one. The
// references are rendered on fresh threads (each has its own planes).
TEST_F(CpuBackendTest, AFrameDoesNotDependOnTheFramesBefore) {
  const Scene demo = make_demo_scene(), box = cornell_box();
  const Camera demo_cam = first_camera(demo);
  const Camera box_cam = frame_bounds(box.bounds);  // the box with background around it
  RenderSettings rs = testing::small_settings(96);
  rs.height = 80;
  rs.coarsest_texels = 8;  // levels 0 to 3 at this size
  rs.backend = Backend::cpu;
  RenderSettings full = rs, other_size = rs;
  full.mode = RenderMode::full;
  other_size.width = 128;
  other_size.height = 48;
  auto fresh = [](const Scene& s, const Camera& c, const RenderSettings& r) {
    Frame f;
    std::thread([&] { f = render_cpu(s, c, r); }).join();
    return f;
  };
  const Frame demo_ref = fresh(demo, demo_cam, rs), box_ref = fresh(box, box_cam, rs);
  const Frame box_full_ref = fresh(box, box_cam, full);
  ASSERT_EQ(box_ref.stats.level_fraction.size(), 4u);
  std::size_t background = 0;
  for (std::size_t i = 3; i < box_ref.radiance.rgba32f.size(); i += 4)
    background += box_ref.radiance.rgba32f[i] == 0.0f;
  ASSERT_GT(background, 100u) << "the box frame must show background";
  auto same = [](const Frame& a, const Frame& b) {
    return a.image.rgba8 == b.image.rgba8 && a.radiance.rgba32f == b.radiance.rgba32f;
  };
  // Each pair: what was rendered last, then the frame checked.
  EXPECT_TRUE(same(render_cpu(demo, demo_cam, rs), demo_ref));
  EXPECT_TRUE(same(render_cpu(box, box_cam, rs), box_ref)) << "after the demo, same size";
  EXPECT_TRUE(same(render_cpu(demo, demo_cam, rs), demo_ref)) << "after the box, same size";
  EXPECT_TRUE(same(render_cpu(box, box_cam, full), box_full_ref)) << "full after multires";
  EXPECT_TRUE(same(render_cpu(box, box_cam, rs), box_ref)) << "multires after full";
  render_cpu(demo, demo_cam, other_size);
  EXPECT_TRUE(same(render_cpu(box, box_cam, rs), box_ref)) << "after another size";
  RenderSettings view = rs;
  view.view = View::refinement;
  render_cpu(demo, demo_cam, view);
  EXPECT_TRUE(same(render_cpu(box, box_cam, rs), box_ref)) << "after a debug view";
}

// Both backends keep the VPL set between frames (VplCache) and place it again after any edit it
// depends on: each edited frame matches a frame from a fresh copy of the scene (no cache), and
// the frame after it reuses the set again.
TEST_F(CpuBackendTest, CachedVplsAreRebuiltAfterLightTextureAndGeometryEdits) {
  for (Backend backend : {Backend::gl, Backend::cpu}) {
    SCOPED_TRACE(to_string(backend));
    Scene s = make_demo_scene();
    const Camera cam = first_camera(s);
    RenderSettings rs = testing::small_settings(64);
    rs.backend = backend;
    rs.visibility = Visibility::voxel;
    std::shared_ptr<GpuScene> gpu = pipeline().upload(s);
    auto render = [&] { return pipeline().render(*gpu, s, cam, rs); };
    auto fresh = [&] {
      std::shared_ptr<GpuScene> other = pipeline().upload(s);
      const Frame f = pipeline().render(*other, s, cam, rs);
      EXPECT_FALSE(f.stats.vpls_reused) << "a new copy of the scene places its own VPLs";
      return f;
    };
    auto near = [](const Frame& a, const Frame& b) {
      // GL frames of the same VPLs agree to rounding; CPU frames exactly.
      return psnr_rgb(a.radiance, b.radiance, std::max(max_rgb(b.radiance), 1e-6)) > 80.0;
    };
    const Frame first = render();
    EXPECT_FALSE(first.stats.vpls_reused);
    const Frame second = render();
    EXPECT_TRUE(second.stats.vpls_reused) << "nothing changed";
    EXPECT_TRUE(near(second, first));
    EXPECT_TRUE(near(first, fresh()));
    // Each edit: the next frame places VPLs again and matches a fresh copy; the one after reuses.
    auto check_edit = [&](const char* what) {
      SCOPED_TRACE(what);
      const Frame edited = render();
      EXPECT_FALSE(edited.stats.vpls_reused);
      const Frame again = render();
      EXPECT_TRUE(again.stats.vpls_reused);
      EXPECT_TRUE(near(again, edited));
      // (The cache holds one set: the fresh copy's frame replaces it.)
      EXPECT_TRUE(near(edited, fresh()));
      EXPECT_FALSE(near(edited, first)) << "the edit changes the light";
    };
    ASSERT_FALSE(s.lights.empty());
    Material& light = s.materials[std::size_t(s.primitives[std::size_t(s.lights[0].primitive)].material)];
    light.emissive_strength *= 2.0f;
    check_edit("light strength");
    ASSERT_GE(light.emissive_texture, 0) << "the demo's screen is a textured light";
    Texture& tex = s.textures[std::size_t(light.emissive_texture)];
    for (std::size_t i = 0; i < tex.image.pixel_count(); ++i) {
      if (tex.image.is_float()) tex.image.rgba32f[i * 4 + 1] = 0.0f;
      else tex.image.rgba8[i * 4 + 1] = 0;
    }
    ++tex.version;
    check_edit("light texture");
    const Primitive& prim = s.primitives[std::size_t(s.lights[0].primitive)];
    for (std::uint32_t i = 0; i < prim.index_count; ++i)
      s.vertices[s.indices[prim.first_index + i]].position.y -= 0.01f * s.bounds.extent().y;
    ++s.geometry_version;
    check_edit("light moved");
    rs.vpls = 128;
    check_edit("VPL count");
  }
}

TEST_F(CpuBackendTest, CachedSceneFollowsTextureAndGeometryEdits) {
  Scene s = make_demo_scene();
  const Camera cam = first_camera(s);
  RenderSettings rs = testing::small_settings(64, 64);
  rs.backend = Backend::cpu;
  std::shared_ptr<RayScene> cache;
  const Frame before = render_cpu(s, cam, rs, &cache);
  ASSERT_TRUE(cache);
  auto same = [](const Image& a, const Image& b) { return a.rgba32f == b.rgba32f; };
  EXPECT_TRUE(same(render_cpu(s, cam, rs, &cache).radiance, before.radiance))
      << "a frame is deterministic";
  // Every texture (the screen's light texture among them) turned red: its mips and VPLs follow.
  for (Texture& t : s.textures) {
    for (std::size_t i = 0; i < t.image.pixel_count(); ++i) {
      if (t.image.is_float()) {
        t.image.rgba32f[i * 4 + 1] = t.image.rgba32f[i * 4 + 2] = 0.0f;
      } else {
        t.image.rgba8[i * 4 + 1] = t.image.rgba8[i * 4 + 2] = 0;
      }
    }
    ++t.version;
  }
  const Frame red = render_cpu(s, cam, rs, &cache);
  EXPECT_FALSE(same(red.radiance, before.radiance));
  EXPECT_TRUE(same(red.radiance, render_cpu(s, cam, rs).radiance))
      << "the cache matches a fresh copy";
  // Geometry: every vertex lifted; the rebuilt BVH sees it.
  for (Vertex& v : s.vertices) v.position.y += 0.2f;
  s.finalize();
  ++s.geometry_version;
  const Frame lifted = render_cpu(s, cam, rs, &cache);
  EXPECT_FALSE(same(lifted.radiance, red.radiance));
  EXPECT_TRUE(same(lifted.radiance, render_cpu(s, cam, rs).radiance))
      << "the cache matches a fresh copy";
}

// Compose blends level 0 of the upsampling pixel by pixel instead of reading planes upsample
// wrote: every view gives the bytes (and radiance) of the separate passes, at an odd size whose
// leftover rows and columns the coarse levels fold in.
TEST_F(CpuBackendTest, FusedUpsampleAndComposeGiveTheSeparatePassesBytes) {
  const Scene demo = make_demo_scene(), box = cornell_box();
  for (const Scene* s : {&demo, &box}) {
    const Camera cam = s == &box ? frame_bounds(box.bounds) : first_camera(*s);
    RenderSettings rs = testing::small_settings(101, 64);
    rs.height = 75;
    rs.coarsest_texels = 8;  // levels 0 to 3
    rs.backend = Backend::cpu;
    for (View view : {View::final, View::irradiance, View::visibility, View::levels,
                      View::discontinuities, View::albedo}) {
      SCOPED_TRACE(::testing::Message() << (s == &box ? "box " : "demo ") << to_string(view));
      rs.view = view;
      CpuFrameInfo separate_info;
      separate_info.separate_upsample = true;
      // The other scene's frame first, through the separate passes, so a fused frame that read
      // the level-0 planes would read that frame's lighting.
      const Scene& other = s == &box ? demo : box;
      render_cpu(other, s == &box ? first_camera(demo) : frame_bounds(box.bounds), rs, nullptr, 0,
                 &separate_info);
      CpuFrameInfo fused_info;
      const Frame fused = render_cpu(*s, cam, rs, nullptr, 0, &fused_info);
      const Frame separate = render_cpu(*s, cam, rs, nullptr, 0, &separate_info);
      EXPECT_EQ(fused.image.rgba8, separate.image.rgba8);
      EXPECT_EQ(fused.radiance.rgba32f, separate.radiance.rgba32f);
      if (view != View::final) continue;
      // Level 0 is mostly upsampled, not gathered, so the blend is what is compared.
      ASSERT_EQ(fused_info.marked.size(), 4u);
      std::uint64_t covered = 0;
      for (std::size_t i = 3; i < fused.radiance.rgba32f.size(); i += 4)
        covered += fused.radiance.rgba32f[i] > 0.0f;
      EXPECT_LT(fused_info.marked[0] * 2, covered);
      EXPECT_GT(max_rgb(fused.radiance), 0.0);
    }
  }
}

// The daemon may run several render threads: two rendering on the CPU backend at once (each its
// own workspace and worker pool) give the frames each gives alone.
TEST_F(CpuBackendTest, TwoRenderThreadsAtOnceGiveTheFramesEachGivesAlone) {
  const Scene demo = make_demo_scene(), box = cornell_box();
  const Camera demo_cam = first_camera(demo), box_cam = frame_bounds(box.bounds);
  RenderSettings rs = testing::small_settings(96, 64);
  rs.backend = Backend::cpu;
  RenderSettings full = rs;
  full.mode = RenderMode::full;
  full.width = 64;
  auto alone = [](const Scene& s, const Camera& c, const RenderSettings& r) {
    Frame f;
    std::thread([&] { f = render_cpu(s, c, r); }).join();
    return f;
  };
  const Frame demo_ref = alone(demo, demo_cam, rs), box_ref = alone(box, box_cam, full);
  ASSERT_NE(demo_ref.image.rgba8, box_ref.image.rgba8);
  constexpr int kFrames = 6;
  std::vector<Frame> a(kFrames), b(kFrames);
  std::thread ta([&] {
    for (Frame& f : a) f = render_cpu(demo, demo_cam, rs);
  });
  std::thread tb([&] {
    for (Frame& f : b) f = render_cpu(box, box_cam, full);
  });
  ta.join();
  tb.join();
  for (int k = 0; k < kFrames; ++k) {
    SCOPED_TRACE(k);
    EXPECT_EQ(a[std::size_t(k)].image.rgba8, demo_ref.image.rgba8);
    EXPECT_EQ(a[std::size_t(k)].radiance.rgba32f, demo_ref.radiance.rgba32f);
    EXPECT_EQ(b[std::size_t(k)].image.rgba8, box_ref.image.rgba8);
    EXPECT_EQ(b[std::size_t(k)].radiance.rgba32f, box_ref.radiance.rgba32f);
  }
}

// PSNR of two RGBA8 images' colour over every pixel (peak 255).
double psnr_u8(const Image& a, const Image& b) {
  double se = 0.0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < a.rgba8.size(); ++i) {
    if (i % 4 == 3) continue;
    const double d = double(a.rgba8[i]) - double(b.rgba8[i]);
    se += d * d;
    ++n;
  }
  if (se <= 0.0) return std::numeric_limits<double>::infinity();
  return 10.0 * std::log10(255.0 * 255.0 / (se / double(n)));
}

TEST_F(CpuBackendTest, AntiAliasingSamplesTheGlPipelinesSubPixelOffsets) {
  // Both backends jitter the camera by the same sub-pixel offsets and average linear radiance.
  // Without shadows they compute the same sums, so what differs between the CPU's anti-aliased
  // frame and GL's is rasterisation against ray casting; an unjittered CPU frame differs from GL's
  // at every edge as well.
  for_cornell_and_demo([&](const Scene& s, const Camera& cam) {
    RenderSettings rs = testing::small_settings(128, 64);
    rs.visibility = Visibility::none;
    rs.backend = Backend::cpu;
    const Frame cpu1 = pipeline().render(s, cam, rs);
    rs.samples = 4;
    const Frame cpu4 = pipeline().render(s, cam, rs);
    rs.backend = Backend::gl;
    const Frame gl4 = pipeline().render(s, cam, rs);
    ASSERT_EQ(cpu4.backend, Backend::cpu);
    const double aa = psnr_u8(cpu4.image, gl4.image), plain = psnr_u8(cpu1.image, gl4.image);
    std::printf("cpu 4 samples against gl 4: %.2f dB; cpu 1 sample against gl 4: %.2f dB\n", aa, plain);
    EXPECT_GE(aa, plain + 3.0) << "the CPU's samples fall where GL's do";
    EXPECT_GE(aa, 36.0);  // measured 49.9 (cornell box), 38.8 (demo)
    // The radiance is the samples' mean, and its display their tone mapped mean, as on GL.
    for (const Frame* f : {&cpu4, &gl4}) {
      ASSERT_EQ(f->radiance.width, 128);
      const glm::vec3 r = testing::pixel(f->radiance, 64, 64);
      const glm::vec3 d = testing::pixel(f->image, 64, 64);
      const glm::vec3 c = brdf::tonemap_aces(r * rs.exposure);
      for (int k = 0; k < 3; ++k) EXPECT_NEAR(d[k], linear_to_srgb(c[k]), 1.0 / 255.0 + 1e-4);
    }
    int gbuffers = 0;
    for (const StageTiming& t : cpu4.timings) gbuffers += t.name == "gbuffer";
    EXPECT_EQ(gbuffers, 1) << "each stage is reported once, its samples' times summed";
  });
}

TEST_F(CpuBackendTest, EveryViewAgreesWithTheGlPipelinesWithoutShadows) {
  // auto renders every frame on the CPU backend on software GL: each debug view must show there
  // what it shows on GL. Without shadows both backends compute the same sums on nearly the same
  // G-buffer; what differs is rasterisation against ray casting at edges that fall on pixel
  // centres, and the textured screen's filtering. Measured at 128^2, 64 VPLs: on the Cornell box
  // at most 12 pixels off by more than 16/255 (41-64 dB, or equal), on the demo at most 100 (0.6%;
  // 30.8-48.6 dB). Drawn upside down, every view fails (10-22 dB) but visibility, which is
  // uniform without shadows.
  for_cornell_and_demo([&](const Scene& s, const Camera& cam) {
    RenderSettings rs = testing::small_settings(128, 64);
    rs.visibility = Visibility::none;
    for (const std::string& name : view_names()) {
      SCOPED_TRACE(name);
      ASSERT_TRUE(parse(name, rs.view));
      rs.backend = Backend::gl;
      const Frame gl = pipeline().render(s, cam, rs);
      rs.backend = Backend::cpu;
      const Frame cpu = pipeline().render(s, cam, rs);
      ASSERT_EQ(cpu.image.width, gl.image.width);
      ASSERT_EQ(cpu.image.height, gl.image.height);
      const double db = psnr_u8(cpu.image, gl.image);
      int off = 0;
      for (int y = 0; y < gl.image.height; ++y)
        for (int x = 0; x < gl.image.width; ++x) {
          const glm::vec3 d = glm::abs(testing::pixel(cpu.image, x, y) - testing::pixel(gl.image, x, y));
          off += std::max(d.r, std::max(d.g, d.b)) > 16.0f / 255.0f;
        }
      std::printf("view %-16s cpu against gl: %.2f dB, %d pixels off\n", name.c_str(), db, off);
      EXPECT_LE(off, 128 * 128 / 100);
      EXPECT_GE(db, 30.0);
    }
  });
}

}  // namespace
}  // namespace arealight
