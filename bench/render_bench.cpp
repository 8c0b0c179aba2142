// render_bench: frames per second and per-stage time of the multiresolution pipeline against the
// full-resolution gather, over image sizes and VPL counts, with the error of multires against
// full. Prints a table, writes JSON and (with gnuplot) a PNG chart of fps against VPL count.
//
//   render_bench [--scene FILE] [--sizes 256,512,1920x1080] [--vpls 64,128,256,512,1024] [--frames 10]
//                [--warmup 2] [--visibility none|voxel|both] [--json FILE] [--chart FILE.png]
//                [--max-seconds S]   (skip a configuration whose first full frame is slower)
//                [--reference-size N] (error against the CPU references at N x N; 0 skips)
//                [--voxel-scaling 10000,100000,1000000] (voxelization time against triangles;
//                                      an empty list skips; the world grid rasterised alone and
//                                      with its compute path for triangles of at most
//                                      [--voxel-compute-pixels N] pixels, default 16)
//                [--no-full] (multires only) [--no-stencil] (skip the gather-against-marked study)
//                [--temporal-path N] (fps along an N-frame camera path with and without temporal
//                                      reuse, PSNR against the fresh frames, on the backend of
//                                      --backend (auto: cpu, then gl); default 60, 0 skips)
//                and settings every row starts from: [--march M]
//                [--voxels G] [--voxel-res N] [--visibility-level N] [--visibility-samples N]
//                [--samples N] [--coarsest-texels N] [--interleave K]
// Rows report frame_ms (the stages' sum: GPU timer queries on a GPU) and wall_ms (the wall time
// of the whole render call), so the two can be compared on a GPU.
//                [--backend auto|gl|cpu] (the rows' backend; default auto)
//                [--compare-backends] (gl against cpu on the same frames, back to back: time and
//                                      error against the exact reference, then exit)
//                [--moving 10000,100000,1000000] (frame time with moving geometry against static
//                                      geometry per triangle count, on the backend of --backend
//                                      (auto: gl, then cpu), measured back to back, with the
//                                      moving frame's voxelize time and share; then exit)
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <iostream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "renderer/frame.h"
#include "renderer/gl/context.h"
#include "renderer/pipeline.h"
#include "renderer/passes/voxelize.h"
#include "renderer/reference/reference.h"
#include "renderer/scene/build.h"
#include "renderer/scene/demo.h"
#include "renderer/scene/gltf.h"
#include "renderer/scene/pose.h"
#include "renderer/stages.h"

namespace arealight {
namespace {

std::vector<int> parse_list(const std::string& s) {
  std::vector<int> out;
  std::stringstream ss(s);
  std::string item;
  // Empty entries are skipped ("--voxel-scaling ," is no study, as "" is).
  while (std::getline(ss, item, ','))
    if (item.find_first_not_of(" \t") != std::string::npos) out.push_back(std::atoi(item.c_str()));
  return out;
}

// --sizes: N (N x N) or WxH entries, comma-separated.
struct Size {
  int w = 0, h = 0;
  std::string label() const { return w == h ? std::to_string(w) : std::to_string(w) + "x" + std::to_string(h); }
};

std::vector<Size> parse_sizes(const std::string& s) {
  std::vector<Size> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) {
    const std::size_t x = item.find('x');
    const int w = std::atoi(item.substr(0, x).c_str());
    out.push_back({w, x == std::string::npos ? w : std::atoi(item.substr(x + 1).c_str())});
  }
  return out;
}

// The settings of one table row: the base settings at this size, VPL count and visibility.
RenderSettings row_settings(const RenderSettings& base, const Size& size, int vpls, Visibility vis) {
  RenderSettings rs = base;
  rs.width = size.w;
  rs.height = size.h;
  rs.vpls = vpls;
  rs.visibility = vis;
  return rs;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Pixels at least two pixels away from any directly seen emitter: at emitters' edges the GPU's
// rasterisation and the CPU's ray casting disagree by whole pixels of bright emission, which
// would drown the error of the lighting itself.
std::vector<bool> away_from_emitters(const Image& emission_view) {
  const int w = emission_view.width, h = emission_view.height;
  std::vector<bool> keep(std::size_t(w) * std::size_t(h), true);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const std::size_t i = (std::size_t(y) * std::size_t(w) + std::size_t(x)) * 4;
      if (emission_view.rgba8[i] + emission_view.rgba8[i + 1] + emission_view.rgba8[i + 2] == 0) continue;
      for (int dy = -2; dy <= 2; ++dy)
        for (int dx = -2; dx <= 2; ++dx) {
          const int qx = std::clamp(x + dx, 0, w - 1), qy = std::clamp(y + dy, 0, h - 1);
          keep[std::size_t(qy) * std::size_t(w) + std::size_t(qx)] = false;
        }
    }
  }
  return keep;
}

// PSNR over the kept pixels, peak = the reference's largest kept value.
double psnr_kept(const Image& test, const Image& ref, const std::vector<bool>& keep) {
  double se = 0.0, peak = 0.0;
  std::size_t n = 0;
  for (std::size_t p = 0; p < keep.size(); ++p) {
    if (!keep[p]) continue;
    for (int k = 0; k < 3; ++k) {
      const double r = ref.rgba32f[p * 4 + std::size_t(k)], t = test.rgba32f[p * 4 + std::size_t(k)];
      se += (t - r) * (t - r);
      peak = std::max(peak, r);
      ++n;
    }
  }
  if (n == 0 || se <= 0.0) return std::numeric_limits<double>::infinity();
  return 10.0 * std::log10(peak * peak / (se / double(n)));
}

