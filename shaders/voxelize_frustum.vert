#version 450 core
// Frustum voxelization: the scene rasterised from the camera at res x res.
layout(location = 0) in vec3 in_position;
layout(location = 2) in vec2 in_uv;
layout(location = 3) in vec2 in_uv1;
layout(location = 4) in vec4 in_color;
uniform mat4 u_voxel_view_proj;
uniform mat4 u_voxel_view;
out float v_depth;
out vec2 v_uv;
out vec2 v_uv1;
out float v_alpha;

void main() {
  v_depth = -(u_voxel_view * vec4(in_position, 1.0)).z;
  v_uv = in_uv;
  v_uv1 = in_uv1;
  v_alpha = in_color.a;
  gl_Position = u_voxel_view_proj * vec4(in_position, 1.0);
}
