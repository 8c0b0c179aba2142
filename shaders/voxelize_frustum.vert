#version 450 core
// Frustum voxelization: the scene rasterised from the camera at res x res.
layout(location = 0) in vec3 in_position;
uniform mat4 u_voxel_view_proj;
uniform mat4 u_voxel_view;
out float v_depth;

void main() {
  v_depth = -(u_voxel_view * vec4(in_position, 1.0)).z;
  gl_Position = u_voxel_view_proj * vec4(in_position, 1.0);
}