struct Run {
  std::map<std::string, double> stage_ms;  // medians
  std::vector<std::string> stage_order;
  double frame_ms = 0.0;  // the median of the stages' sum (GPU timer queries where there are any)
  double wall_ms = 0.0;   // the median wall time of Pipeline::render, readback included
  double marked = 0.0;
  Frame last;
};

Run measure(Pipeline& p, GpuScene& gpu, const Scene& scene, const Camera& cam,
            const RenderSettings& rs, int warmup, int frames) {
  Run r;
  for (int i = 0; i < warmup; ++i) p.render(gpu, scene, cam, rs);
  std::map<std::string, std::vector<double>> samples;
  std::vector<double> totals, walls;
  for (int i = 0; i < frames; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    Frame f = p.render(gpu, scene, cam, rs);
    walls.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    for (const StageTiming& t : f.timings) {
      if (!samples.count(t.name)) r.stage_order.push_back(t.name);
      samples[t.name].push_back(t.ms);
    }
    totals.push_back(f.total_ms());
    r.marked = f.stats.marked_fraction;
    r.last = std::move(f);
  }
  for (auto& [name, v] : samples) r.stage_ms[name] = median(v);
  r.frame_ms = median(totals);
  r.wall_ms = median(walls);
  return r;
}

}  // namespace
}  // namespace arealight

// Moving geometry against static geometry: the sphere field with all its spheres on one node that
// a client places elsewhere every frame (every sphere's vertices move, as an animation moves
// them), against the same field standing still, back to back per triangle count and backend.
int bench_moving(arealight::Pipeline& pipeline, const std::vector<int>& counts, arealight::Backend only,
                 int warmup, int frames, const std::string& json_path) {
  using namespace arealight;
  using Clock = std::chrono::steady_clock;
  auto ms = [](Clock::time_point t0) {
    return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  };
  nlohmann::json out = {{"moving", nlohmann::json::array()}};
  std::printf("moving geometry against static (256x256, 256 VPLs, multires, voxel visibility; wall ms, medians of %d)\n",
              frames);
  std::printf("%-10s %-8s %10s %10s %9s %9s %11s %12s %10s\n", "triangles", "backend", "static_ms", "moving_ms",
              "pose_ms", "overhead", "rebuild_ms", "voxelize_ms", "vox_share");
  for (int target : counts) {
    Scene field = make_sphere_field(target);
    field.animations.clear();  // the demo's own moving box holds still: only the node below moves
    Node spheres;
    spheres.name = "spheres";
    field.nodes.push_back(spheres);
    const int node = int(field.nodes.size()) - 1;
    for (Primitive& p : field.primitives)
      if (p.name.rfind("sphere_", 0) == 0) p.node = node;
    for (Backend backend : {Backend::gl, Backend::cpu}) {
      if (only != Backend::automatic && backend != only) continue;
      RenderSettings rs;
      rs.width = rs.height = 256;
      rs.vpls = 256;
      rs.backend = backend;
      // Each its own GPU (and Embree) copy, as two scenes of the daemon would have, and its own
      // pipeline, so the static scene keeps its world voxel grid as a render thread that renders
      // it again would (one pipeline keeps the grid of the last scene it voxelized).
      std::shared_ptr<GpuScene> still_gpu = pipeline.upload(field);
      std::shared_ptr<GpuScene> moving_gpu = pipeline.upload(field);
      Pipeline moving_pipeline(pipeline.context());
      ScenePoser poser;
      std::vector<double> still, moved, posing, voxelizing;
      double rebuild_ms = 0.0;
      for (int i = 0; i < warmup + frames; ++i) {
        field.nodes[std::size_t(node)].placed.reset();
        auto t0 = Clock::now();
        pipeline.render(*still_gpu, field, field.cameras[0], rs);
        const double s_ms = ms(t0);
        NodeTransform t;
        t.translation = {0.02f * std::sin(0.7f * float(i + 1)), 0.0f, 0.0f};
        field.nodes[std::size_t(node)].placed = t;
        t0 = Clock::now();
        const Scene& posed = poser.pose(field, 0.0);
        const double p_ms = ms(t0);
        const Frame mf = moving_pipeline.render(*moving_gpu, posed, field.cameras[0], rs);
        const double m_ms = ms(t0);
        double vox_ms = 0.0;  // the moving frame's world grid (GL; the CPU backend has none)
        for (const StageTiming& st : mf.timings)
          if (st.name == stage::voxelize) vox_ms += st.ms;
        if (i == 0 && backend == Backend::gl) {
          // What a moving frame would pay to rebuild the whole GPU copy (closed surfaces
          // included) instead of rewriting its vertices.
          t0 = Clock::now();
          std::shared_ptr<GpuScene> fresh = pipeline.upload(posed);
          rebuild_ms = ms(t0);
        }
        if (i < warmup) continue;
        still.push_back(s_ms);
        moved.push_back(m_ms);
        posing.push_back(p_ms);
        voxelizing.push_back(vox_ms);
      }
      const double a = median(still), b = median(moved), c = median(posing), v = median(voxelizing);
      std::printf("%-10zu %-8s %10.1f %10.1f %9.1f %8.1f%% %11s %12.1f %9.1f%%\n", field.triangle_count(),
                  to_string(backend), a, b, c, 100.0 * (b - a) / std::max(a, 1e-9),
                  backend == Backend::gl ? std::to_string(int(std::lround(rebuild_ms))).c_str() : "-", v,
                  100.0 * v / std::max(b, 1e-9));
      std::fflush(stdout);
      out["moving"].push_back({{"triangles", field.triangle_count()}, {"backend", to_string(backend)},
                               {"static_ms", a}, {"moving_ms", b}, {"pose_ms", c},
                               {"gpu_rebuild_ms", rebuild_ms}, {"voxelize_ms", v}});
    }
  }
  std::ofstream(json_path) << out.dump(2) << "\n";
  std::printf("\nwrote %s\n", json_path.c_str());
  return 0;
}

