#include "renderer/settings.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iterator>
#include <type_traits>
#include <utility>

namespace arealight {

namespace {

std::string format_number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

// One table per enum keeps to_string and parse from drifting apart.
template <typename E>
struct Named {
  E value;
  const char* name;
};

constexpr Named<RenderMode> kModes[] = {{RenderMode::multires, "multires"},
                                        {RenderMode::full, "full"}};
constexpr Named<View> kViews[] = {
    {View::final, "final"},           {View::albedo, "albedo"},
    {View::normal, "normal"},         {View::depth, "depth"},
    {View::emission, "emission"},     {View::levels, "levels"},
    {View::refinement, "refinement"}, {View::discontinuities, "discontinuities"},
    {View::irradiance, "irradiance"}, {View::visibility, "visibility"}};
constexpr Named<Visibility> kVisibilities[] = {{Visibility::none, "none"},
                                               {Visibility::voxel, "voxel"}};
constexpr Named<VoxelSpace> kVoxelSpaces[] = {{VoxelSpace::frustum, "frustum"},
                                              {VoxelSpace::world, "world"}};
constexpr Named<March> kMarches[] = {{March::jitter, "jitter"}, {March::dda, "dda"}};
constexpr Named<bool> kOnOff[] = {{false, "off"}, {true, "on"}};
constexpr Named<Backend> kBackends[] = {
    {Backend::automatic, "auto"}, {Backend::gl, "gl"}, {Backend::cpu, "cpu"}};

template <typename E, std::size_t N>
const char* name_of(const Named<E> (&table)[N], E v) {
  for (const auto& t : table) {
    if (t.value == v) return t.name;
  }
  return "unknown";
}

template <typename E, std::size_t N>
bool value_of(const Named<E> (&table)[N], const std::string& s, E& out) {
  for (const auto& t : table) {
    if (s == t.name) {
      out = t.value;
      return true;
    }
  }
  return false;
}

// An integer or float member in [lo, hi], or with `positive` any finite number > lo (no maximum).
template <typename T>
SettingInfo number_row(const char* name, const char* flag, T RenderSettings::*m, double lo, double hi,
                       bool positive, const char* help) {
  SettingInfo r;
  r.name = name;
  r.flag = flag;
  r.type = std::is_integral_v<T> ? SettingInfo::Type::integer : SettingInfo::Type::number;
  r.min = lo;
  r.max = hi;
  r.above_min = positive;
  r.has_max = !positive;
  r.help = help;
  r.number = [m](const RenderSettings& s) { return double(s.*m); };
  r.set_number = [m](RenderSettings& s, double v) { s.*m = T(v); };
  return r;
}

SettingInfo int_row(const char* name, const char* flag, int RenderSettings::*m, int lo, int hi, const char* help) {
  return number_row(name, flag, m, lo, hi, false, help);
}

SettingInfo float_row(const char* name, const char* flag, float RenderSettings::*m, double lo, double hi,
                      bool positive, const char* help) {
  return number_row(name, flag, m, lo, hi, positive, help);
}

template <typename E, std::size_t N>
SettingInfo choice_row(const char* name, const char* flag, E RenderSettings::*m, const Named<E> (&table)[N],
                       const char* help) {
  SettingInfo r;
  r.name = name;
  r.flag = flag;
  r.type = SettingInfo::Type::choice;
  for (const auto& t : table) r.choices.push_back(t.name);
  r.help = help;
  r.choice = [m, &table](const RenderSettings& s) { return std::string(name_of(table, s.*m)); };
  r.set_choice = [m, &table](RenderSettings& s, const std::string& v) { return value_of(table, v, s.*m); };
  return r;
}

std::vector<SettingInfo> make_table() {
  using S = RenderSettings;
  constexpr bool kPositive = true;
  return {
      choice_row("mode", "--mode", &S::mode, kModes,
                 "multires: the lighting hierarchy; full: every pixel at full resolution (the baseline)"),
      int_row("vpls", "--vpls", &S::vpls, 1, limits::kMaxVpls, "virtual point lights over all area lights"),
      int_row("levels", "--levels", &S::levels, 0, limits::kMaxLevels, "multiresolution levels 0..N"),
      int_row("coarsest_texels", "--coarsest-texels", &S::coarsest_texels, 1, limits::kMaxSize,
              "the coarsest level keeps at least this many texels across the image's smaller side"),
      float_row("depth_threshold", "--depth-threshold", &S::depth_threshold, 0.0, 0.0, kPositive,
                "relative depth step between neighbours that marks a discontinuity"),
      float_row("normal_threshold", "--normal-threshold", &S::normal_threshold, 0.0, 0.0, kPositive,
                "1 - cos of the normal turn between neighbours that marks a crease"),
      float_row("normal_spread", "--normal-spread", &S::normal_spread, 0.0, 0.0, kPositive,
                "per-component normal range within a coarse footprint that refines it"),
      choice_row("visibility", "--visibility", &S::visibility, kVisibilities,
                 "none: no shadows; voxel: soft shadows by marching the voxel grid"),
      choice_row("voxels", "--voxels", &S::voxels, kVoxelSpaces,
                 "world: a grid over the scene's bounds (occluders outside the view too); frustum: the paper's slicemap"),
      int_row("voxel_res", "--voxel-res", &S::voxel_res, limits::kMinVoxelRes, limits::kMaxVoxelRes,
              "voxels across the grid"),
      int_row("march_samples", "--march-samples", &S::march_samples, 1, limits::kMaxMarchSamples,
              "points the jittered march tests along a segment"),
      choice_row("march", "--march", &S::march, kMarches,
                 "dda walks every voxel a segment crosses; jitter tests march_samples points and may miss thin surfaces"),
      float_row("visibility_threshold", "--visibility-threshold", &S::visibility_threshold, 0.0, 1.0, false,
                "share of 32 sampled VPLs whose visibility must differ between neighbouring texels to refine them (0: off)"),
      int_row("visibility_level", "--visibility-level", &S::visibility_level, 1, limits::kMaxLevels,
              "level at which visibility is compared (past the coarsest: the coarsest)"),
      float_row("exposure", "--exposure", &S::exposure, 0.0, 0.0, kPositive,
                "multiplies the radiance before tone mapping"),
      int_row("samples", "--samples", &S::samples, 1, limits::kMaxSamples,
              "anti-aliasing: samples per pixel at sub-pixel offsets, averaged in linear radiance"),
      int_row("visibility_samples", "--visibility-samples", &S::visibility_samples, 0, limits::kMaxVpls,
              "visibility directions per light: blocks of its VPLs share one test towards the block's centre; 0 tests every VPL"),
      choice_row("backend", "--backend", &S::backend, kBackends,
                 "gl: the GL pipeline; cpu: the same hierarchy on the CPU with Embree shadow rays; "
                 "auto: cpu on software GL, else gl"),
      choice_row("temporal", "--temporal", &S::temporal, kOnOff,
                 "on: reuses the previous frame's lighting where its depth and normal agree, and gathers only "
                 "the rest (gl: multires frames of 1 sample)"),
      int_row("interleave", "--interleave", &S::interleave, 1, limits::kMaxInterleave,
              "cpu: each texel of a k x k block gathers one of k^2 VPL subsets, joined by a geometry-aware "
              "filter; 1: off"),
  };
}

}  // namespace

std::string SettingInfo::allowed() const {
  switch (type) {
    case Type::integer:
      return "an integer in [" + format_number(min) + ", " + format_number(max) + "]";
    case Type::number:
      if (above_min && !has_max) return "a finite number > " + format_number(min);
      return "a number in [" + format_number(min) + ", " + format_number(max) + "]";
    case Type::choice: {
      std::string out = "one of ";
      for (std::size_t i = 0; i < choices.size(); ++i) out += (i ? ", " : "") + choices[i];
      return out;
    }
  }
  return {};
}

std::string SettingInfo::default_text() const {
  const RenderSettings d;
  if (type == Type::choice) return choice(d);
  return format_number(number(d));
}

bool SettingInfo::valid(const RenderSettings& s) const {
  if (type == Type::choice) return true;  // an enum member always holds a named value
  const double v = number(s);
  if (!std::isfinite(v)) return false;
  if (above_min ? !(v > min) : !(v >= min)) return false;
  return !has_max || v <= max;
}

const std::vector<SettingInfo>& setting_table() {
  static const std::vector<SettingInfo> table = make_table();
  return table;
}

const SettingInfo* find_setting(const std::string& name) {
  for (const SettingInfo& i : setting_table())
    if (i.name == name) return &i;
  return nullptr;
}

const SettingInfo* find_setting_flag(const std::string& flag) {
  for (const SettingInfo& i : setting_table())
    if (i.flag == flag) return &i;
  return nullptr;
}

bool set_setting_text(RenderSettings& s, const SettingInfo& info, const std::string& text, std::string& message) {
  if (info.type == SettingInfo::Type::choice) {
    if (info.set_choice(s, text)) return true;
    message = "must be " + info.allowed() + ", got '" + text + "'";
    return false;
  }
  char* end = nullptr;
  if (info.type == SettingInfo::Type::integer) {
    const long long n = std::strtoll(text.c_str(), &end, 10);
    if (text.empty() || *end != '\0' || n < -1000000000LL || n > 1000000000LL) {
      message = "must be " + info.allowed() + ", got '" + text + "'";
      return false;
    }
    info.set_number(s, double(n));
    return true;
  }
  const double d = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0' || !std::isfinite(d)) {
    message = "must be " + info.allowed() + ", got '" + text + "'";
    return false;
  }
  info.set_number(s, d);
  return true;
}

