// Shared declarations: the VPL record (std430, as renderer/passes/light_samples.h lays it out).
const float PI = 3.14159265358979;

struct Vpl {
  vec4 position_area;  // world position, patch area
  vec4 normal_lod;     // unit normal (the side it emits to), light-texture mip level
  vec4 radiance;       // emitted radiance of the patch (rgb), filled on the GPU
  vec4 uv_light;       // light-texture coordinate, light index, cluster size (0: inside one)
};
