// Node animations: translation, rotation and scale channels with their keyframes.
#include "renderer/scene/gltf_importer.h"

#include <algorithm>

namespace arealight::gltf_detail {

bool Importer::build_animations() {
  for (std::size_t ai = 0; ai < m_.animations.size(); ++ai) {
    const tinygltf::Animation& ga = m_.animations[ai];
    Animation anim;
    anim.name = ga.name.empty() ? "animation" + std::to_string(ai) : ga.name;
    for (std::size_t ci = 0; ci < ga.channels.size(); ++ci) {
      const tinygltf::AnimationChannel& gc = ga.channels[ci];
      const std::string where =
          "animation " + std::to_string(ai) + " channel " + std::to_string(ci);
      AnimationChannel ch;
      int comps = 3;
      if (gc.target_path == "translation") {
        ch.path = AnimationChannel::Path::translation;
      } else if (gc.target_path == "rotation") {
        ch.path = AnimationChannel::Path::rotation;
        comps = 4;
      } else if (gc.target_path == "scale") {
        ch.path = AnimationChannel::Path::scale;
      } else {
        warn(where + ": path '" + gc.target_path + "' skipped");
        continue;
      }
      if (gc.target_node < 0) {
        warn(where + ": no target node; skipped");
        continue;
      }
      if (std::size_t(gc.target_node) >= m_.nodes.size()) {
        return fail(where + ": node " + std::to_string(gc.target_node) + " does not exist (" +
                    std::to_string(m_.nodes.size()) + " nodes)");
      }
      ch.node = gc.target_node;
      if (gc.sampler < 0 || std::size_t(gc.sampler) >= ga.samplers.size()) {
        return fail(where + ": sampler " + std::to_string(gc.sampler) + " does not exist (" +
                    std::to_string(ga.samplers.size()) + " samplers)");
      }
      const tinygltf::AnimationSampler& gs = ga.samplers[std::size_t(gc.sampler)];
      std::size_t per_key = 1;
      if (gs.interpolation == "LINEAR" || gs.interpolation.empty()) {
        ch.interpolation = AnimationChannel::Interpolation::linear;
      } else if (gs.interpolation == "STEP") {
        ch.interpolation = AnimationChannel::Interpolation::step;
      } else if (gs.interpolation == "CUBICSPLINE") {
        ch.interpolation = AnimationChannel::Interpolation::cubic_spline;
        per_key = 3;
      } else {
        return fail(where + ": unknown interpolation '" + gs.interpolation + "'");
      }
      std::size_t nt = 0, nv = 0;
      std::vector<float> values;
      if (!read_floats(gs.input, where + " input", 1, false, ch.times, nt) ||
          !read_floats(gs.output, where + " output", comps, true, values, nv)) {
        return false;
      }
      if (nt == 0) return fail(where + ": no keyframes");
      if (nv != nt * per_key) {
        return fail(where + ": output has " + std::to_string(nv) + " values for " +
                    std::to_string(nt) + " keyframes (expected " + std::to_string(nt * per_key) +
                    ")");
      }
      for (std::size_t k = 0; k < nt; ++k) {
        if (ch.times[k] < 0.0f || (k > 0 && ch.times[k] < ch.times[k - 1])) {
          return fail(where + ": keyframe times must be >= 0 and increasing (key " +
                      std::to_string(k) + ")");
        }
      }
      ch.values.resize(nv);
      for (std::size_t k = 0; k < nv; ++k) {
        const float* s = &values[k * std::size_t(comps)];
        ch.values[k] = glm::vec4(s[0], s[1], s[2], comps == 4 ? s[3] : 0.0f);
      }
      anim.duration = std::max(anim.duration, ch.times.back());
      anim.channels.push_back(std::move(ch));
    }
    scene_.animations.push_back(std::move(anim));
  }
  return true;
}

}  // namespace arealight::gltf_detail
