// Every tunable of the technique, with its default in exactly one place. The command line and the
// HTTP API both fill this struct and call validate().
#pragma once

#include <functional>
#include <string>
#include <vector>

namespace arealight {

enum class RenderMode { multires, full };
enum class View {
  final,
  albedo,
  normal,
  depth,
  emission,
  levels,           // each pixel coloured by the level whose lighting it used (multires)
  refinement,       // the multiresolution buffer with its marked texels (multires)
  discontinuities,  // depth and normal discontinuity marks (multires)
  irradiance,       // linear irradiance gathered from the VPLs (no albedo), for checks
  visibility,       // share of the unshadowed irradiance each pixel gets (1 without visibility)
};
enum class Visibility { none, voxel };
enum class VoxelSpace { frustum, world };
enum class March { jitter, dda };
// Where the frame is rendered: gl, the GL pipeline (GPU, or llvmpipe without one); cpu, the same
// hierarchy on the CPU (G-buffer by primary rays, gather with Embree shadow rays at the marked
// texels: renderer/cpu/); automatic ("auto"): see resolve_backend.
enum class Backend { automatic, gl, cpu };

struct RenderSettings {
  int width = 512;
  int height = 512;
  int vpls = 256;  // virtual point lights over all area lights (a 16x16 grid for one light)
  RenderMode mode = RenderMode::multires;
  int levels = 6;                 // multiresolution levels 0..levels
  // ...but the coarsest level keeps at least this many texels across the image's smaller side, so
  // the interpolation of coarse levels stays within what a smooth area light's irradiance allows
  // (at 1024 pixels: level 4; at 256: level 2). 64 was chosen against Cycles (docs/validation.md).
  int coarsest_texels = 64;
  float depth_threshold = 0.1f;   // relative depth step that marks a discontinuity at level 1
  float normal_threshold = 0.1f;  // 1 - cos of the normal turn that marks a crease
  // A coarse footprint whose normals span more than this (per component) is refined, so curved
  // surfaces get resolution even without a crease between neighbouring pixels.
  float normal_spread = 0.4f;
  Visibility visibility = Visibility::voxel;
  // world: a grid over the scene's bounds (holds occluders outside the view); frustum: the
  // paper's camera-space slicemap.
  VoxelSpace voxels = VoxelSpace::world;
  int voxel_res = 256;
  int march_samples = 8;  // jittered march only
  // Visibility directions per light: its VPLs are grouped in square blocks of the light's grid, about
  // this many, each block sharing one visibility test towards its centre; 0 tests every VPL. The
  // same directions at any VPL count, so light converges as VPLs are added, and the visibility
  // cost stays put (docs/validation.md measured the quality).
  int visibility_samples = 32;
  // dda walks every voxel a segment crosses, so no surface is stepped over; jitter (the paper's
  // sampled march) tests march_samples points: cheaper, but it misses thin and open surfaces.
  March march = March::dda;
  // Visibility refinement: texels of level `visibility_level` whose visibility of 32 sampled VPLs
  // differs from a neighbour's in more than this share of them are split (0 turns it off).
  float visibility_threshold = 0.1f;
  int visibility_level = 3;
  float exposure = 1.0f;
  // Anti-aliasing: samples per pixel, at sub-pixel offsets, averaged in linear radiance. Each
  // costs about a frame without voxelization; docs/validation.md measured the default.
  int samples = 1;
  View view = View::final;
  // auto: the CPU pipeline on software GL (docs/benchmarks.md measured it faster than llvmpipe on
  // every frame, and closer to Cycles with shadows), the GL pipeline on a GPU.
  Backend backend = Backend::automatic;
  // Temporal reuse: a texel whose surface the previous frame saw at the same depth and normal
  // (renderer/technique/temporal.h's rule and thresholds) takes that frame's lighting instead of
  // being gathered again, while the lights, textures, geometry and other settings are unchanged.
  // Both backends; on GL, multiresolution frames of one sample a pixel only (full resolution and
  // anti-aliased frames ignore it). Off by default: docs/benchmarks.md measured what it costs in
  // dB along a camera path.
  bool temporal = false;
  // Interleaved sampling (CPU backend; GL ignores it): the texels of each k x k block of a level
  // gather one of k^2 subsets of the VPLs each, weighted k^2, and a geometry-aware filter over the
  // block joins them (renderer/cpu/interleave.h). 1: off, every texel gathers every VPL. Off by
  // default: docs/validation.md measured what it costs in dB for the time it saves.
  int interleave = 1;
};

// The backend a frame with settings `s` runs on: s.backend itself, or for auto the one that wins on
// this context (`software_gl`: llvmpipe or another software rasteriser): cpu there, else gl.
Backend resolve_backend(const RenderSettings& s, bool software_gl);

namespace limits {
inline constexpr int kMaxVpls = 4096;
inline constexpr int kMaxSize = 8192;
inline constexpr int kMaxLevels = 8;
inline constexpr int kMinVoxelRes = 16;
inline constexpr int kMaxVoxelRes = 512;
inline constexpr int kMaxMarchSamples = 64;
inline constexpr int kMaxSamples = 16;
inline constexpr int kMaxInterleave = 4;
}  // namespace limits

// One row per setting of the API's "settings" object: everything the JSON bodies and answers, the
// stream query strings, the command line, its --help and proto/schemas/settings.json know of it
// (tests hold the schema to this table). Defaults are RenderSettings' member initialisers above.
// A new setting is a member above, a row in settings.cpp's table, and the code that uses it.
struct SettingInfo {
  enum class Type { integer, number, choice };
  std::string name;  // as the API and query strings spell it: "normal_spread"
  std::string flag;  // as the command line does: "--normal-spread"
  Type type = Type::integer;
  // integer, number: the allowed range; `above_min`: min itself excluded; `has_max`: false for none
  double min = 0.0, max = 0.0;
  bool above_min = false;
  bool has_max = true;
  std::vector<std::string> choices;  // choice: the names parse() accepts, in order
  std::string help;                  // one line
  // integer and number: the value as a double, and setting it (rounded into the member's type).
  std::function<double(const RenderSettings&)> number;
  std::function<void(RenderSettings&, double)> set_number;
  // choice: the value's name, and setting it by name (false for an unknown name).
  std::function<std::string(const RenderSettings&)> choice;
  std::function<bool(RenderSettings&, const std::string&)> set_choice;

