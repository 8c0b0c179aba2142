#version 450 core
// The compute gather's indirect dispatch from the refinement's count of marked texels
// (marked_list.glsl): GATHER_GROUP texels a group, the groups in rows of at most GROUP_ROW.
layout(local_size_x = 1) in;
#include "marked_list.glsl"

void main() {
  uint groups = (marked_count + GATHER_GROUP - 1u) / GATHER_GROUP;
  dispatch_groups[0] = min(groups, GROUP_ROW);
  dispatch_groups[1] = (groups + GROUP_ROW - 1u) / GROUP_ROW;
  dispatch_groups[2] = 1u;
}
