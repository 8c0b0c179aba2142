#version 450 core
layout(location = 0) in vec3 in_position;
layout(location = 1) in vec3 in_normal;
layout(location = 2) in vec2 in_uv;
layout(location = 3) in vec2 in_uv1;
layout(location = 4) in vec4 in_color;
layout(location = 5) in vec4 in_tangent;

uniform mat4 u_view_proj;
uniform mat4 u_view;

out vec3 v_world;
out vec3 v_normal;
out vec2 v_uv;
out vec2 v_uv1;
out vec4 v_color;
out vec4 v_tangent;
out float v_depth;

void main() {
  v_world = in_position;
  v_normal = in_normal;
  v_uv = in_uv;
  v_uv1 = in_uv1;
  v_color = in_color;
  v_tangent = in_tangent;
  v_depth = -(u_view * vec4(in_position, 1.0)).z;
  gl_Position = u_view_proj * vec4(in_position, 1.0);
}
