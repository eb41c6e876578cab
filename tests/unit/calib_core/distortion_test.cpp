#include "calib/core/distortion.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "calib/core/camera_model.h"
#include "calib/core/distortion_inverse.h"
#include "tests/support/eigen_matchers.h"

namespace ptzcal::calib {
namespace {

using ptzcal::testing::EigenNear;

constexpr ImageSize kImage{640, 480};

// Ma, Chen & Moore Table II, "Public" rows (Zhang's images). The table orders the intrinsics
// (alpha, gamma, u0, beta, v0); ours are (fx, fy, skew, cx, cy).
struct PolyTableII {
  static Distortion MakeDistortion() { return {DistortionModel::kPoly, {-0.2286, 0.1905, 0.0}, 0.0}; }
  static Intrinsics MakeIntrinsics() { return {832.4860, 832.5157, 0.2042, 303.9605, 206.5811}; }
};
struct AnalyticTableII {
  static Distortion MakeDistortion() {
    return {DistortionModel::kAnalytic, {-0.0215, -0.1566, 0.0}, 0.0};
  }
  static Intrinsics MakeIntrinsics() { return {833.6508, 833.6866, 0.2075, 303.9847, 206.5553}; }
};
// The table does not print r2 (the largest undistorted radius of Zhang's corners at the optimum);
// 0.426 is what the calibration of tests/unit/calib_target finds. The outer part of the image lies
// beyond it and is extrapolated, which the round trip must survive too.
struct PiecewiseTableII {
  static Distortion MakeDistortion() {
    return {DistortionModel::kPiecewise, {0.9908, -0.0936, 0.9653}, 0.426};
  }
  static Intrinsics MakeIntrinsics() { return {831.7068, 831.7362, 0.2047, 303.9738, 206.5670}; }
};
struct NoDistortion {
  static Distortion MakeDistortion() { return Distortion::Identity(DistortionModel::kNone); }
  static Intrinsics MakeIntrinsics() { return {832.5, 832.53, 0.2, 303.96, 206.59}; }
};

template <typename Model>
class DistortionModelTest : public ::testing::Test {};

using Models = ::testing::Types<PolyTableII, AnalyticTableII, PiecewiseTableII, NoDistortion>;
TYPED_TEST_SUITE(DistortionModelTest, Models);

// Every pixel of a 4-px grid over the whole image, corners and edges included.
std::vector<Eigen::Vector2d> ImageGrid() {
  std::vector<Eigen::Vector2d> grid;
  for (int v = 0; v <= kImage.height; v += 4)
    for (int u = 0; u <= kImage.width; u += 4) grid.emplace_back(u, v);
  return grid;
}

TYPED_TEST(DistortionModelTest, TableIIModelIsInvertibleOverTheImage) {
  const auto report = CheckInvertible(TypeParam::MakeDistortion(), TypeParam::MakeIntrinsics(), kImage);
  ASSERT_TRUE(report.has_value()) << report.error().ToString();
  // The farthest corner of a 640x480 image from (304, 207) is (640, 480): about 0.52 at f = 832.
  EXPECT_GT(report->max_distorted_radius, 0.5);
  EXPECT_LT(report->max_distorted_radius, 0.55);
}

// Observed (distorted) pixels -> undistorted -> distorted again.
TYPED_TEST(DistortionModelTest, UndistortThenDistortRoundTripsOverTheImage) {
  const Distortion d = TypeParam::MakeDistortion();
  const Intrinsics k = TypeParam::MakeIntrinsics();
  double worst_px = 0.0;
  for (const Eigen::Vector2d& px : ImageGrid()) {
    const auto und = UndistortPixel(k, d, px);
    ASSERT_TRUE(und.has_value()) << px.transpose() << ": " << und.error().ToString();
    worst_px = std::max(worst_px, (DistortPixel(k, d, und->point) - px).norm());
  }
  EXPECT_LE(worst_px, 1e-9);
}

// Ideal (undistorted) pixels -> distorted -> undistorted again.
TYPED_TEST(DistortionModelTest, DistortThenUndistortRoundTripsOverTheImage) {
  const Distortion d = TypeParam::MakeDistortion();
  const Intrinsics k = TypeParam::MakeIntrinsics();
  double worst_px = 0.0;
  for (const Eigen::Vector2d& px : ImageGrid()) {
    const auto und = UndistortPixel(k, d, DistortPixel(k, d, px));
    ASSERT_TRUE(und.has_value()) << px.transpose() << ": " << und.error().ToString();
    worst_px = std::max(worst_px, (und->point - px).norm());
  }
  EXPECT_LE(worst_px, 1e-9);
}

// The pixel helpers must agree with Ma eq (5): u_d - u0 = (u - u0) f(r), with r from A^-1 (u, v, 1)
// (here written out by hand, independently of the library's back-projection).
TYPED_TEST(DistortionModelTest, DistortPixelIsEquationFive) {
  const Distortion d = TypeParam::MakeDistortion();
  const Intrinsics k = TypeParam::MakeIntrinsics();
  for (const Eigen::Vector2d& px : {Eigen::Vector2d(10, 20), Eigen::Vector2d(600, 450),
                                    Eigen::Vector2d(310, 200), Eigen::Vector2d(0, 480)}) {
    const double y = (px.y() - k.cy) / k.fy;
    const double x = (px.x() - k.cx - k.skew * y) / k.fx;
    const double f = RadialFactor(d.model, d.coeffs.data(), std::hypot(x, y), d.r2);
    const Eigen::Vector2d expected(k.cx + (px.x() - k.cx) * f, k.cy + (px.y() - k.cy) * f);
    EXPECT_THAT(DistortPixel(k, d, px), EigenNear(expected, 1e-9));
  }
}

// DistortNormalized instantiated with ceres::Jet: derivatives with respect to the point and the
// coefficients against central finite differences.
TYPED_TEST(DistortionModelTest, JetDerivativesMatchFiniteDifferences) {
  using Jet = ceres::Jet<double, 5>;
  const Distortion d = TypeParam::MakeDistortion();
  const int nc = NumDistortionCoeffs(d.model);
  // Points on both sides of the piecewise knot r1 = 0.213 but not on it.
  for (const Eigen::Vector2d& p : {Eigen::Vector2d(0.11, -0.07), Eigen::Vector2d(-0.3, 0.25),
                                   Eigen::Vector2d(0.35, 0.2)}) {
    std::array<Jet, kMaxDistortionCoeffs> cj;
    for (int i = 0; i < kMaxDistortionCoeffs; ++i) cj[i] = Jet(d.coeffs[i], 2 + i);
    const Jet xj(p.x(), 0), yj(p.y(), 1);
    Jet xd, yd;
    DistortNormalized(d.model, cj.data(), d.r2, xj, yj, &xd, &yd);

    auto eval = [&](int var, double h) {
      std::array<double, kMaxDistortionCoeffs> c = d.coeffs;
      double x = p.x(), y = p.y();
      if (var == 0) x += h;
      if (var == 1) y += h;
      if (var >= 2) c[var - 2] += h;
      double ox, oy;
      DistortNormalized(d.model, c.data(), d.r2, x, y, &ox, &oy);
      return Eigen::Vector2d(ox, oy);
    };
    for (int var = 0; var < 2 + nc; ++var) {
      const double h = 1e-6;
      const Eigen::Vector2d fd = (eval(var, h) - eval(var, -h)) / (2.0 * h);
      EXPECT_NEAR(xd.v[var], fd.x(), 1e-8) << "variable " << var << " at " << p.transpose();
      EXPECT_NEAR(yd.v[var], fd.y(), 1e-8) << "variable " << var << " at " << p.transpose();
    }
    EXPECT_DOUBLE_EQ(xd.a, eval(-1, 0.0).x());
  }
}

// Jets at the principal point (r = 0) must not produce NaN (no sqrt of 0 in the chain).
TYPED_TEST(DistortionModelTest, JetAtTheCentreIsFinite) {
  using Jet = ceres::Jet<double, 2>;
  const Distortion d = TypeParam::MakeDistortion();
  std::array<Jet, kMaxDistortionCoeffs> cj;
  for (int i = 0; i < kMaxDistortionCoeffs; ++i) cj[i] = Jet(d.coeffs[i]);
  Jet xd, yd;
  DistortNormalized(d.model, cj.data(), d.r2, Jet(0.0, 0), Jet(0.0, 1), &xd, &yd);
  EXPECT_TRUE(std::isfinite(xd.a) && std::isfinite(xd.v[0]) && std::isfinite(xd.v[1]));
  EXPECT_TRUE(std::isfinite(yd.a) && std::isfinite(yd.v[0]) && std::isfinite(yd.v[1]));
  // At the centre f(0) = 1, so the Jacobian is the identity.
  EXPECT_NEAR(xd.v[0], 1.0, 1e-15);
  EXPECT_NEAR(yd.v[1], 1.0, 1e-15);
}

// Model (7) by hand: r_d = r (1 + k1 r + k2 r^2) for known r, then back.
TEST(DistortionAnalytic, RecoversKnownRadii) {
  const Distortion d{DistortionModel::kAnalytic, {-0.0215, -0.1566, 0.0}, 0.0};
  for (double r = 0.0; r <= 0.9; r += 0.01) {
    const double rd = r * (1.0 - 0.0215 * r - 0.1566 * r * r);
    const auto got = UndistortRadius(d, rd);
    ASSERT_TRUE(got.has_value()) << got.error().ToString();
    EXPECT_NEAR(got->r, r, 1e-15);
    EXPECT_FALSE(got->extrapolated);
  }
}

// With k2 < 0 the cubic of Section II-B has three real roots: a negative one, the wanted one and
// one beyond the turning point. The closed form must return the middle one.
TEST(DistortionAnalytic, ChoosesTheMiddleOfThreeRealRoots) {
  const double k1 = -0.0215, k2 = -0.1566;
  const Distortion d{DistortionModel::kAnalytic, {k1, k2, 0.0}, 0.0};
  const double rd = 0.5;
  auto g = [&](double r) { return r * (1.0 + k1 * r + k2 * r * r) - rd; };
  // The roots bracketed by sign changes of g, found independently by scanning.
  std::vector<double> roots;
  for (double r = -10.0; r < 10.0; r += 1e-3)
    if (g(r) * g(r + 1e-3) < 0.0) roots.push_back(r);
  ASSERT_EQ(roots.size(), 3u);
  ASSERT_LT(roots[0], 0.0);
  const auto got = UndistortRadius(d, rd);
  ASSERT_TRUE(got.has_value()) << got.error().ToString();
  EXPECT_GE(got->r, roots[1]);
  EXPECT_LE(got->r, roots[1] + 1e-3);
  EXPECT_NEAR(g(got->r), 0.0, 1e-15);
}

// A tiny k2 makes Cardano in r lose every digit (a = k1/k2 and b = 1/k2 explode); the solution
// in t = r_d / r must not.
TEST(DistortionAnalytic, TinyCubicCoefficientIsStable) {
  for (const double k2 : {1e-9, -1e-12, 1e-15, 0.0}) {
    const Distortion d{DistortionModel::kAnalytic, {-0.05, k2, 0.0}, 0.0};
    for (const double r : {0.01, 0.3, 0.7}) {
      const double rd = r * (1.0 - 0.05 * r + k2 * r * r);
      const auto got = UndistortRadius(d, rd);
      ASSERT_TRUE(got.has_value()) << got.error().ToString();
      EXPECT_NEAR(got->r, r, 1e-15) << "k2 = " << k2;
    }
  }
}

// Model (6) converges to 1e-12 in normalised units: the residual r f(r) - r_d is at rounding level.
TEST(DistortionPoly, ConvergesToTolerance) {
  const Distortion d{DistortionModel::kPoly, {-0.2286, 0.1905, 0.0}, 0.0};
  for (double r = 0.0; r <= 1.2; r += 0.013) {
    const double rd = r * (1.0 - 0.2286 * r * r + 0.1905 * r * r * r * r);
    const auto got = UndistortRadius(d, rd);
    ASSERT_TRUE(got.has_value()) << got.error().ToString();
    EXPECT_NEAR(got->r, r, 1e-12);
  }
}

TEST(DistortionPoly, ReportsNonConvergenceAtTheIterationCap) {
  const Distortion d{DistortionModel::kPoly, {-0.2286, 0.1905, 0.0}, 0.0};
  UndistortOptions options;
  options.max_iterations = 1;
  const auto got = UndistortRadius(d, 0.5, options);
  ASSERT_FALSE(got.has_value());
  EXPECT_EQ(got.error().code, Errc::kNoConvergence);
  const auto px = UndistortPixel(PolyTableII::MakeIntrinsics(), d, {620.0, 470.0}, options);
  ASSERT_FALSE(px.has_value());
  EXPECT_EQ(px.error().code, Errc::kNoConvergence);
  // The default cap is enough for the same point.
  EXPECT_TRUE(UndistortRadius(d, 0.5).has_value());
}

TEST(DistortionPoly, RejectsAZeroIterationCap) {
  const Distortion d{DistortionModel::kPoly, {-0.2286, 0.1905, 0.0}, 0.0};
  UndistortOptions options;
  options.max_iterations = 0;
  const auto got = UndistortRadius(d, 0.5, options);
  ASSERT_FALSE(got.has_value());
  EXPECT_EQ(got.error().code, Errc::kInvalidArgument);
}

// Strong barrel distortion: r f(r) = r - r^3 turns at r = 1/sqrt(3), where it reaches 0.385, short
// of the 640x480 image corner at about 0.52.
TEST(DistortionInvertibility, NonMonotonicPolyIsDetected) {
  const Distortion d{DistortionModel::kPoly, {-1.0, 0.0, 0.0}, 0.0};
  const auto turning = FirstTurningRadius(d);
  ASSERT_TRUE(turning.has_value());
  EXPECT_NEAR(*turning, 1.0 / std::sqrt(3.0), 1e-15);
  const auto report = CheckInvertible(d, PolyTableII::MakeIntrinsics(), kImage);
  ASSERT_FALSE(report.has_value());
  EXPECT_EQ(report.error().code, Errc::kNotInvertible);
  const auto corner = UndistortPixel(PolyTableII::MakeIntrinsics(), d, {640.0, 480.0});
  ASSERT_FALSE(corner.has_value());
  EXPECT_EQ(corner.error().code, Errc::kNotInvertible);
  // Near the centre the same model still inverts.
  EXPECT_TRUE(UndistortPixel(PolyTableII::MakeIntrinsics(), d, {320.0, 220.0}).has_value());
}

// r f(r) = r - 3 r^2 + 2.5 r^3 rises to 0.10 at r = 0.237, falls, and rises again: r_d = 0.2 has
// a root only on the third branch. Answering with it would be a silent mis-inversion.
TEST(DistortionInvertibility, RootOnALaterBranchIsNotReturned) {
  const Distortion d{DistortionModel::kAnalytic, {-3.0, 2.5, 0.0}, 0.0};
  const double rd = 0.2;
  auto g = [](double r) { return r * (1.0 - 3.0 * r + 2.5 * r * r); };
  ASSERT_LT(g(0.237), rd);
  ASSERT_GT(g(1.0), rd);  // the later-branch root exists
  const auto got = UndistortRadius(d, rd);
  ASSERT_FALSE(got.has_value());
  EXPECT_EQ(got.error().code, Errc::kNotInvertible);
  // A radius on the first branch is still fine.
  const auto small = UndistortRadius(d, g(0.1));
  ASSERT_TRUE(small.has_value()) << small.error().ToString();
  EXPECT_NEAR(small->r, 0.1, 1e-15);
}

TEST(DistortionInvertibility, NonMonotonicPiecewiseIsDetected) {
  // f drops to 0.6 at r1 = 0.25 with slope -3: r f(r) peaks inside the image.
  const Distortion d{DistortionModel::kPiecewise, {0.6, -3.0, 0.3}, 0.5};
  const auto report = CheckInvertible(d, PiecewiseTableII::MakeIntrinsics(), kImage);
  ASSERT_FALSE(report.has_value());
  EXPECT_EQ(report.error().code, Errc::kNotInvertible);
}

// Eq (14): the segments meet with equal value and slope at r1 = r2/2, f(0) = 1 and f(r2) = f2.
TEST(DistortionPiecewise, SegmentsAreC1AtTheKnot) {
  const double c[3] = {0.9908, -0.0936, 0.9653};
  const double r2 = 0.426;
  const auto s = PiecewiseFromKnots(c, r2);
  const double r1 = r2 / 2.0;
  EXPECT_DOUBLE_EQ(s.r1, r1);
  EXPECT_NEAR(s.a0, 1.0, 1e-15);
  EXPECT_NEAR(s.a0 + s.a1 * r1 + s.a2 * r1 * r1, c[0], 1e-14);
  EXPECT_NEAR(s.b0 + s.b1 * r1 + s.b2 * r1 * r1, c[0], 1e-14);
  EXPECT_NEAR(s.a1 + 2.0 * s.a2 * r1, c[1], 1e-13);
  EXPECT_NEAR(s.b1 + 2.0 * s.b2 * r1, c[1], 1e-13);
  EXPECT_NEAR(s.b0 + s.b1 * r2 + s.b2 * r2 * r2, c[2], 1e-14);
}

// Each segment is solved in its own interval, and points past r2 are flagged.
TEST(DistortionPiecewise, UndistortsEachSegmentAndFlagsExtrapolation) {
  const Distortion d = PiecewiseTableII::MakeDistortion();
  const auto s = PiecewiseFromKnots(d.coeffs.data(), d.r2);
  for (int i = 0; i <= 140; ++i) {
    const double r = 0.005 * i;
    const double f = r <= s.r1 ? s.a0 + s.a1 * r + s.a2 * r * r : s.b0 + s.b1 * r + s.b2 * r * r;
    const auto got = UndistortRadius(d, r * f);
    ASSERT_TRUE(got.has_value()) << got.error().ToString();
    EXPECT_NEAR(got->r, r, 1e-15);
    if (std::abs(r - d.r2) > 1e-9) {
      EXPECT_EQ(got->extrapolated, r > d.r2) << "r = " << r;
    }
  }
  const auto far = UndistortPixel(PiecewiseTableII::MakeIntrinsics(), d, {640.0, 480.0});
  ASSERT_TRUE(far.has_value());
  EXPECT_TRUE(far->extrapolated);
  const auto near = UndistortPixel(PiecewiseTableII::MakeIntrinsics(), d, {320.0, 220.0});
  ASSERT_TRUE(near.has_value());
  EXPECT_FALSE(near->extrapolated);
}

TEST(DistortionInput, DegenerateInputsGiveErrors) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const Intrinsics k = PolyTableII::MakeIntrinsics();
  const Distortion poly = PolyTableII::MakeDistortion();

