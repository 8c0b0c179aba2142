// The CPU pipeline's compose: shaders/compose.frag (and the views of view.frag), writing images top
// to bottom, with the frame's linear radiance for the views that keep it; in multires mode it
// upsamples level 0 as it goes (lighting.cpp's upsampled_texel).
#include <cmath>

#include "renderer/cpu/frame_state.h"
#include "renderer/image/image.h"
#include "renderer/technique/multires_layout.h"
#include "renderer/reference/brdf.h"

namespace arealight::cpu {

namespace {

std::uint8_t to_u8(float c) { return std::uint8_t(std::lround(std::clamp(c, 0.0f, 1.0f) * 255.0f)); }

glm::vec3 display_of(glm::vec3 radiance, float exposure) {
  const glm::vec3 c = reference::tonemap_aces(radiance * exposure);
  return glm::vec3(linear_to_srgb(c.r), linear_to_srgb(c.g), linear_to_srgb(c.b));
}

// The multiresolution buffer's levels side by side, each gathered texel's irradiance shown.
void compose_refinement(const FrameState& f, Frame& frame) {
  const MultiresLayout& layout = f.layout;
  frame.image = Image::make_u8(layout.width, layout.height);
  for (int L = 0; L < f.levels; ++L) {
    const glm::ivec4 r = layout.rects[std::size_t(L)];
    const Plane& gi = f.ws.irr[std::size_t(L)];
    for (int y = 0; y < gi.h; ++y) {
      for (int x = 0; x < gi.w; ++x) {
        const glm::vec4 g = gi.at(x, y);
        glm::vec3 c(0.0f);
        if (g.a > 0.0f)
          c = glm::max(display_of(rgb(g) / reference::kPi, f.settings.exposure),
                       glm::vec3(0.12f, 0.12f, 0.2f));
        const std::size_t o =
            (std::size_t(layout.height - 1 - (r.y + y)) * std::size_t(layout.width) +
             std::size_t(r.x + x)) *
            4;
        for (int k = 0; k < 3; ++k) frame.image.rgba8[o + std::size_t(k)] = to_u8(c[k]);
        frame.image.rgba8[o + 3] = 255;
      }
    }
  }
  // Texels outside every level's block stay black, as the GL view leaves them.
  for (std::size_t i = 3; i < frame.image.rgba8.size(); i += 4) frame.image.rgba8[i] = 255;
}

// The level whose gathered texel covers pixel (x, y), -1: none (compose.frag's level_used).
int level_used(const FrameState& f, int x, int y) {
  for (int L = 0; L < f.levels; ++L) {
    const Plane& gi = f.ws.irr[std::size_t(L)];
    if (gi.at(std::min(x >> L, gi.w - 1), std::min(y >> L, gi.h - 1)).a > 0.0f) return L;
  }
  return -1;
}

// One pixel of a view: `display` is linear where `srgb` (encoded on output), else written as it
// is; `radiance` is what the frame's radiance image keeps.
struct Pixel {
  glm::vec3 radiance{0.0f}, display{0.0f};
  bool srgb = true;
};

// What view `view` shows at pixel (x, y), whose lit radiance is p.radiance on entry.
void view_pixel(const FrameState& f, View view, int x, int y, glm::vec4 e, glm::vec4 s, Pixel& p) {
  const GLevel& g = f.ws.gb[0];
  const glm::vec4 pos = g.position.at(x, y);
  const bool covered = pos.w > 0.0f;
  const float exposure = f.settings.exposure;
  if (view == View::albedo) {
    p.display = glm::clamp(rgb(g.albedo.at(x, y)), 0.0f, 1.0f);
  } else if (view == View::normal) {
    p.display = covered ? rgb(g.normal.at(x, y)) * 0.5f + 0.5f : glm::vec3(0.0f);
    p.srgb = false;
  } else if (view == View::depth) {
    p.display = glm::vec3(covered ? 1.0f - pos.w / f.cam.zfar : 0.0f);
    p.srgb = false;
  } else if (view == View::emission) {
    p.display = reference::tonemap_aces(rgb(g.emission.at(x, y)) * exposure);
  } else if (view == View::irradiance) {
    p.radiance = covered ? rgb(e) : glm::vec3(0.0f);
    p.display = reference::tonemap_aces(p.radiance / reference::kPi * exposure);
  } else if (view == View::visibility) {
    const float unshadowed = s.a, shadowed = reference::luminance(rgb(e));
    const float vis =
        covered ? (unshadowed > 0.0f ? std::clamp(shadowed / unshadowed, 0.0f, 1.0f) : 1.0f) : 0.0f;
    p.radiance = p.display = glm::vec3(vis);
    p.srgb = false;
  } else if (view == View::levels) {
    const int L = covered && f.multires ? level_used(f, x, y) : (covered ? 0 : -1);
    p.display = L >= 0 ? glm::vec3(kLevelPalette[L][0], kLevelPalette[L][1], kLevelPalette[L][2])
                       : glm::vec3(0.0f);
    p.srgb = false;
  } else if (view == View::discontinuities) {
    const glm::vec4 m = f.multires ? f.ws.pyr[0].marks.at(x, y) : glm::vec4(0.0f);
    p.display = glm::vec3(m.x, m.y, 0.0f) + (covered ? glm::vec3(0.15f) : glm::vec3(0.0f));
    p.srgb = false;
  }
}

// Every pixel of the image views (all but refinement).
void compose_pixels(const FrameState& f, Frame& frame) {
  const int w = f.w, h = f.h;
  const View view = f.settings.view;
  // The views that show lighting; the others show the G-buffer or the hierarchy alone.
  const bool keep_radiance =
      view == View::final || view == View::irradiance || view == View::visibility;
  frame.image = Image::make_u8(w, h);
  if (keep_radiance) frame.radiance = Image::make_f32(w, h);
  const GLevel& g = f.ws.gb[0];
  // The lighting compose reads: level 0 upsampled here, pixel by pixel (fused), or by upsample
  // into up_irr/up_spec[0]; in full mode the gather's own planes.
  const bool fused = f.multires && !f.upsample_level0;
  const Plane& final_irr = f.multires ? (fused ? f.ws.irr[0] : f.ws.up_irr[0]) : f.ws.irr[0];
  const Plane& final_spec = f.multires ? (fused ? f.ws.spec[0] : f.ws.up_spec[0]) : f.ws.spec[0];
  const Srgb8Encoder& srgb8 = srgb8_encoder();
  const float exposure = f.settings.exposure;
  std::uint8_t* image = frame.image.rgba8.data();
  float* radiance = keep_radiance ? frame.radiance.rgba32f.data() : nullptr;
  parallel_for(h, f.threads, 32, [&](int y0, int y1) {
    for (int y = y0; y < y1; ++y) {
      for (int x = 0; x < w; ++x) {
        const glm::vec4 alb = g.albedo.at(x, y);
        const bool covered = g.position.at(x, y).w > 0.0f;
        Lighting l;  // what no view shows (uncovered, or a view of no lighting) is not blended
        if (keep_radiance && covered)
          l = fused ? upsampled_texel(f, 0, x, y)
                    : Lighting{final_irr.at(x, y), final_spec.at(x, y)};
        const glm::vec4 e = l.irr, s = l.spec;
        Pixel p;
        if (covered)
          p.radiance = rgb(alb) * (1.0f - alb.a) / reference::kPi * rgb(e) + rgb(s) +
                       rgb(g.emission.at(x, y));
        p.display = reference::tonemap_aces(p.radiance * exposure);
        if (view != View::final) view_pixel(f, view, x, y, e, s, p);
        const std::size_t o = (std::size_t(h - 1 - y) * std::size_t(w) + std::size_t(x)) * 4;
        for (int k = 0; k < 3; ++k)
          image[o + std::size_t(k)] = p.srgb ? srgb8(p.display[k]) : to_u8(p.display[k]);
        image[o + 3] = 255;
        if (radiance) {
          for (int k = 0; k < 3; ++k) radiance[o + std::size_t(k)] = p.radiance[k];
          radiance[o + 3] = covered ? 1.0f : 0.0f;
        }
      }
    }
  });
}

}  // namespace

void compose(FrameState& f, Frame& frame) {
  if (f.multires && f.settings.view == View::refinement)
    compose_refinement(f, frame);
  else
    compose_pixels(f, frame);
}

void accumulate(const FrameState& f, Frame& frame, int k, int samples, Image& sum) {
  const int w = f.w, h = f.h;
  if (k == 0) sum = Image::make_f32(w, h);
  const float weight = 1.0f / float(samples);
  const bool last = k == samples - 1;
  if (last) frame.image = Image::make_u8(w, h);
  const float* r = frame.radiance.rgba32f.data();
  float* s = sum.rgba32f.data();
  std::uint8_t* image = frame.image.rgba8.data();
  const Srgb8Encoder& srgb8 = srgb8_encoder();
  const float exposure = f.settings.exposure;
  parallel_for(h, f.threads, 32, [&](int y0, int y1) {
    for (std::size_t i = std::size_t(y0) * std::size_t(w) * 4;
         i < std::size_t(y1) * std::size_t(w) * 4; i += 4) {
      for (std::size_t c = 0; c < 4; ++c) s[i + c] += r[i + c] * weight;
      if (!last) continue;
      const glm::vec3 d = reference::tonemap_aces(glm::vec3(s[i], s[i + 1], s[i + 2]) * exposure);
      for (std::size_t c = 0; c < 3; ++c) image[i + c] = srgb8(d[int(c)]);
      image[i + 3] = 255;
    }
  });
  if (last) frame.radiance = std::move(sum);
}

}  // namespace arealight::cpu
