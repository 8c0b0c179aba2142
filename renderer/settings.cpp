#include "renderer/settings.h"

#include <cmath>
#include <iterator>

namespace arealight {

namespace {

bool int_in(int v, int lo, int hi, const char* name, std::string& field, std::string& message) {
  if (v >= lo && v <= hi) return true;
  field = name;
  message = std::string(name) + " must be an integer in [" + std::to_string(lo) + ", " +
            std::to_string(hi) + "], got " + std::to_string(v);
  return false;
}

bool positive_finite(float v, const char* name, std::string& field, std::string& message) {
  if (std::isfinite(v) && v > 0.0f) return true;
  field = name;
  message = std::string(name) + " must be a finite number > 0";
  return false;
}

bool float_in(float v, float lo, float hi, const char* name, std::string& field, std::string& message) {
  if (std::isfinite(v) && v >= lo && v <= hi) return true;
  field = name;
  message = std::string(name) + " must be a number in [" + std::to_string(lo) + ", " +
            std::to_string(hi) + "]";
  return false;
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

bool cpu_supports(const RenderSettings& s, std::string& field, std::string& message) {
  if (s.backend != Backend::cpu || s.samples == 1) return true;
  field = "samples";
  message = "backend cpu renders 1 sample per pixel; samples > 1 needs backend gl or auto";
  return false;
}

}  // namespace

bool validate(const RenderSettings& s, std::string& field, std::string& message) {
  return int_in(s.width, 1, limits::kMaxSize, "width", field, message) &&
         int_in(s.height, 1, limits::kMaxSize, "height", field, message) &&
         int_in(s.vpls, 1, limits::kMaxVpls, "vpls", field, message) &&
         int_in(s.levels, 0, limits::kMaxLevels, "levels", field, message) &&
         int_in(s.coarsest_texels, 1, limits::kMaxSize, "coarsest_texels", field, message) &&
         positive_finite(s.depth_threshold, "depth_threshold", field, message) &&
         positive_finite(s.normal_threshold, "normal_threshold", field, message) &&
         positive_finite(s.normal_spread, "normal_spread", field, message) &&
         int_in(s.voxel_res, limits::kMinVoxelRes, limits::kMaxVoxelRes, "voxel_res", field,
                message) &&
         int_in(s.march_samples, 1, limits::kMaxMarchSamples, "march_samples", field, message) &&
         int_in(s.visibility_samples, 0, limits::kMaxVpls, "visibility_samples", field, message) &&
         float_in(s.visibility_threshold, 0.0f, 1.0f, "visibility_threshold", field, message) &&
         int_in(s.visibility_level, 1, limits::kMaxLevels, "visibility_level", field, message) &&
         positive_finite(s.exposure, "exposure", field, message) &&
         int_in(s.samples, 1, limits::kMaxSamples, "samples", field, message) &&
         cpu_supports(s, field, message);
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
  // docs/benchmarks.md: on llvmpipe the CPU backend is 2.4-5.4x faster with shadows; without,
  // neither wins clearly (0.76-1.07: its G-buffer of primary rays is what is left to pay).
  return software_gl && s.samples == 1 && s.visibility == Visibility::voxel ? Backend::cpu : Backend::gl;
}

}  // namespace arealight