  auto code = [](const auto& r) { return r.has_value() ? std::optional<Errc>() : r.error().code; };
  EXPECT_EQ(code(UndistortPixel(k, poly, {nan, 3.0})), Errc::kNonFinite);
  EXPECT_EQ(code(UndistortRadius(poly, -0.1)), Errc::kInvalidArgument);
  EXPECT_EQ(code(UndistortRadius(poly, std::numeric_limits<double>::infinity())), Errc::kNonFinite);
  Distortion bad = poly;
  bad.coeffs[1] = nan;
  EXPECT_EQ(code(UndistortRadius(bad, 0.1)), Errc::kNonFinite);
  EXPECT_EQ(code(CheckInvertible(bad, k, kImage)), Errc::kNonFinite);
  Distortion no_r2 = PiecewiseTableII::MakeDistortion();
  no_r2.r2 = 0.0;
  EXPECT_EQ(code(UndistortRadius(no_r2, 0.1)), Errc::kInvalidArgument);
  Intrinsics zero_f = k;
  zero_f.fx = 0.0;
  EXPECT_EQ(code(UndistortPixel(zero_f, poly, {1.0, 2.0})), Errc::kInvalidArgument);
  EXPECT_EQ(code(CheckInvertible(poly, k, ImageSize{0, 480})), Errc::kInvalidArgument);

  // The principal point itself undistorts to itself.
  const auto centre = UndistortPixel(k, poly, {k.cx, k.cy});
  ASSERT_TRUE(centre.has_value());
  EXPECT_THAT(centre->point, EigenNear(Eigen::Vector2d(k.cx, k.cy), 1e-12));
}

TEST(DistortionNames, RoundTrip) {
  for (const auto m : {DistortionModel::kNone, DistortionModel::kPoly, DistortionModel::kAnalytic,
                       DistortionModel::kPiecewise}) {
    EXPECT_EQ(ParseDistortionModel(ToString(m)), m);
  }
  EXPECT_EQ(ParseDistortionModel("opencv"), std::nullopt);
}

}  // namespace
}  // namespace ptzcal::calib
