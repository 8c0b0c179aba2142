#version 450 core
layout(location = 0) in vec3 in_position;
layout(location = 2) in vec2 in_uv;
layout(location = 3) in vec2 in_uv1;
layout(location = 4) in vec4 in_color;
uniform vec3 u_grid_min;
uniform vec3 u_grid_size;
uniform int u_voxel_res;
out vec3 v_grid;  // grid coordinates, voxel units
out vec4 v_uvs;   // TEXCOORD_0, TEXCOORD_1 (for alpha masks)
out float v_alpha;

void main() {
  v_grid = (in_position - u_grid_min) / u_grid_size * float(u_voxel_res);
  v_uvs = vec4(in_uv, in_uv1);
  v_alpha = in_color.a;
  gl_Position = vec4(0.0);
}
