#include "calib/vision/render_math.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <random>

namespace ptzcal::calib::vision::render_math {
namespace {

// Against libm over every octant, both reduction branches, near the branch points and the axes,
// and over magnitudes from 1e-300 to 1e300 (the renderer passes unit and unnormalised rays).
TEST(RenderMath, Atan2MatchesLibmToDoublePrecision) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::uniform_real_distribution<double> exponent(-300.0, 300.0);
  double worst = 0.0;
  for (int i = 0; i < 2000000; ++i) {
    double y = unit(rng), x = unit(rng);
    if (i % 4 == 1) {
      const double s = std::pow(10.0, exponent(rng));
      y *= s;
      x *= s;
    } else if (i % 4 == 2) {
      // Close to |y| = tan(pi/8) |x| and to |y| = |x|, where the reduction switches.
      const double ratio = (i % 8 == 2 ? 0.41421356237309504880 : 1.0) * (1.0 + 1e-9 * unit(rng));
      y = std::copysign(ratio * std::abs(x), y);
      if (i % 16 == 2) std::swap(x, y);
    }
    worst = std::max(worst, std::abs(Atan2(y, x) - std::atan2(y, x)));
  }
  EXPECT_LT(worst, 1e-15);
  // Axes and signs.
  EXPECT_EQ(Atan2(0.0, 1.0), 0.0);
  EXPECT_TRUE(std::signbit(Atan2(-0.0, 1.0)));
  EXPECT_DOUBLE_EQ(Atan2(1.0, 0.0), 0.5 * std::numbers::pi);
  EXPECT_DOUBLE_EQ(Atan2(-1.0, 0.0), -0.5 * std::numbers::pi);
  EXPECT_DOUBLE_EQ(Atan2(0.0, -1.0), std::numbers::pi);
  EXPECT_DOUBLE_EQ(Atan2(-0.0, -1.0), -std::numbers::pi);
  EXPECT_DOUBLE_EQ(Atan2(1.0, 1.0), 0.25 * std::numbers::pi);
  EXPECT_DOUBLE_EQ(Atan2(-1.0, -1.0), -0.75 * std::numbers::pi);
}

TEST(RenderMath, Log2MatchesLibm) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> exponent(-1000.0, 1000.0);
  double worst = 0.0;
  for (int i = 0; i < 1000000; ++i) {
    const double v = std::exp2(exponent(rng));
    worst = std::max(worst, std::abs(Log2(v) - std::log2(v)));
  }
  // Around 1 and sqrt(2), where the mantissa is folded.
  for (double v = 0.999; v < 1.5; v += 1e-6) worst = std::max(worst, std::abs(Log2(v) - std::log2(v)));
  EXPECT_LT(worst, 2e-12);
  EXPECT_EQ(Log2(1.0), 0.0);
  EXPECT_EQ(Log2(8.0), 3.0);
  EXPECT_EQ(Log2(0.25), -2.0);
}

TEST(RenderMath, Exp2IntIsExact) {
  for (int k = -1022; k <= 1023; ++k) EXPECT_EQ(Exp2Int(k), std::ldexp(1.0, k)) << k;
}

}  // namespace
}  // namespace ptzcal::calib::vision::render_math
