// arealight: the command-line face of the renderer.
//   arealight render [options]     render one frame to a file (default: the demo scene)
//   arealight info                 print the GL context the renderer gets
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "renderer/frame.h"
#include "renderer/cpu/cpu_pipeline.h"
#include "renderer/gl/context.h"
#include "renderer/log.h"
#include "renderer/pipeline.h"
#include "renderer/reference/reference.h"
#include "renderer/scene/camera_spec.h"
#include "renderer/scene/demo.h"
#include "renderer/scene/gltf.h"
#include "renderer/scene/pose.h"
#include "renderer/settings.h"

namespace arealight {
namespace {

constexpr const char* kUsage = R"(usage: arealight <command> [options]

commands:
  render   render one frame to an image file
  info     print the GL context (platform, vendor, renderer, version)

render options:
  --scene FILE           .glb or .gltf (default: the built-in demo scene)
  --camera NAME          a camera of the scene
  --eye X,Y,Z --target X,Y,Z [--up X,Y,Z] [--fov DEG]
                         an explicit camera (default: the scene's first camera, else one
                         framing the scene's bounds)
  --size WxH             image size (default 512x512)
  --time SECONDS         scene time: the scene's node animations at that time (default 0)
@SETTINGS@  --view @VIEWS@
  --reference exact|converged
                         the CPU reference instead of the GPU: the same VPLs with exact
                         ray-triangle visibility, or 64x64 VPLs per light (ground truth)
  -o FILE                output .png, .jpg or .exr (EXR holds linear radiance; default render.png)
  --timings FILE.json    stage name to milliseconds
  --warm-up N            render N frames first and drop them, so the frame written and its
                         timings are warm (default 0: a one-shot frame, shaders compiled in it)
  --gpu N                EGL device index
)";

// kUsage with its settings lines from the settings table (renderer/settings.h): flag, value,
// help, default and range.
std::string usage() {
  std::string settings;
  for (const SettingInfo& i : setting_table()) {
    std::string value = i.type == SettingInfo::Type::integer ? "N" : i.type == SettingInfo::Type::number ? "X" : "";
    for (std::size_t k = 0; k < i.choices.size(); ++k) value += (k ? "|" : "") + i.choices[k];
    std::string head = "  " + i.flag + " " + value;
    head += head.size() < 25 ? std::string(25 - head.size(), ' ') : "\n" + std::string(25, ' ');
    const std::string text = i.help + " (default " + i.default_text() +
                             (i.type == SettingInfo::Type::choice ? "" : "; " + i.allowed()) + ")";
    // Words wrapped at 100 columns, continued under the first.
    std::string line = head;
    std::istringstream words(text);
    std::string word;
    bool first = true;
    while (words >> word) {
      if (!first && line.size() + 1 + word.size() > 100) {
        settings += line + "\n";
        line = std::string(25, ' ');
        first = true;
      }
      line += (first ? "" : " ") + word;
      first = false;
    }
    settings += line + "\n";
  }
  std::string views;
  for (const std::string& v : view_names()) views += (views.empty() ? "" : "|") + v;
  std::string out = kUsage;
  out.replace(out.find("@SETTINGS@"), 10, settings);
  out.replace(out.find("@VIEWS@"), 7, views);
  return out;
}

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

glm::vec3 parse_vec3(const std::string& flag, const std::string& v) {
  glm::vec3 out;
  char extra = 0;
  if (std::sscanf(v.c_str(), "%f,%f,%f%c", &out.x, &out.y, &out.z, &extra) != 3) {
    throw UsageError(flag + " wants X,Y,Z (three comma-separated numbers), got '" + v + "'");
  }
  return out;
}

double parse_number(const std::string& flag, const std::string& v) {
  char* end = nullptr;
  const double d = std::strtod(v.c_str(), &end);
  if (v.empty() || *end != '\0') throw UsageError(flag + " wants a number, got '" + v + "'");
  return d;
}

int parse_int(const std::string& flag, const std::string& v) {
  char* end = nullptr;
  const long n = std::strtol(v.c_str(), &end, 10);
  if (v.empty() || *end != '\0' || n < -1000000000L || n > 1000000000L) {
    throw UsageError(flag + " wants a whole number, got '" + v + "'");
  }
  return int(n);
}

template <typename E>
E parse_enum(const std::string& flag, const std::string& v) {
  E out{};
  if (!parse(v, out)) throw UsageError(flag + ": unknown value '" + v + "'");
  return out;
}

struct RenderArgs {
  std::string scene_path;
  std::string camera_name;
  std::optional<glm::vec3> eye, target, up;
  std::optional<float> fov;
  RenderSettings settings;
  std::string output = "render.png";
  std::string timings_path;
  int warm_up = 0;  // frames rendered and dropped before the one written
  int gpu = -1;
  std::optional<ReferenceMode> reference;
  double time = 0.0;  // scene time, seconds
};

RenderArgs parse_render_args(const std::vector<std::string>& args) {
  RenderArgs r;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&]() -> const std::string& {
      if (i + 1 >= args.size()) throw UsageError(a + " needs a value");
      return args[++i];
    };
    RenderSettings& s = r.settings;
    if (a == "--scene") r.scene_path = value();
    else if (a == "--camera") r.camera_name = value();
    else if (a == "--eye") r.eye = parse_vec3(a, value());
    else if (a == "--target") r.target = parse_vec3(a, value());
    else if (a == "--up") r.up = parse_vec3(a, value());
    else if (a == "--fov") r.fov = float(parse_number(a, value()));
    else if (a == "--time") {
      r.time = parse_number(a, value());
      if (!(r.time >= 0.0 && r.time <= 1e9)) throw UsageError("--time must be in [0, 1e9] seconds");
    }
    else if (a == "--size") {
      const std::string& v = value();
      char extra = 0;
      if (std::sscanf(v.c_str(), "%dx%d%c", &s.width, &s.height, &extra) != 2) {
        throw UsageError("--size wants WxH (e.g. 512x512), got '" + v + "'");
      }
    } else if (const SettingInfo* info = find_setting_flag(a)) {
      std::string message;
      if (!set_setting_text(s, *info, value(), message)) throw UsageError(a + ": " + message);
    }
    else if (a == "--view") s.view = parse_enum<View>(a, value());
    else if (a == "-o" || a == "--output") r.output = value();
    else if (a == "--timings") r.timings_path = value();
    else if (a == "--warm-up") {
      r.warm_up = parse_int(a, value());
      if (r.warm_up < 0 || r.warm_up > 100) throw UsageError("--warm-up wants a whole number in [0, 100]");
    }
    else if (a == "--gpu") r.gpu = parse_int(a, value());
    else if (a == "--reference") {
      ReferenceMode m;
      const std::string& v = value();
      if (!parse(v, m)) throw UsageError("--reference: unknown value '" + v + "' (exact or converged)");
      r.reference = m;
    } else throw UsageError("unknown option '" + a + "'");
  }
  if (r.eye.has_value() != r.target.has_value()) {
    throw UsageError("--eye and --target go together");
  }
  if (r.eye && !r.camera_name.empty()) throw UsageError("--camera and --eye/--target exclude each other");
  std::string field, message;
  if (!validate(r.settings, field, message)) {
    const SettingInfo* info = find_setting(field);
    throw UsageError((info ? info->flag : field == "width" || field == "height" ? "--size" : "--" + field) + ": " +
                     message);
  }
  ImageFormat f;
  if (!image_format_from_path(r.output, f)) {
    throw UsageError("-o " + r.output + ": the name must end in .png, .jpg/.jpeg or .exr");
  }
  return r;
}

