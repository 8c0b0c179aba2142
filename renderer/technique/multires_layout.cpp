#include "renderer/technique/multires_layout.h"

#include <algorithm>

namespace arealight {

MultiresLayout make_multires_layout(int w, int h, int levels, int min_texels) {
  MultiresLayout l;
  int coarsest = 0;
  const int floor_texels = std::max(2, min_texels);
  while (coarsest < levels && std::min(w >> (coarsest + 1), h >> (coarsest + 1)) >= floor_texels) ++coarsest;
  coarsest = std::min(coarsest, 8);  // shaders/multires.glsl holds 9 rects
  int x = 0;
  for (int L = 0; L <= coarsest; ++L) {
    const int lw = std::max(1, w >> L), lh = std::max(1, h >> L);
    l.rects.push_back({x, 0, lw, lh});
    x += lw;
  }
  l.width = x;
  l.height = h;
  return l;
}

}  // namespace arealight
