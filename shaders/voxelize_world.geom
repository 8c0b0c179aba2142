#version 450 core
// World voxelization: each triangle is rasterised along the axis its normal is closest to, so it
// covers the most pixels and leaves no gaps; the fragment shader sets the voxels.
layout(triangles) in;
layout(triangle_strip, max_vertices = 3) out;
in vec3 v_grid[];
in vec4 v_uvs[];
in float v_alpha[];
uniform int u_voxel_res;
out vec3 g_grid;
out vec4 g_uvs;
out float g_alpha;
flat out int g_axis;

void main() {
  vec3 n = abs(cross(v_grid[1] - v_grid[0], v_grid[2] - v_grid[0]));
  int axis = (n.x >= n.y && n.x >= n.z) ? 0 : (n.y >= n.z ? 1 : 2);
  for (int i = 0; i < 3; ++i) {
    vec3 g = v_grid[i];
    vec2 uv = axis == 0 ? g.yz : (axis == 1 ? g.xz : g.xy);
    gl_Position = vec4(uv / float(u_voxel_res) * 2.0 - 1.0, 0.0, 1.0);
    g_grid = g;
    g_uvs = v_uvs[i];
    g_alpha = v_alpha[i];
    g_axis = axis;
    EmitVertex();
  }
  EndPrimitive();
}