// The shared rule (renderer/scene/camera_spec.h), its errors named by the flag at fault.
Camera choose_camera(const Scene& scene, const RenderArgs& r) {
  CameraSpec spec;
  if (!r.camera_name.empty()) spec.name = r.camera_name;
  spec.eye = r.eye;
  spec.target = r.target;
  spec.up = r.up;
  spec.fov = r.fov;
  try {
    return resolve_camera(scene, spec, float(r.settings.width) / float(r.settings.height));
  } catch (const CameraError& e) {
    if (e.field == "camera") throw UsageError("--camera " + r.camera_name + ": " + e.what());
    if (e.field == "target") throw UsageError("--eye and --target are the same point");
    throw UsageError("--" + e.field + ": " + e.what());
  }
}

// Writes `image` to --output; false (said on stderr) when it cannot.
bool write_output(const RenderArgs& r, const Image& image) {
  std::string error;
  if (write_image_file(r.output, image, error)) return true;
  std::cerr << "arealight: writing " << r.output << ": " << error << "\n";
  return false;
}

ImageFormat output_format(const RenderArgs& r) {
  ImageFormat fmt;
  image_format_from_path(r.output, fmt);
  return fmt;
}

// --reference: the CPU reference of the posed scene, written to --output.
int render_reference_frame(const Scene& posed, const Camera& cam, const RenderArgs& r) {
  if (r.settings.view != View::final && r.settings.view != View::visibility) {
    throw UsageError("--reference draws the final or the visibility view only");
  }
  ReferenceOptions ro;
  ro.mode = *r.reference;
  ro.visibility = r.settings.visibility == Visibility::voxel;
  // Long renders (the converged mode) say how far they are, every tenth of the image.
  int last_tenth = 0;
  ro.progress = [&last_tenth](double done) {
    const int tenth = int(done * 10.0);
    if (tenth > last_tenth && tenth < 10) {
      last_tenth = tenth;
      std::cerr << "reference: " << tenth * 10 << "%\n";
    }
  };
  const ReferenceImage ref = render_reference(posed, cam, r.settings, ro);
  const Image& out = r.settings.view == View::visibility       ? ref.visibility
                     : output_format(r) == ImageFormat::exr ? ref.radiance
                                                              : ref.image;
  if (!write_output(r, out)) return 1;
  std::cout << "wrote " << r.output << " (CPU reference, " << to_string(*r.reference) << ", "
            << ref.vpl_count << " VPLs) reference=" << ref.ms << "ms\n";
  return 0;
}

