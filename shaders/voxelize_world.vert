#version 450 core
layout(location = 0) in vec3 in_position;
uniform vec3 u_grid_min;
uniform vec3 u_grid_size;
uniform int u_voxel_res;
out vec3 v_grid;  // grid coordinates, voxel units

void main() {
  v_grid = (in_position - u_grid_min) / u_grid_size * float(u_voxel_res);
  gl_Position = vec4(0.0);
}