bool validate(const RenderSettings& s, std::string& field, std::string& message) {
  for (const auto& [name, v] : {std::pair<const char*, int>{"width", s.width}, {"height", s.height}}) {
    if (v < 1 || v > limits::kMaxSize) {
      field = name;
      message = std::string(name) + " must be an integer in [1, " + std::to_string(limits::kMaxSize) + "], got " +
                std::to_string(v);
      return false;
    }
  }
  for (const SettingInfo& i : setting_table()) {
    if (i.valid(s)) continue;
    field = i.name;
    message = i.name + " must be " + i.allowed();
    if (i.type == SettingInfo::Type::integer) message += ", got " + format_number(i.number(s));
    return false;
  }
  return true;
}

std::vector<std::string> view_names() {
  std::vector<std::string> out;
  for (const auto& v : kViews) out.push_back(v.name);
  return out;
}

const char* to_string(RenderMode m) { return name_of(kModes, m); }
const char* to_string(View v) { return name_of(kViews, v); }
const char* to_string(Visibility v) { return name_of(kVisibilities, v); }
const char* to_string(VoxelSpace v) { return name_of(kVoxelSpaces, v); }
const char* to_string(March m) { return name_of(kMarches, m); }
const char* to_string(Backend b) { return name_of(kBackends, b); }
bool parse(const std::string& s, RenderMode& out) { return value_of(kModes, s, out); }
bool parse(const std::string& s, View& out) { return value_of(kViews, s, out); }
bool parse(const std::string& s, Visibility& out) { return value_of(kVisibilities, s, out); }
bool parse(const std::string& s, VoxelSpace& out) { return value_of(kVoxelSpaces, s, out); }
bool parse(const std::string& s, March& out) { return value_of(kMarches, s, out); }
bool parse(const std::string& s, Backend& out) { return value_of(kBackends, s, out); }

Backend resolve_backend(const RenderSettings& s, bool software_gl) {
  if (s.backend != Backend::automatic) return s.backend;
  // docs/benchmarks.md: on llvmpipe the CPU backend is faster on every frame, with shadows or
  // without, one sample or several, and no further from the exact reference; its debug views show
  // what GL's do (CpuBackendTest.EveryViewAgreesWithTheGlPipelinesWithoutShadows).
  return software_gl ? Backend::cpu : Backend::gl;
}

}  // namespace arealight