namespace arealight {
namespace {

// "name=ms name=ms ..." in the run's stage order.
std::string stage_list(const Run& r) {
  std::ostringstream out;
  out.precision(1);
  for (const std::string& n : r.stage_order) out << n << "=" << std::fixed << r.stage_ms.at(n) << " ";
  return out.str();
}

// The stages' medians as a JSON object.
nlohmann::json stage_json(const Run& r) {
  nlohmann::json st = nlohmann::json::object();
  for (const std::string& n : r.stage_order) st[n] = r.stage_ms.at(n);
  return st;
}

struct Options {
  std::string scene_path, json_path = "render_bench.json", chart_path = "render_bench.png";
  std::vector<Size> sizes = {{256, 256}, {512, 512}};
  std::vector<int> vpl_counts = {64, 128, 256, 512, 1024};
  std::vector<Visibility> visibilities = {Visibility::none};
  int frames = 10, warmup = 2;
  double max_seconds = 30.0;
  int reference_size = 128;
  std::vector<int> voxel_scaling = {10000, 100000, 1000000};
  int voxel_compute_pixels = kWorldComputePixels;  // --voxel-compute-pixels N: the compute path's bound
  std::vector<int> moving;
  bool no_full = false;  // --no-full: time multires only (no speedup or PSNR against full)
  bool compare_backends = false;
  bool stencil_study = true;
  int temporal_frames = 60;  // --temporal-path N: frames of the camera path (0 skips)
  RenderSettings base;  // --march, --voxels and --samples change the defaults every row starts from
};

// The options that set one of `o.base`'s settings; false if `a` is none of them.
bool parse_base_setting(const std::string& a, const std::function<std::string()>& value, Options& o) {
  RenderSettings& base = o.base;
  if (a == "--march") return parse(value(), base.march);
  if (a == "--voxels") return parse(value(), base.voxels);
  if (a == "--backend") return parse(value(), base.backend);
  if (a == "--voxel-res") base.voxel_res = std::atoi(value().c_str());
  else if (a == "--visibility-level") base.visibility_level = std::atoi(value().c_str());
  else if (a == "--visibility-samples") base.visibility_samples = std::atoi(value().c_str());
  else if (a == "--samples") base.samples = std::max(1, std::atoi(value().c_str()));
  else if (a == "--coarsest-texels") base.coarsest_texels = std::atoi(value().c_str());
  else if (a == "--interleave") base.interleave = std::max(1, std::atoi(value().c_str()));
  else return false;
  return true;
}

// False, with a message on stderr, for an unknown option or a bad --visibility.
bool parse_options(int argc, char** argv, Options& o) {
  std::string visibility_arg = "none";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const std::function<std::string()> value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::cerr << "render_bench: " << a << " needs a value\n";
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--scene") o.scene_path = value();
    else if (a == "--sizes") o.sizes = parse_sizes(value());
    else if (a == "--vpls") o.vpl_counts = parse_list(value());
    else if (a == "--frames") o.frames = std::max(1, std::atoi(value().c_str()));
    else if (a == "--warmup") o.warmup = std::max(0, std::atoi(value().c_str()));
    else if (a == "--visibility") visibility_arg = value();
    else if (a == "--json") o.json_path = value();
    else if (a == "--chart") o.chart_path = value();
    else if (a == "--max-seconds") o.max_seconds = std::atof(value().c_str());
    else if (a == "--reference-size") o.reference_size = std::atoi(value().c_str());
    else if (a == "--voxel-scaling") o.voxel_scaling = parse_list(value());
    else if (a == "--voxel-compute-pixels") o.voxel_compute_pixels = std::max(0, std::atoi(value().c_str()));
    else if (a == "--moving") o.moving = parse_list(value());
    else if (a == "--no-full") o.no_full = true;
    else if (a == "--no-stencil") o.stencil_study = false;
    else if (a == "--temporal-path") o.temporal_frames = std::max(0, std::atoi(value().c_str()));
    else if (a == "--compare-backends") o.compare_backends = true;
    else if (!parse_base_setting(a, value, o)) {
      std::cerr << "render_bench: unknown option " << a << "\n";
      return false;
    }
  }
  if (visibility_arg == "both") {
    o.visibilities = {Visibility::none, Visibility::voxel};
    return true;
  }
  Visibility v;
  if (!parse(visibility_arg, v)) {
    std::cerr << "render_bench: --visibility none|voxel|both\n";
    return false;
  }
  o.visibilities = {v};
  return true;
}

Camera bench_camera(const Scene& scene) {
  return scene.cameras.empty() ? frame_bounds(scene.bounds) : scene.cameras[0];
}

// The same frames on both backends, their frames alternated so that load from other work on the
// machine falls on both: runs[0] gl, runs[1] cpu.
void measure_alternated(Pipeline& pipeline, GpuScene& gpu, const Scene& scene, const Camera& cam,
                        RenderSettings rs, int warmup, int frames, Run runs[2]) {
  const Backend backends[2] = {Backend::gl, Backend::cpu};
  std::map<std::string, std::vector<double>> samples[2];
  std::vector<double> totals[2];
  for (int i = 0; i < warmup + frames; ++i) {
    for (int b = 0; b < 2; ++b) {
      rs.backend = backends[b];
      Frame f = pipeline.render(gpu, scene, cam, rs);
      if (i < warmup) continue;
      for (const StageTiming& t : f.timings) {
        if (!samples[b].count(t.name)) runs[b].stage_order.push_back(t.name);
        samples[b][t.name].push_back(t.ms);
      }
      totals[b].push_back(f.total_ms());
      runs[b].marked = f.stats.marked_fraction;
      runs[b].last = std::move(f);
    }
  }
  for (int b = 0; b < 2; ++b) {
    for (auto& [name, v] : samples[b]) runs[b].stage_ms[name] = median(v);
    runs[b].frame_ms = median(totals[b]);
  }
}

// --compare-backends: gl against cpu on the same frames, error against the exact reference on
// the lit surfaces.
void bench_backends(Pipeline& pipeline, GpuScene& gpu, const Scene& scene, const Options& o,
                    nlohmann::json& out) {
  std::printf("backends on the same frames (multires), frames alternated; error against the exact reference\n");
  std::printf("%-6s %-5s %-10s %-8s %9s %8s %8s %7s %12s %9s  %s\n", "size", "vpls", "visibility", "backend",
              "frame_ms", "fps", "gl/cpu", "marked", "lit_exact_db", "exact_db", "stages (ms)");
  out["backends"] = nlohmann::json::array();
  const Camera cam = bench_camera(scene);
  for (Visibility vis : o.visibilities) {
    for (const Size& size : o.sizes) {
      for (int vpls : o.vpl_counts) {
        RenderSettings rs = row_settings(o.base, size, vpls, vis);
        rs.mode = RenderMode::multires;
        ReferenceOptions ro;
        ro.visibility = vis == Visibility::voxel;
        const ReferenceImage exact = render_reference(scene, cam, rs, ro);
        RenderSettings ev = rs;
        ev.view = View::emission;
        ev.backend = Backend::gl;
        const std::vector<bool> keep = away_from_emitters(pipeline.render(gpu, scene, cam, ev).image);
        const double peak = std::max(max_rgb(exact.radiance), 1e-6);
        Run runs[2];
        measure_alternated(pipeline, gpu, scene, cam, rs, o.warmup, o.frames, runs);
        for (int b = 0; b < 2; ++b) {
          const Run& r = runs[b];
          const double lit = psnr_kept(r.last.radiance, exact.radiance, keep);
          const double all = psnr_rgb(r.last.radiance, exact.radiance, peak);
          const double ratio = b == 1 ? runs[0].frame_ms / std::max(r.frame_ms, 1e-6) : 1.0;
          const char* backend = b == 0 ? "gl" : "cpu";
          char marked[16];
          std::snprintf(marked, sizeof marked, "%.1f%%", 100.0 * r.marked);
          std::printf("%-6s %-5d %-10s %-8s %9.2f %8.2f %8.2f %7s %12.2f %9.2f  %s\n", size.label().c_str(), vpls,
                      to_string(vis), backend, r.frame_ms, 1000.0 / std::max(r.frame_ms, 1e-6), ratio, marked, lit,
                      all, stage_list(r).c_str());
          std::fflush(stdout);
          out["backends"].push_back({{"size", size.w}, {"height", size.h}, {"vpls", vpls}, {"visibility", to_string(vis)},
                                     {"backend", backend}, {"frame_ms", r.frame_ms},
                                     {"speedup_vs_gl", ratio}, {"marked_fraction", r.marked},
                                     {"psnr_lit_exact_db", lit}, {"psnr_exact_db", all},
                                     {"exact_ms", exact.ms}, {"stages_ms", stage_json(r)}});
        }
      }
    }
  }
}

// One row of the main table: `r` (multires when `full` is given) with its speedup and error
// against `full`.
void print_row(const Size& size, int vpls, Visibility vis, const Run& r, const Run* full, nlohmann::json& out) {
  const bool is_multi = full != nullptr && full != &r;
  const double fps = 1000.0 / std::max(r.frame_ms, 1e-6);
  const double speedup = is_multi ? full->frame_ms / std::max(r.frame_ms, 1e-6) : 1.0;
  double psnr_lin = 0.0, psnr_img = 0.0;
  if (is_multi) {
    psnr_lin = psnr_rgb(r.last.radiance, full->last.radiance, std::max(max_rgb(full->last.radiance), 1e-6));
    psnr_img = psnr_rgb(r.last.image, full->last.image, 1.0);
  }
  const bool multires = full == nullptr || is_multi;
  char marked[16], speed[16] = "-";
  std::snprintf(marked, sizeof marked, "%.1f%%", 100.0 * r.marked);
  if (full) std::snprintf(speed, sizeof speed, "%.2f", speedup);
  std::printf("%-6s %-5d %-10s %-8s %9.2f %8.2f %8s %7s %9s %9s  %s\n", size.label().c_str(), vpls, to_string(vis),
              multires ? "multires" : "full", r.frame_ms, fps, speed, marked,
              is_multi ? std::to_string(psnr_lin).substr(0, 5).c_str() : "-",
              is_multi ? std::to_string(psnr_img).substr(0, 5).c_str() : "-", stage_list(r).c_str());
  std::fflush(stdout);
  nlohmann::json row = {{"size", size.w}, {"height", size.h}, {"vpls", vpls}, {"visibility", to_string(vis)},
                        {"mode", multires ? "multires" : "full"}, {"frame_ms", r.frame_ms}, {"wall_ms", r.wall_ms},
                        {"fps", fps}, {"marked_fraction", r.marked}, {"stages_ms", stage_json(r)}};
  if (full) row["speedup_vs_full"] = speedup;
  if (is_multi) {
    row["psnr_linear_db"] = psnr_lin;
    row["psnr_image_db"] = psnr_img;
  }
  out["rows"].push_back(row);
}

// The main table: per visibility, size and VPL count, full resolution then multires.
void bench_rows(Pipeline& pipeline, GpuScene& gpu, const Scene& scene, const Options& o, nlohmann::json& out) {
  std::printf("%-6s %-5s %-10s %-8s %9s %8s %8s %7s %9s %9s  %s\n", "size", "vpls", "visibility", "mode",
              "frame_ms", "fps", "speedup", "marked", "psnr_lin", "psnr_img", "stages (ms)");
  std::fflush(stdout);
  const Camera cam = bench_camera(scene);
  for (Visibility vis : o.visibilities) {
    for (const Size& size : o.sizes) {
      for (int vpls : o.vpl_counts) {
        RenderSettings rs = row_settings(o.base, size, vpls, vis);
        if (o.no_full) {
          rs.mode = RenderMode::multires;
          print_row(size, vpls, vis, measure(pipeline, gpu, scene, cam, rs, o.warmup, o.frames), nullptr, out);
          continue;
        }
        rs.mode = RenderMode::full;
        const auto t0 = std::chrono::steady_clock::now();
        pipeline.render(gpu, scene, cam, rs);
        const double first_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        if (first_s > o.max_seconds) {
          std::printf("%-6s %-5d %-10s skipped: a full frame took %.1f s (> --max-seconds %.0f)\n",
                      size.label().c_str(), vpls, to_string(vis), first_s, o.max_seconds);
          continue;
        }
        const Run full = measure(pipeline, gpu, scene, cam, rs, o.warmup, o.frames);
        rs.mode = RenderMode::multires;
        const Run multi = measure(pipeline, gpu, scene, cam, rs, o.warmup, o.frames);
        print_row(size, vpls, vis, full, &full, out);
        print_row(size, vpls, vis, multi, &full, out);
      }
    }
  }
}

// The gather's time against the share of marked texels (the GL gather shades only the texels the
// refinement lists), the share set by the coarsest level (levels 0: every pixel marked at level 0).
// Named "stencil" (the flag, the JSON) after the stencil gather it first measured.
void bench_stencil(Pipeline& pipeline, GpuScene& gpu, const Scene& scene, const Options& o, nlohmann::json& out) {
  RenderSettings rs;
  rs.width = o.sizes.empty() ? 256 : o.sizes.back().w;
  rs.height = o.sizes.empty() ? 256 : o.sizes.back().h;
  rs.coarsest_texels = 1;  // the level count alone sets the coarsest level
  rs.vpls = 256;
  rs.visibility = Visibility::none;
  rs.backend = Backend::gl;  // the marked list is the GL pipeline's
  const Camera cam = bench_camera(scene);
  std::printf("\ngather time against marked texels (%dx%d, 256 VPLs, no visibility)\n", rs.width, rs.height);
  std::printf("%-7s %10s %10s %14s\n", "levels", "marked", "gather_ms", "ms_per_marked%");
  out["stencil"] = nlohmann::json::array();
  for (int levels = 0; levels <= 6; ++levels) {
    rs.levels = levels;
    const Run r = measure(pipeline, gpu, scene, cam, rs, o.warmup, std::max(3, o.frames / 2));
    const double g = r.stage_ms.at(stage::gather);
    std::printf("%-7d %9.1f%% %10.2f %14.3f\n", levels, 100.0 * r.marked, g, g / std::max(100.0 * r.marked, 1e-9));
    out["stencil"].push_back({{"levels", levels}, {"marked_fraction", r.marked}, {"gather_ms", g}});
  }
  std::fflush(stdout);
}

// Error of the GPU images against the CPU references (same VPLs with exact visibility; and a
// converged 64x64 VPLs per light), at a size the CPU renders in seconds.
void bench_reference(Pipeline& pipeline, GpuScene& gpu, const Scene& scene, int size, nlohmann::json& out) {
  RenderSettings rs;
  rs.width = rs.height = size;
  rs.vpls = 256;
  rs.backend = Backend::gl;  // the march variants are the GL pipeline's
  const Camera cam = bench_camera(scene);
  ReferenceOptions exact_opts, converged_opts;
  converged_opts.mode = ReferenceMode::converged;
  const ReferenceImage exact = render_reference(scene, cam, rs, exact_opts);
  const ReferenceImage converged = render_reference(scene, cam, rs, converged_opts);
  std::printf("\nerror against the CPU references at %dx%d, 256 VPLs (exact: %.0f ms, converged with %d VPLs: %.0f ms)\n",
              size, size, exact.ms, converged.vpl_count, converged.ms);
  rs.view = View::emission;
  const std::vector<bool> keep = away_from_emitters(pipeline.render(gpu, scene, cam, rs).image);
  rs.view = View::final;
  std::printf("psnr over every pixel, and over the lit surfaces only (two pixels away from seen emitters)\n");
  std::printf("%-8s %-10s %-7s %14s %18s %12s %16s\n", "mode", "visibility", "march", "psnr_exact_db",
              "psnr_converged_db", "lit_exact_db", "lit_converged_db");
  out["reference"] = {{"size", size}, {"vpls", 256}, {"exact_ms", exact.ms},
                      {"converged_vpls", converged.vpl_count}, {"converged_ms", converged.ms},
                      {"rows", nlohmann::json::array()}};
  const double peak_exact = std::max(max_rgb(exact.radiance), 1e-6);
  const double peak_conv = std::max(max_rgb(converged.radiance), 1e-6);
  for (RenderMode mode : {RenderMode::multires, RenderMode::full}) {
    for (Visibility vis : {Visibility::voxel, Visibility::none}) {
      for (March march : {March::jitter, March::dda}) {
        if (vis == Visibility::none && march == March::dda) continue;
        rs.mode = mode;
        rs.visibility = vis;
        rs.march = march;
        const Frame f = pipeline.render(gpu, scene, cam, rs);
        const double pe = psnr_rgb(f.radiance, exact.radiance, peak_exact);
        const double pc = psnr_rgb(f.radiance, converged.radiance, peak_conv);
        const double le = psnr_kept(f.radiance, exact.radiance, keep);
        const double lc = psnr_kept(f.radiance, converged.radiance, keep);
        const char* march_name = vis == Visibility::none ? "-" : to_string(march);
        std::printf("%-8s %-10s %-7s %14.2f %18.2f %12.2f %16.2f\n", to_string(mode), to_string(vis), march_name,
                    pe, pc, le, lc);
        out["reference"]["rows"].push_back({{"mode", to_string(mode)}, {"visibility", to_string(vis)},
                                            {"march", march_name}, {"psnr_exact_db", pe},
                                            {"psnr_converged_db", pc}, {"psnr_lit_exact_db", le},
                                            {"psnr_lit_converged_db", lc}});
      }
    }
  }
  std::fflush(stdout);
}

// Voxelization against triangle count: the demo room with fields of tessellated spheres.
void bench_voxel_scaling(Pipeline& pipeline, const Options& o, nlohmann::json& out) {
  std::printf("\nvoxelization against triangle count (256x256, 256 VPLs, multires, jittered march)\n");
  std::printf("%-10s %-14s %9s %12s %10s %9s\n", "triangles", "grid", "voxel_res", "voxelize_ms", "frame_ms", "share");
  out["voxel_scaling"] = nlohmann::json::array();
  for (int target : o.voxel_scaling) {
    const Scene field = make_sphere_field(target);
    std::shared_ptr<GpuScene> field_gpu = pipeline.upload(field);
    // The world grid three times: rebuilt every frame (geometry that moves) by the rasteriser
    // alone and with small triangles in the compute pass (the default), and kept while the
    // geometry is unchanged (the default for static scenes).
    struct Grid {
      VoxelSpace space;
      bool kept;
      int compute_pixels;
    };
    const int bound = o.voxel_compute_pixels;
    const Grid grids[] = {{VoxelSpace::frustum, false, bound},
                          {VoxelSpace::world, false, 0},
                          {VoxelSpace::world, false, bound},
                          {VoxelSpace::world, true, bound}};
    for (const auto& [space, kept, compute_pixels] : grids) {
      RenderSettings rs;
      rs.width = rs.height = 256;
      rs.vpls = 256;
      rs.voxels = space;
      rs.backend = Backend::gl;  // voxelization is the GL pipeline's
      pipeline.reuse_world_voxels(kept);
      pipeline.world_voxel_compute_pixels(compute_pixels);
      const Run r = measure(pipeline, *field_gpu, field, field.cameras[0], rs, o.warmup, std::max(3, o.frames / 2));
      pipeline.reuse_world_voxels(true);
      pipeline.world_voxel_compute_pixels(kWorldComputePixels);
      const double vox = r.stage_ms.count(stage::voxelize) ? r.stage_ms.at(stage::voxelize) : 0.0;
      const std::string grid =
          std::string(to_string(space)) +
          (space == VoxelSpace::world ? (kept ? "-kept" : compute_pixels > 0 ? "-rebuilt" : "-raster") : "");
      std::printf("%-10zu %-14s %9d %12.2f %10.2f %8.1f%%\n", field.triangle_count(), grid.c_str(), rs.voxel_res,
                  vox, r.frame_ms, 100.0 * vox / std::max(r.frame_ms, 1e-9));
      std::fflush(stdout);
      out["voxel_scaling"].push_back({{"triangles", field.triangle_count()}, {"grid", to_string(space)},
                                      {"kept", kept}, {"compute_pixels", space == VoxelSpace::world ? compute_pixels : 0},
                                      {"voxel_res", rs.voxel_res}, {"voxelize_ms", vox},
                                      {"frame_ms", r.frame_ms}});
    }
  }
}

// The paper's plot: frames per second against VPL count, one line per size and mode.
void draw_chart(const Options& o, const nlohmann::json& out, const std::string& renderer) {
  const std::string dat = o.chart_path + ".dat";
  std::ofstream d(dat);
  std::vector<std::string> series;
  for (Visibility vis : o.visibilities) {
    for (const Size& size : o.sizes) {
      for (const char* mode : {"multires", "full"}) {
        bool any = false;
        std::ostringstream block;
        for (const auto& row : out["rows"]) {
          if (row["size"] == size.w && row["height"] == size.h && row["mode"] == mode && row["visibility"] == to_string(vis)) {
            block << row["vpls"].get<int>() << " " << row["fps"].get<double>() << "\n";
            any = true;
          }
        }
        if (!any) continue;
        d << block.str() << "\n\n";
        series.push_back(std::string(mode) + " " + (size.w == size.h ? size.label() + "^2" : size.label()) +
                         (o.visibilities.size() > 1 ? std::string(", ") + to_string(vis) : ""));
      }
    }
  }
  d.close();
  std::ostringstream gp;
  gp << "set terminal pngcairo size 900,600; set output '" << o.chart_path << "';"
     << "set title 'arealight: frames per second against VPL count (" << renderer << ")';"
     << "set xlabel 'VPLs'; set ylabel 'frames per second'; set logscale xy; set grid;"
     << "set key outside right; plot ";
  for (std::size_t i = 0; i < series.size(); ++i) {
    gp << (i ? ", " : "") << "'" << dat << "' index " << i << " with linespoints lw 2 title '"
       << series[i] << "'";
  }
  const std::string cmd = "gnuplot -e \"" + gp.str() + "\" 2>&1";
  if (series.empty() || std::system(cmd.c_str()) != 0) {
    std::printf("chart not drawn (is gnuplot installed?)\n");
  } else {
    std::remove(dat.c_str());
    std::printf("wrote %s\n", o.chart_path.c_str());
  }
}

// The camera of frame i of the temporal study's path: the bench camera's eye orbiting its target
// about the vertical by `degrees_per_frame` a frame.
Camera path_camera(const Camera& start, int i, float degrees_per_frame) {
  Camera c = start;
  const glm::vec3 d = start.eye - start.target;
  const float a = glm::radians(degrees_per_frame * float(i));
  c.eye = start.target + glm::vec3(std::cos(a) * d.x + std::sin(a) * d.z, d.y, -std::sin(a) * d.x + std::cos(a) * d.z);
  return c;
}

// One pass along the path with temporal reuse off or on: frame times, texels reused, and the
// frames' radiance (to compare with the fresh frames).
struct PathRun {
  std::vector<double> ms;
  Run stages;  // each stage's median over the path
  std::vector<Image> radiance;
  double reused_share = 0.0;  // texels reused / texels marked, over the path
};

PathRun run_path(Pipeline& pipeline, GpuScene& gpu, const Scene& scene, RenderSettings rs, int frames,
                 float degrees_per_frame) {
  const Camera start = bench_camera(scene);
  RenderSettings warm = rs;
  // A frame with reuse on compiles the reproject stage's shader (GL); one with it off warms the
  // caches and leaves no history for the path's first frame.
  if (rs.temporal) pipeline.render(gpu, scene, start, warm);
  warm.temporal = false;
  pipeline.render(gpu, scene, start, warm);
  PathRun run;
  double reused = 0.0, marked = 0.0;
  std::map<std::string, std::vector<double>> stage_ms;
  for (int i = 0; i < frames; ++i) {
    Frame f = pipeline.render(gpu, scene, path_camera(start, i, degrees_per_frame), rs);
    run.ms.push_back(f.total_ms());
    for (const StageTiming& t : f.timings) {
      if (!stage_ms.count(t.name)) run.stages.stage_order.push_back(t.name);
      stage_ms[t.name].push_back(t.ms);
    }
    reused += double(f.stats.texels_reused);
    marked += f.stats.marked_fraction * double(rs.width) * double(rs.height);
    run.radiance.push_back(std::move(f.radiance));
  }
  for (auto& [name, v] : stage_ms) run.stages.stage_ms[name] = median(v);
  run.reused_share = marked > 0.0 ? reused / marked : 0.0;
  return run;
}

// Temporal reuse along a camera path on one backend, frame by frame against fresh frames (temporal
// off) of the same cameras and backend: the first size, the first VPL count, shadows.
void bench_temporal_on(Pipeline& pipeline, GpuScene& gpu, const Scene& scene, const Options& o, Backend backend,
                       nlohmann::json& out) {
  const Size size = o.sizes.empty() ? Size{256, 256} : o.sizes.front();
  RenderSettings rs = row_settings(o.base, size, o.vpl_counts.empty() ? 256 : o.vpl_counts.front(), Visibility::voxel);
  rs.backend = backend;
  const float step = 0.25f;  // degrees per frame: 15 over 60 frames
  std::printf("\ntemporal reuse along a %d-frame camera path (%s, %d VPLs, %s backend, voxel visibility, orbit %.2f deg/frame)\n",
              o.temporal_frames, size.label().c_str(), rs.vpls, to_string(backend), double(step));
  std::printf("%-9s %10s %10s %8s %8s %13s %12s  %s\n", "temporal", "mean_ms", "median_ms", "fps", "reused",
              "psnr_mean_db", "psnr_min_db", "stages (ms, medians)");
  if (!out.contains("temporal")) {
    out["temporal"] = {{"size", size.w}, {"height", size.h}, {"vpls", rs.vpls}, {"frames", o.temporal_frames},
                       {"degrees_per_frame", step}, {"rows", nlohmann::json::array()}};
  }
  rs.temporal = false;
  const PathRun fresh = run_path(pipeline, gpu, scene, rs, o.temporal_frames, step);
  rs.temporal = true;
  const PathRun reused = run_path(pipeline, gpu, scene, rs, o.temporal_frames, step);
  for (const PathRun* r : {&fresh, &reused}) {
    double sum_ms = 0.0, sum_db = 0.0, min_db = std::numeric_limits<double>::infinity();
    std::size_t finite = 0;
    nlohmann::json db = nlohmann::json::array();
    for (std::size_t i = 0; i < r->ms.size(); ++i) {
      sum_ms += r->ms[i];
      const double p = psnr_rgb(r->radiance[i], fresh.radiance[i], std::max(max_rgb(fresh.radiance[i]), 1e-6));
      db.push_back(std::isfinite(p) ? nlohmann::json(p) : nlohmann::json("inf"));
      min_db = std::min(min_db, p);
      if (std::isfinite(p)) {
        sum_db += p;
        ++finite;
      }
    }
    const double mean_ms = sum_ms / double(std::max<std::size_t>(1, r->ms.size()));
    // The mean over the frames that differ from the fresh ones (all equal: infinite).
    const double mean_db = finite ? sum_db / double(finite) : std::numeric_limits<double>::infinity();
    const bool on = r == &reused;
    std::printf("%-9s %10.2f %10.2f %8.2f %7.1f%% %13.2f %12.2f  %s\n", on ? "on" : "off", mean_ms, median(r->ms),
                1000.0 / std::max(mean_ms, 1e-6), 100.0 * r->reused_share, mean_db, min_db,
                stage_list(r->stages).c_str());
    out["temporal"]["rows"].push_back({{"backend", to_string(backend)}, {"temporal", on ? "on" : "off"},
                                       {"mean_ms", mean_ms}, {"median_ms", median(r->ms)},
                                       {"fps", 1000.0 / std::max(mean_ms, 1e-6)}, {"reused_share", r->reused_share},
                                       {"stages_ms", stage_json(r->stages)}, {"frame_ms", r->ms}, {"psnr_db", db}});
  }
  std::fflush(stdout);
}

// The temporal study on the backend --backend names, or for auto on both (cpu, then gl).
void bench_temporal(Pipeline& pipeline, GpuScene& gpu, const Scene& scene, const Options& o, nlohmann::json& out) {
  const std::vector<Backend> backends =
      o.base.backend == Backend::automatic ? std::vector<Backend>{Backend::cpu, Backend::gl}
                                           : std::vector<Backend>{o.base.backend};
  for (Backend b : backends) bench_temporal_on(pipeline, gpu, scene, o, b, out);
}

// The scene of --scene, or the demo; false (with a message) if the file does not load.
bool load_scene(const Options& o, Scene& scene, std::string& name) {
  name = "demo";
  if (o.scene_path.empty()) {
    scene = make_demo_scene();
    return true;
  }
  const GltfResult r = load_gltf_file(o.scene_path, scene);
  if (!r.ok) {
    std::cerr << "render_bench: " << o.scene_path << ": " << r.error << "\n";
    return false;
  }
  name = o.scene_path.substr(o.scene_path.find_last_of('/') + 1);
  return true;
}

void write_json(const nlohmann::json& out, const std::string& path) {
  std::ofstream(path) << out.dump(2) << "\n";
  std::printf("\nwrote %s\n", path.c_str());
}

}  // namespace
}  // namespace arealight

