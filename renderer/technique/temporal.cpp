#include "renderer/technique/temporal.h"

#include <bit>
#include <functional>
#include <string>

#include "renderer/scene/scene.h"
#include "renderer/settings.h"

namespace arealight {

std::vector<std::uint64_t> temporal_history_key(const Scene& scene,
                                                const RenderSettings& settings) {
  std::vector<std::uint64_t> k;
  auto add = [&](float v) { k.push_back(std::bit_cast<std::uint32_t>(v)); };
  k.push_back(scene.geometry_version);
  k.push_back(std::uint64_t(std::uint32_t(settings.width)) << 32 | std::uint32_t(settings.height));
  k.push_back(scene.textures.size());
  for (const Texture& t : scene.textures) k.push_back(t.version);
  k.push_back(scene.materials.size());
  for (const Material& m : scene.materials) {
    for (int c = 0; c < 4; ++c) add(m.base_color_factor[c]);
    for (float v : {m.metallic, m.roughness, m.dielectric_f0, m.normal_scale, m.occlusion_strength,
                    m.alpha_cutoff})
      add(v);
    for (int t : {m.base_color_texture, m.metallic_roughness_texture, m.normal_texture,
                  m.occlusion_texture, m.alpha_mask ? 1 : 0})
      k.push_back(std::uint64_t(std::int64_t(t)));
  }
  for (const SettingInfo& i : setting_table()) {
    if (i.name == "exposure") continue;
    if (i.type == SettingInfo::Type::choice)
      k.push_back(std::hash<std::string>{}(i.choice(settings)));
    else
      k.push_back(std::bit_cast<std::uint64_t>(i.number(settings)));
  }
  return k;
}

}  // namespace arealight
