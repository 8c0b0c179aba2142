// Shared declarations: the VPL record (std430, as renderer/technique/vpl.h lays it out).
const float PI = 3.14159265358979;

struct Vpl {
  vec4 position_area;  // world position, patch area (see below for punctual lights)
  vec4 normal_lod;     // unit normal (the side it emits to), light-texture mip level
  vec4 radiance;       // emitted radiance of the patch (rgb), filled on the GPU; w: the kind
  vec4 uv_light;       // light-texture coordinate, light index, cluster size (0: inside one)
};

// radiance.w: 1 an area light's patch; 2 a point or spot light (position_area.w its range, 0
// infinite; normal_lod.xyz the spot's axis, 0 for a point; uv_light.xy the cone's scale and
// offset; rgb its intensity); 3 a directional light (position_area.xyz the way it travels, .w the
// length of its visibility segment; rgb its illuminance). renderer/technique/vpl.h says the
// same in C++ (vpl_irradiance, vpl_target).
const float VPL_AREA = 1.0;
const float VPL_POINT = 2.0;
const float VPL_DIRECTIONAL = 3.0;

bool vpl_is_punctual(Vpl v) { return v.radiance.w > 1.5; }

// The point a VPL's visibility test aims at from x.
vec3 vpl_target(Vpl v, vec3 x) {
  return v.radiance.w > 2.5 ? x - v.position_area.xyz * v.position_area.w : v.position_area.xyz;
}

// What a VPL gives a surface at x with normal n: irradiance (rgb; 0 when it does not reach), and
// the unit direction l towards the light.
vec3 vpl_irradiance(Vpl v, vec3 x, vec3 n, out vec3 l) {
  if (v.radiance.w > 2.5) {
    l = -v.position_area.xyz;
    return v.radiance.rgb * max(dot(n, l), 0.0);
  }
  vec3 d = v.position_area.xyz - x;
  float d2 = dot(d, d);
  l = d * inversesqrt(max(d2, 1e-12));
  float cos_s = dot(n, l);
  if (cos_s <= 0.0) return vec3(0.0);
  if (v.radiance.w > 1.5) {
    // KHR_lights_punctual: inverse square, the recommended smooth range window, the spot's cone.
    float att = 1.0 / max(d2, 1e-12);
    float range = v.position_area.w;
    if (range > 0.0) {
      float r = d2 / (range * range);
      float w = clamp(1.0 - r * r, 0.0, 1.0);
      att *= w * w;
    }
    if (dot(v.normal_lod.xyz, v.normal_lod.xyz) > 0.0) {
      float t = clamp(dot(v.normal_lod.xyz, -l) * v.uv_light.x + v.uv_light.y, 0.0, 1.0);
      att *= t * t;
    }
    return v.radiance.rgb * (cos_s * att);
  }
  float cos_l = -dot(v.normal_lod.xyz, l);
  if (cos_l <= 0.0) return vec3(0.0);
  float area = v.position_area.w;
  // Clamp d^2 to the patch's own area: closer than that the point-light model blows up.
  return v.radiance.rgb * (area * cos_s * cos_l / max(d2, 0.5 * area));
}
