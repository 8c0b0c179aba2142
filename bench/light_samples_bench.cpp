// The light samples pass alone: each VPL's radiance read from a quad light's emissive texture,
// on the GPU (LightSamplesPass, timed by finishing the GL queue: see DESIGN.md on llvmpipe's
// timers) and on the CPU (fill_vpl_radiance_cpu). Prints a table and, with --json, writes it.
//   light_samples_bench [--texture 256,1024] [--vpls 256,1024] [--frames 20] [--json FILE]
#include <epoxy/gl.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "renderer/gl/context.h"
#include "renderer/gl/gpu_scene.h"
#include "renderer/gl/program.h"
#include "renderer/technique/light_sampling.h"
#include "renderer/passes/light_samples_pass.h"
#include "renderer/scene/build.h"

namespace {

std::vector<int> parse_list(const std::string& s) {
  std::vector<int> out;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, ',')) out.push_back(std::atoi(item.c_str()));
  return out;
}

// A floor under a square light whose texture is noise (every cell's mean differs).
arealight::Scene make_scene(int texture) {
  using namespace arealight;
  Scene s;
  add_quad(s, "floor", add_material(s, "floor", glm::vec3(0.7f), 0.8f), {-2, 0, 2}, {2, 0, 2},
           {2, 0, -2}, {-2, 0, -2});
  Texture t;
  t.name = "noise";
  t.image = Image::make_u8(texture, texture);
  std::uint32_t state = 12345u;
  for (std::uint8_t& v : t.image.rgba8)
    v = std::uint8_t((state = state * 1664525u + 1013904223u) >> 24);
  s.textures.push_back(std::move(t));
  s.add_rect_light("light", {0, 1.5f, 0}, {0, -1, 0}, {0, 0, 1}, {1, 1}, glm::vec3(1.0f), 4.0f, 0);
  s.finalize();
  return s;
}

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

int main(int argc, char** argv) {
  using namespace arealight;
  std::vector<int> textures{256, 1024}, vpls{256, 1024};
  int frames = 20;
  std::string json_path;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--texture")
      textures = parse_list(argv[i + 1]);
    else if (a == "--vpls")
      vpls = parse_list(argv[i + 1]);
    else if (a == "--frames")
      frames = std::max(1, std::atoi(argv[i + 1]));
    else if (a == "--json")
      json_path = argv[i + 1];
    else {
      std::fprintf(stderr, "light_samples_bench: unknown option %s\n", a.c_str());
      return 2;
    }
  }
  auto context = gl::Context::create();
  gl::ProgramCache programs;
  nlohmann::json rows = nlohmann::json::array();
  std::printf("%8s %6s %12s %12s\n", "texture", "vpls", "gpu_pass_ms", "cpu_fill_ms");
  for (const int tex : textures) {
    const Scene scene = make_scene(tex);
    GpuScene gpu(scene);
    for (const int n : vpls) {
      LightSampling sampling = place_vpls(scene, n);
      LightSamplesPass pass;
      for (int w = 0; w < 2; ++w) pass.run(programs, {scene, gpu, sampling});  // compile, allocate
      glFinish();
      auto t0 = std::chrono::steady_clock::now();
      for (int f = 0; f < frames; ++f) {
        pass.invalidate();  // the pass itself, not the frames it skips
        pass.run(programs, {scene, gpu, sampling});
      }
      glFinish();
      const double gpu_ms = ms_since(t0) / frames;
      t0 = std::chrono::steady_clock::now();
      for (int f = 0; f < frames; ++f) fill_vpl_radiance_cpu(scene, sampling);
      const double cpu_ms = ms_since(t0) / frames;
      std::printf("%8d %6zu %12.3f %12.3f\n", tex, sampling.vpls.size(), gpu_ms, cpu_ms);
      rows.push_back({{"texture", tex},
                      {"vpls", sampling.vpls.size()},
                      {"gpu_pass_ms", gpu_ms},
                      {"cpu_fill_ms", cpu_ms}});
    }
  }
  if (!json_path.empty())
    std::ofstream(json_path)
        << nlohmann::json{{"renderer", context->info().renderer}, {"rows", rows}}.dump(2) << "\n";
  return 0;
}
