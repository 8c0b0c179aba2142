#include "renderer/cpu/kernels.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "renderer/image/image.h"
#include "renderer/reference/brdf.h"

namespace arealight {

void VplArrays::build(const std::vector<VplRecord>& vpls) {
  std::vector<float>* arrays[] = {&px, &py, &pz, &nx, &ny, &nz, &r, &g, &b, &area};
  for (std::vector<float>* a : arrays) a->clear();
  first.clear();
  punctual.clear();
  for (std::size_t i = 0; i < vpls.size(); ++i) {
    const VplRecord& v = vpls[i];
    if (is_punctual(v)) {
      punctual.push_back(int(i));
      continue;
    }
    px.push_back(v.position_area.x);
    py.push_back(v.position_area.y);
    pz.push_back(v.position_area.z);
    nx.push_back(v.normal_lod.x);
    ny.push_back(v.normal_lod.y);
    nz.push_back(v.normal_lod.z);
    r.push_back(v.radiance.r);
    g.push_back(v.radiance.g);
    b.push_back(v.radiance.b);
    area.push_back(v.position_area.w);
    first.push_back(int(i));
  }
  // Padding: no radiance, an area and a distance that keep every lane's arithmetic finite.
  while (first.size() % std::size_t(kLanes) != 0) {
    for (std::vector<float>* a : arrays) a->push_back(0.0f);
    pz.back() = 1e6f;
    nz.back() = 1.0f;
    area.back() = 1.0f;
    first.push_back(-1);
  }
  count = int(first.size());
}

namespace {

// The loop over the area VPLs: vpl_irradiance's area branch and specular_brdf, term for term,
// with every branch turned into a select so the lanes run in step.
// std::max and std::min by value: the references to temporaries of the std:: ones keep the
// loop from vectorizing.
inline float max_of(float a, float b) { return a < b ? b : a; }
inline float min_of(float a, float b) { return b < a ? b : a; }

#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
__attribute__((target_clones("avx2", "default")))
#endif
void area_loop(const VplArrays& a, const float* vis, const Receiver& rcv, float out[7]) {
  const float x0 = rcv.x.x, x1 = rcv.x.y, x2 = rcv.x.z;
  const float n0 = rcv.n.x, n1 = rcv.n.y, n2 = rcv.n.z;
  const float v0 = rcv.v.x, v1 = rcv.v.y, v2 = rcv.v.z;
  const float n_dot_v = max_of(n0 * v0 + n1 * v1 + n2 * v2, 1e-4f);
  const float rough = max_of(rcv.roughness, reference::kMinRoughness);
  const float alpha = rough * rough, a2 = alpha * alpha;
  // smith_visibility's view term does not depend on the VPL.
  const float view_term = std::sqrt(n_dot_v * n_dot_v * (1.0f - a2) + a2);
  const float f0r = rcv.f0.r, f0g = rcv.f0.g, f0b = rcv.f0.b;
  // Each lane of a block keeps its own sums: no sum is reassociated, so the lanes vectorize
  // without fast-math and every term is computed as the scalar code computes it.
  constexpr int W = 8;
  static_assert(VplArrays::kLanes % W == 0);
  float er[W] = {}, eg[W] = {}, eb[W] = {}, sr[W] = {}, sg[W] = {}, sb[W] = {}, un[W] = {};
  const float* px = a.px.data();
  const float* py = a.py.data();
  const float* pz = a.pz.data();
  const float* nx = a.nx.data();
  const float* ny = a.ny.data();
  const float* nz = a.nz.data();
  const float* rr = a.r.data();
  const float* rg = a.g.data();
  const float* rb = a.b.data();
  const float* ar = a.area.data();
  const int count = a.count;
  for (int base = 0; base < count; base += W) {
    for (int j = 0; j < W; ++j) {
      const int k = base + j;
      const float d0 = px[k] - x0, d1 = py[k] - x1, d2 = pz[k] - x2;
      const float dd = d0 * d0 + d1 * d1 + d2 * d2;
      const float len = std::sqrt(max_of(dd, 1e-12f));
      const float l0 = d0 / len, l1 = d1 / len, l2 = d2 / len;
      const float cos_s = n0 * l0 + n1 * l1 + n2 * l2;
      const float cos_l = -(nx[k] * l0 + ny[k] * l1 + nz[k] * l2);
      const float area = ar[k];
      const bool lit = cos_s > 0.0f && cos_l > 0.0f;
      const float geo = lit ? area * cos_s * cos_l / max_of(dd, 0.5f * area) : 0.0f;
      const float e0 = rr[k] * geo, e1 = rg[k] * geo, e2 = rb[k] * geo;
      un[j] += 0.2126f * e0 + 0.7152f * e1 + 0.0722f * e2;
      const float s = vis[k];
      const float w0 = e0 * s, w1 = e1 * s, w2 = e2 * s;
      er[j] += w0;
      eg[j] += w1;
      eb[j] += w2;
      // specular_brdf(n, v, l, roughness, f0); h = normalize(v + l) as glm computes it.
      const float h0 = v0 + l0, h1 = v1 + l1, h2 = v2 + l2;
      const float hinv = 1.0f / std::sqrt(max_of(h0 * h0 + h1 * h1 + h2 * h2, 1e-30f));
      const float u0 = h0 * hinv, u1 = h1 * hinv, u2 = h2 * hinv;
      const float n_dot_h = max_of(n0 * u0 + n1 * u1 + n2 * u2, 0.0f);
      const float v_dot_h = v0 * u0 + v1 * u1 + v2 * u2;
      const float n_dot_l = max_of(cos_s, 0.0f);
      const float dg = n_dot_h * n_dot_h * (a2 - 1.0f) + 1.0f;
      const float distribution = a2 / (reference::kPi * dg * dg);
      const float gv = n_dot_l * view_term;
      const float gl = n_dot_v * std::sqrt(n_dot_l * n_dot_l * (1.0f - a2) + a2);
      const float visibility = 0.5f / max_of(gv + gl, 1e-6f);
      const float fx = 1.0f - min_of(max_of(v_dot_h, 0.0f), 1.0f), fx2 = fx * fx;
      const float f5 = fx2 * fx2 * fx;
      const float dv = lit ? distribution * visibility : 0.0f;
      sr[j] += w0 * (dv * (f0r + (1.0f - f0r) * f5));
      sg[j] += w1 * (dv * (f0g + (1.0f - f0g) * f5));
      sb[j] += w2 * (dv * (f0b + (1.0f - f0b) * f5));
    }
  }
  for (int k = 0; k < 7; ++k) out[k] = 0.0f;
  for (int j = 0; j < W; ++j) {
    out[0] += er[j];
    out[1] += eg[j];
    out[2] += eb[j];
    out[3] += sr[j];
    out[4] += sg[j];
    out[5] += sb[j];
    out[6] += un[j];
  }
}

void add_vpl(const VplRecord& vpl, const Receiver& rcv, float visible, GatherSum& sum) {
  gather_vpl(vpl, rcv, [visible] { return visible > 0.0f; }, sum);
}

}  // namespace

GatherSum gather_texel(const VplArrays& arrays, const std::vector<VplRecord>& vpls,
                       const Receiver& rcv, const float* visible, std::vector<float>& scratch) {
  scratch.resize(std::size_t(arrays.count));
  for (int i = 0; i < arrays.count; ++i) {
    const int k = arrays.first[std::size_t(i)];
    scratch[std::size_t(i)] = k < 0 ? 0.0f : (visible ? visible[k] : 1.0f);
  }
  float out[7];
  area_loop(arrays, scratch.data(), rcv, out);
  GatherSum sum;
  sum.irradiance = {out[0], out[1], out[2]};
  sum.specular = {out[3], out[4], out[5]};
  sum.unshadowed = out[6];
  for (int k : arrays.punctual)
    add_vpl(vpls[std::size_t(k)], rcv, visible ? visible[k] : 1.0f, sum);
  return sum;
}

GatherSum gather_texel_scalar(const std::vector<VplRecord>& vpls, const Receiver& rcv,
                              const float* visible) {
  GatherSum sum;
  for (std::size_t k = 0; k < vpls.size(); ++k)
    add_vpl(vpls[k], rcv, visible ? visible[k] : 1.0f, sum);
  return sum;
}

namespace {

std::uint8_t srgb8_direct(float c) {
  return std::uint8_t(std::lround(std::clamp(linear_to_srgb(c), 0.0f, 1.0f) * 255.0f));
}

}  // namespace

Srgb8Encoder::Srgb8Encoder() {
  // The code is non-decreasing in c, so each step is found by bisection over the bit patterns of
  // the floats in [0, 1] (ordered as the numbers are).
  const std::uint32_t one = std::bit_cast<std::uint32_t>(1.0f);
  for (int k = 1; k <= 255; ++k) {
    std::uint32_t lo = 0, hi = one;  // code(lo) < k <= code(hi)
    while (hi - lo > 1) {
      const std::uint32_t mid = lo + (hi - lo) / 2;
      (srgb8_direct(std::bit_cast<float>(mid)) >= k ? hi : lo) = mid;
    }
    steps_[std::size_t(k - 1)] = std::bit_cast<float>(hi);
  }
  steps_[255] = std::numeric_limits<float>::infinity();
  // The buckets from the one holding the first step to the one below 1.
  first_bucket_ = std::bit_cast<std::uint32_t>(steps_[0]) >> kShift;
  const std::uint32_t last_bucket = (one - 1) >> kShift;
  bucket_.resize(last_bucket - first_bucket_ + 1);
  for (std::uint32_t b = first_bucket_; b <= last_bucket; ++b) {
    const float start = std::bit_cast<float>(b << kShift);
    const float end = std::bit_cast<float>(std::min(((b + 1) << kShift) - 1, one - 1));
    const std::uint8_t k = by_search(start);
    // One step at most inside a bucket, or the correction by one would not be enough.
    if (by_search(end) > k + 1) throw std::logic_error("Srgb8Encoder: a bucket spans two steps");
    bucket_[b - first_bucket_] = k;
  }
}

const Srgb8Encoder& srgb8_encoder() {
  static const Srgb8Encoder encoder;
  return encoder;
}

}  // namespace arealight
