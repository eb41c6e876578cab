// Inline elementary functions for the frame renderer's per-sample work (frame_renderer.h,
// procedural_sky.h): a 640x480 frame at supersample 2 has 1.2 million sample points, and libm's
// atan2, asin, log2 and hypot, called out of line and written for every corner case, were a third
// of a frame's cost. These are branch-light and inlined, for the arguments the renderer passes.
//
// Accuracy (tested against libm in tests/unit/calib_vision/render_math_test.cpp):
//   - Atan2: within 1e-15 rad of std::atan2 (a polynomial good to double precision on its reduced
//     range): a billionth of the finest sky texel, so the panorama coordinates of a ray are those
//     of libm to rounding.
//   - Log2 (positive finite normal arguments only): within 2e-12 of std::log2. The renderer uses
//     it for the mip level; the level's blend weight moves by that much, the value by less than
//     1e-9 grey levels.
#pragma once

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <numbers>

// On x86-64 the renderer's vectorised row loops are also compiled for AVX2 (4 doubles a vector
// instead of SSE2's 2) and the loader picks the variant the CPU runs (GCC function multiversioning).
// AVX2 alone brings no FMA, so both variants round alike: the same frames on every x86-64 CPU.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && defined(__linux__)
#define PTZCAL_RENDER_ROW_LOOP __attribute__((target_clones("avx2", "default")))
#else
#define PTZCAL_RENDER_ROW_LOOP
#endif

namespace ptzcal::calib::vision::render_math {

// atan(t) for |t| <= tan(pi/8): t h(t^2), h a degree-10 polynomial (a Chebyshev fit of
// atan(sqrt(z)) / sqrt(z) on [0, tan(pi/8)^2], max error 3.5e-17; 7.4e-17 rad evaluated in
// double). A polynomial rather than a rational, so one division per Atan2.
inline double AtanReduced(double t) {
  const double z = t * t;
  double h = 0.0211353731576932452057;
  h = h * z - 0.043480522157164624777;
  h = h * z + 0.05688349226809010479353;
  h = h * z - 0.0664023393042940858874;
  h = h * z + 0.07689953496306857756279;
  h = h * z - 0.09090773074808413789666;
  h = h * z + 0.1111110618045594521984;
  h = h * z - 0.1428571418097646683018;
  h = h * z + 0.1999999999885511013356;
  h = h * z - 0.3333333333332843857176;
  return t + t * (h * z);
}

// atan2(y, x) in [-pi, pi] with std::atan2's signs, except atan2(+-0, -0), which is +-0 here.
// Written without branches (selects only) so that a loop over a row of rays vectorises.
inline double Atan2(double y, double x) {
  constexpr double kPi = std::numbers::pi;
  constexpr double kTanPi8 = 0.41421356237309504880;
  const double ax = std::abs(x), ay = std::abs(y);
  const double mx = std::max(ax, ay), mn = std::min(ax, ay);
  // atan(mn / mx) in [0, pi/4]; beyond tan(pi/8) through atan(a) = pi/4 + atan((a - 1) / (a + 1)).
  const bool big = mn > kTanPi8 * mx;
  const double num = big ? mn - mx : mn;
  const double den = big ? mn + mx : (mx > 0.0 ? mx : 1.0);
  double r = (big ? 0.25 * kPi : 0.0) + AtanReduced(num / den);
  r = ay > ax ? 0.5 * kPi - r : r;
  r = x < 0.0 ? kPi - r : r;
  return std::copysign(r, y);
}

// log2(v) for a positive finite normal v: exponent plus 2 atanh(s) / ln 2 of the mantissa m in
// [sqrt(1/2), sqrt(2)), s = (m - 1) / (m + 1), |s| <= 0.172 (series to s^13).
inline double Log2(double v) {
  const uint64_t bits = std::bit_cast<uint64_t>(v);
  // The exponent field as a double without an integer conversion (none vectorises on SSE2): the
  // field (below 2^11) as the low mantissa bits of 2^52.
  double e = (std::bit_cast<double>(0x4330000000000000ULL | (bits >> 52)) - 4503599627370496.0) - 1023.0;
  double m = std::bit_cast<double>((bits & 0x000fffffffffffffULL) | 0x3ff0000000000000ULL);
  const bool high = m > std::numbers::sqrt2;
  m = high ? 0.5 * m : m;
  e = high ? e + 1.0 : e;
  const double s = (m - 1.0) / (m + 1.0);
  const double s2 = s * s;
  const double series =
      1.0 + s2 * (1.0 / 3 + s2 * (1.0 / 5 + s2 * (1.0 / 7 + s2 * (1.0 / 9 + s2 * (1.0 / 11 + s2 * (1.0 / 13))))));
  return e + 2.0 * s * series * (1.0 / std::numbers::ln2);
}

// 2^k for k in [-1022, 1023], exactly.
inline double Exp2Int(int k) { return std::bit_cast<double>(static_cast<uint64_t>(1023 + k) << 52); }

}  // namespace ptzcal::calib::vision::render_math
