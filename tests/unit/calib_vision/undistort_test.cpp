#include "calib/vision/undistort.h"

#include <gtest/gtest.h>

#include <cmath>

namespace ptzcal::calib::vision {
namespace {

Distortion Poly(double k1, double k2) {
  Distortion d;
  d.model = DistortionModel::kPoly;
  d.coeffs = {k1, k2, 0.0};
  return d;
}

// Undistort(Distort(p)) must return p: the renderer's rays depend on it.
class VisionUndistortRoundTrip : public ::testing::TestWithParam<Distortion> {};

TEST_P(VisionUndistortRoundTrip, RecoversTheUndistortedPixel) {
  const Intrinsics k{900.0, 880.0, 1.5, 330.0, 230.0};
  const ImageSize size{640, 480};
  const Distortion d = GetParam();
  std::vector<Eigen::Vector2d> undistorted, distorted;
  for (double u = 0.0; u <= 640.0; u += 40.0)
    for (double v = 0.0; v <= 480.0; v += 40.0) {
      undistorted.emplace_back(u, v);
      distorted.push_back(ApplyDistortion(k, d, {u, v}));
    }
  double max_rd = 0.0;
  for (const auto& p : distorted) {
    const double y = (p.y() - k.cy) / k.fy;
    const double x = (p.x() - k.cx - k.skew * y) / k.fx;
    max_rd = std::max(max_rd, std::hypot(x, y));
  }
  auto back = UndistortPixels(k, d, distorted, max_rd * 1.001);
  ASSERT_TRUE(back.has_value()) << back.error().ToString();
  for (size_t i = 0; i < undistorted.size(); ++i)
    EXPECT_NEAR(((*back)[i] - undistorted[i]).norm(), 0.0, 1e-9) << "at " << undistorted[i].transpose();
  (void)size;
}

Distortion Analytic(double k1, double k2) {
  Distortion d;
  d.model = DistortionModel::kAnalytic;
  d.coeffs = {k1, k2, 0.0};
  return d;
}

Distortion Piecewise() {
  Distortion d = Distortion::Identity(DistortionModel::kPiecewise, 0.6);
  d.coeffs = {0.97, -0.12, 0.9};
  return d;
}

INSTANTIATE_TEST_SUITE_P(Models, VisionUndistortRoundTrip,
                         ::testing::Values(Distortion{}, Poly(-0.3, 0.0), Poly(0.1, 0.02),
                                           Poly(-0.25, 0.05), Analytic(-0.2, 0.03), Piecewise()));

// The renderer's table of r / rd against the exact inverse, between its nodes (where the linear
// interpolation error is largest) and at both ends of its range.
class VisionRadialScaleTable : public ::testing::TestWithParam<Distortion> {};

TEST_P(VisionRadialScaleTable, InterpolatesTheExactInverseWithin1e9) {
  const double max_rd = 0.5;
  auto u = RadialUndistorter::Create(GetParam(), max_rd);
  ASSERT_TRUE(u.has_value()) << u.error().ToString();
  auto table = RadialScaleTable::Create(*u);
  ASSERT_TRUE(table.has_value()) << table.error().ToString();
  const double step = max_rd / RadialScaleTable::kNodes;
  double worst = 0.0;
  for (int i = 0; i < RadialScaleTable::kNodes; i += 7) {
    for (double frac : {0.5, 0.25, 0.999}) {
      const double rd = (i + frac) * step;
      auto exact = u->UndistortRadius(rd);
      ASSERT_TRUE(exact.has_value());
      auto scale = table->Scale(rd);
      ASSERT_TRUE(scale.has_value());
      worst = std::max(worst, std::abs(*scale - *exact / rd) / (*exact / rd));
    }
  }
  EXPECT_LT(worst, 1e-9);
  auto at_end = table->Scale(max_rd);
  ASSERT_TRUE(at_end.has_value());
  EXPECT_NEAR(*at_end, *u->UndistortRadius(max_rd) / max_rd, 1e-12);
  // At the centre the ratio is its limit 1 / f(0) (not 1 for the piecewise model).
  const Distortion& d = GetParam();
  auto at_zero = table->Scale(0.0);
  ASSERT_TRUE(at_zero.has_value());
  EXPECT_NEAR(*at_zero, 1.0 / RadialFactor(d.model, d.coeffs.data(), 0.0, d.r2), 1e-12);
  for (double rd : {1e-6, 0.3 * step}) {
    auto scale = table->Scale(rd);
    ASSERT_TRUE(scale.has_value());
    EXPECT_NEAR(*scale, *u->UndistortRadius(rd) / rd, 1e-9) << "rd " << rd;
  }
  EXPECT_EQ(table->Scale(max_rd * 1.0001).error().code, Errc::kInvalidArgument);
  EXPECT_EQ(table->Scale(-1e-6).error().code, Errc::kInvalidArgument);
  EXPECT_EQ(table->Scale(std::nan("")).error().code, Errc::kInvalidArgument);
}

INSTANTIATE_TEST_SUITE_P(Models, VisionRadialScaleTable,
                         ::testing::Values(Poly(-0.3, 0.0), Poly(0.1, 0.02), Poly(-0.25, 0.05),
                                           Analytic(-0.2, 0.03), Analytic(0.15, -0.05), Piecewise()));

// Strong barrel distortion folds r f(r) over inside the image: no inverse exists there.
TEST(VisionRadialUndistorter, FoldingModelIsNotInvertible) {
  // r (1 - 1.5 r^2) peaks at r = 0.471, distorted radius 0.314; a wide image reaches 0.5.
  auto u = RadialUndistorter::Create(Poly(-1.5, 0.0), 0.5);
  ASSERT_FALSE(u.has_value());
  EXPECT_EQ(u.error().code, Errc::kNotInvertible);
}

TEST(VisionRadialUndistorter, RejectsRadiusOutsideTheTable) {
  auto u = RadialUndistorter::Create(Poly(-0.2, 0.0), 0.4);
  ASSERT_TRUE(u.has_value());
  EXPECT_EQ(u->UndistortRadius(0.41).error().code, Errc::kInvalidArgument);
  EXPECT_EQ(u->UndistortRadius(std::nan("")).error().code, Errc::kInvalidArgument);
  EXPECT_EQ(u->UndistortRadius(-0.1).error().code, Errc::kInvalidArgument);
}

TEST(VisionRadialUndistorter, RejectsNonFiniteCoefficients) {
  auto u = RadialUndistorter::Create(Poly(std::nan(""), 0.0), 0.4);
  ASSERT_FALSE(u.has_value());
  EXPECT_EQ(u.error().code, Errc::kNonFinite);
}

}  // namespace
}  // namespace ptzcal::calib::vision