  // What a value must be: "an integer in [1, 4096]", "a number > 0", "one of multires, full".
  std::string allowed() const;
  // The default, as the API writes it: "256", "0.4", "multires".
  std::string default_text() const;
  // Whether `s` holds an allowed value of this setting.
  bool valid(const RenderSettings& s) const;
};
const std::vector<SettingInfo>& setting_table();
const SettingInfo* find_setting(const std::string& name);          // by API name; null if none
const SettingInfo* find_setting_flag(const std::string& flag);     // by command-line flag
// Sets a setting from text (command line, query strings): false, with `message` saying what is
// allowed, when the text is not a value of its type. Ranges are validate()'s.
bool set_setting_text(RenderSettings& s, const SettingInfo& info, const std::string& text,
                      std::string& message);

// Checks ranges. On failure returns false, with `field` the setting's name as the API spells it
// (e.g. "vpls") and `message` saying what is allowed.
bool validate(const RenderSettings& s, std::string& field, std::string& message);

// Names as the command line and the API spell them; parse_* return false for an unknown name.
const char* to_string(RenderMode m);
const char* to_string(View v);
const char* to_string(Visibility v);
const char* to_string(VoxelSpace v);
const char* to_string(March m);
const char* to_string(Backend b);
// Every view's name, in the order of the enum.
std::vector<std::string> view_names();
bool parse(const std::string& s, RenderMode& out);
bool parse(const std::string& s, View& out);
bool parse(const std::string& s, Visibility& out);
bool parse(const std::string& s, VoxelSpace& out);
bool parse(const std::string& s, March& out);
bool parse(const std::string& s, Backend& out);

}  // namespace arealight
