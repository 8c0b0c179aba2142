#include "renderer/technique/vpl_cache.h"

#include <bit>
#include <cstdint>
#include <type_traits>
#include <vector>

namespace arealight {

std::vector<std::uint64_t> VplCache::make_key(const Scene& scene, int total, int visibility_samples) {
  std::vector<std::uint64_t> k;
  auto add = [&](auto v) {
    if constexpr (std::is_floating_point_v<decltype(v)>) {
      k.push_back(std::bit_cast<std::uint32_t>(float(v)));
    } else if constexpr (std::is_pointer_v<decltype(v)>) {
      k.push_back(std::uint64_t(reinterpret_cast<std::uintptr_t>(v)));
    } else {
      k.push_back(std::uint64_t(v));
    }
  };
  auto add3 = [&](glm::vec3 v) {
    add(v.x);
    add(v.y);
    add(v.z);
  };
  add(total);
  add(visibility_samples);
  add(scene.geometry_version);
  add(static_cast<const void*>(scene.vertices.data()));
  add(scene.vertices.size());
  add(static_cast<const void*>(scene.indices.data()));
  add(scene.indices.size());
  add3(scene.bounds.min);
  add3(scene.bounds.max);
  add(scene.lights.size());
  for (const AreaLight& l : scene.lights) {
    add(l.primitive);
    add(l.area);
    if (l.primitive < 0 || std::size_t(l.primitive) >= scene.primitives.size()) continue;
    const Primitive& prim = scene.primitives[std::size_t(l.primitive)];
    add(prim.first_index);
    add(prim.index_count);
    add(prim.material);
    const Material& m = light_material(scene, int(&l - scene.lights.data()));
    add3(m.emissive_factor);
    add(m.emissive_strength);
    add(m.emissive_texture);
    add(m.emissive_uv.tex_coord);
    add(m.emissive_uv.offset.x);
    add(m.emissive_uv.offset.y);
    add(m.emissive_uv.rotation);
    add(m.emissive_uv.scale.x);
    add(m.emissive_uv.scale.y);
    if (const Texture* t = light_texture(scene, m)) {
      add(t->version);
      add(t->image.width);
      add(t->image.height);
      add(t->srgb);
      add(static_cast<const void*>(t->image.is_float() ? static_cast<const void*>(t->image.rgba32f.data())
                                                       : static_cast<const void*>(t->image.rgba8.data())));
    } else {
      add(-1);
    }
  }
  add(scene.punctual_lights.size());
  for (const PunctualLight& p : scene.punctual_lights) {
    add(int(p.type));
    add3(p.color);
    add(p.intensity);
    add(p.range);
    add(p.inner_cone);
    add(p.outer_cone);
    add3(p.position);
    add3(p.direction);
  }
  return k;
}

}  // namespace arealight