// A rendered frame written to --output, its line on stdout and its --timings file.
int write_frame(const Frame& frame, const RenderArgs& r) {
  const bool exr = output_format(r) == ImageFormat::exr;
  if (!write_output(r, exr && !frame.radiance.empty() ? frame.radiance : frame.image)) return 1;
  std::ostringstream line;
  line << "wrote " << r.output << " (" << r.settings.width << "x" << r.settings.height << ", "
       << frame.stats.vpl_count << " VPLs, " << to_string(r.settings.mode) << ", backend "
       << to_string(frame.backend) << ")";
  for (const StageTiming& t : frame.timings) line << " " << t.name << "=" << t.ms << "ms";
  std::cout << line.str() << "\n";
  if (!r.timings_path.empty()) {
    nlohmann::json j = nlohmann::json::object();
    for (const StageTiming& t : frame.timings) j[t.name] = t.ms;
    std::ofstream f(r.timings_path);
    f << j.dump(2) << "\n";
    if (!f) {
      std::cerr << "arealight: cannot write " << r.timings_path << "\n";
      return 1;
    }
  }
  return 0;
}

int cmd_render(const std::vector<std::string>& args) {
  const RenderArgs r = parse_render_args(args);
  Scene scene;
  if (r.scene_path.empty()) {
    scene = make_demo_scene();
  } else {
    const GltfResult res = load_gltf_file(r.scene_path, scene);
    if (!res.ok) {
      std::cerr << "arealight: " << r.scene_path << ": " << res.error << "\n";
      return 1;
    }
    for (const std::string& w : res.warnings) log_warn(r.scene_path + ": " + w);
  }
  const Camera cam = choose_camera(scene, r);
  // The camera comes from the scene as loaded; the geometry stands as it does at --time.
  ScenePoser poser;
  const Scene& posed = poser.pose(scene, r.time);
  if (r.reference) return render_reference_frame(posed, cam, r);
  // --warm-up N: N frames rendered first and dropped, so the frame written (and its --timings)
  // is a warm one, as a daemon's are: the scene's GPU and Embree copies built, shaders compiled.
  Frame frame;
  if (r.settings.backend == Backend::cpu) {
    std::shared_ptr<RayScene> rays;  // no GL context needed
    for (int k = 0; k <= r.warm_up; ++k) frame = render_cpu(posed, cam, r.settings, &rays);
  } else {
    gl::ContextOptions opts;
    opts.gpu_index = r.gpu;
    std::unique_ptr<gl::Context> ctx = gl::Context::create(opts);
    Pipeline pipeline(*ctx);
    std::shared_ptr<GpuScene> gpu = pipeline.upload(posed);
    for (int k = 0; k <= r.warm_up; ++k) frame = pipeline.render(*gpu, posed, cam, r.settings);
  }
  return write_frame(frame, r);
}

int cmd_info(const std::vector<std::string>& args) {
  gl::ContextOptions opts;
  for (std::size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "--gpu" && i + 1 < args.size()) opts.gpu_index = parse_int("--gpu", args[++i]);
    else throw UsageError("unknown option '" + args[i] + "'");
  }
  std::unique_ptr<gl::Context> ctx = gl::Context::create(opts);
  const gl::ContextInfo& info = ctx->info();
  std::cout << "platform: " << info.platform << "\ndevice: " << info.device << "\nvendor: "
            << info.vendor << "\nrenderer: " << info.renderer << "\nversion: " << info.version
            << "\nsoftware: " << (info.software ? "yes" : "no") << "\n";
  return 0;
}

}  // namespace
}  // namespace arealight

int main(int argc, char** argv) {
  using namespace arealight;
  keep_freed_frame_memory();
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty() || args[0] == "-h" || args[0] == "--help" || args[0] == "help") {
    std::cout << usage();
    return args.empty() ? 2 : 0;
  }
  const std::string cmd = args[0];
  args.erase(args.begin());
  try {
    if (cmd == "render") return cmd_render(args);
    if (cmd == "info") return cmd_info(args);
    std::cerr << "arealight: unknown command '" << cmd << "'\n\n" << usage();
    return 2;
  } catch (const UsageError& e) {
    std::cerr << "arealight " << cmd << ": " << e.what() << "\n(see arealight --help)\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "arealight " << cmd << ": " << e.what() << "\n";
    return 1;
  }
}
