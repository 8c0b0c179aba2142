// A w x h image's pixel centres in row packets of up to eight, as the CPU backend's G-buffer casts
// them (RayScene::primary8); the ray-casting tests walk them alike.
#pragma once

#include <algorithm>
#include <vector>

namespace arealight::testing {

struct PixelPacket {
  int y = 0, x0 = 0, n = 0;  // row, first column, pixels in the packet
  float px[8] = {}, py[8] = {};
};

inline std::vector<PixelPacket> pixel_packets(int w, int h) {
  std::vector<PixelPacket> out;
  for (int y = 0; y < h; ++y) {
    for (int x0 = 0; x0 < w; x0 += 8) {
      PixelPacket p;
      p.y = y;
      p.x0 = x0;
      p.n = std::min(8, w - x0);
      for (int i = 0; i < p.n; ++i) {
        p.px[i] = float(x0 + i) + 0.5f;
        p.py[i] = float(y) + 0.5f;
      }
      out.push_back(p);
    }
  }
  return out;
}

}  // namespace arealight::testing
