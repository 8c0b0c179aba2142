// The frustum grid's depth slices: logarithmic in view depth between the near and far depths the
// frame needs, which shaders/depth_range.comp reduces on the GPU from the G-buffer (and the
// lights) into this buffer, as float bits. The includer declares u_voxel_res.
layout(std430, binding = SSBO_SLICE_RANGE) readonly buffer SliceRange { uint slice_range_bits[2]; };

vec2 slice_range() {
  float n = uintBitsToFloat(slice_range_bits[0]);
  float f = uintBitsToFloat(slice_range_bits[1]);
  if (!(n <= f)) return vec2(1.0, 2.0);  // nothing seen and no light in front: any range will do
  f = max(f * 1.001, n * 1.01);          // the farthest surface inside the last slice
  n = max(n * 0.999, f * 1e-4);          // a depth ratio over 10^4 would make every slice coarse
  return vec2(n, f);
}

float slice_near() { return slice_range().x; }

// Continuous slice coordinate of view depth d (0 at the near depth, res at the far one).
float depth_to_slice(float d) {
  vec2 r = slice_range();
  return log(max(d, 1e-30) / r.x) / log(r.y / r.x) * float(u_voxel_res);
}

// World depth extent of the slice around view depth d.
float slice_thickness(float d) {
  vec2 r = slice_range();
  return d * (exp(log(r.y / r.x) / float(u_voxel_res)) - 1.0);
}