int main(int argc, char** argv) {
  using namespace arealight;
  keep_freed_frame_memory();
  Options o;
  if (!parse_options(argc, argv, o)) return 2;
  Scene scene;
  std::string scene_name;
  if (!load_scene(o, scene, scene_name)) return 1;
  std::unique_ptr<gl::Context> ctx = gl::Context::create();
  Pipeline pipeline(*ctx);
  std::shared_ptr<GpuScene> gpu = pipeline.upload(scene);
  const gl::ContextInfo& info = ctx->info();
  if (!o.moving.empty()) return bench_moving(pipeline, o.moving, o.base.backend, o.warmup, o.frames, o.json_path);

  nlohmann::json out;
  out["device"] = {{"vendor", info.vendor}, {"renderer", info.renderer}, {"version", info.version},
                   {"platform", info.platform}};
  out["scene"] = scene_name;
  out["triangles"] = scene.triangle_count();
  out["frames"] = o.frames;
  out["rows"] = nlohmann::json::array();
  std::printf("device: %s (%s)\nscene: %s, %zu triangles; median of %d frames after %d warm-up\n\n",
              info.renderer.c_str(), info.version.c_str(), scene_name.c_str(), scene.triangle_count(),
              o.frames, o.warmup);
  if (o.compare_backends) {
    bench_backends(pipeline, *gpu, scene, o, out);
    write_json(out, o.json_path);
    return 0;
  }
  bench_rows(pipeline, *gpu, scene, o, out);
  if (o.stencil_study) bench_stencil(pipeline, *gpu, scene, o, out);
  if (o.reference_size > 0) bench_reference(pipeline, *gpu, scene, o.reference_size, out);
  if (!o.voxel_scaling.empty()) bench_voxel_scaling(pipeline, o, out);
  if (o.temporal_frames > 0) bench_temporal(pipeline, *gpu, scene, o, out);
  write_json(out, o.json_path);
  if (!o.chart_path.empty()) draw_chart(o, out, info.renderer);
  return 0;
}
