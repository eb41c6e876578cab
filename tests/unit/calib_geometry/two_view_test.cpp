#include "calib/geometry/two_view.h"

#include <gtest/gtest.h>
#include <gmock/gmock.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "calib/geometry/hartley_experiment.h"
#include "calib/geometry/homography.h"
#include "tests/support/eigen_matchers.h"
#include "tests/unit/calib_geometry/test_util.h"

namespace ptzcal::calib {
namespace {

using ::testing::ElementsAre;
using ::testing::IsEmpty;
using ::testing::UnorderedElementsAre;
using ptzcal::testing::EigenNear;
using test::MaxRelError;
using test::RandomUnit;
using test::RotationHomography;
using test::Uniform;

const ImageSize kSize{640, 480};

TwoViewOptions Opts(TwoViewConstraint c) {
  TwoViewOptions o;
  o.constraint = c;
  o.image_size = kSize;
  return o;
}

double AngleToDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return RadToDeg(std::acos(std::min(1.0, std::abs(a.dot(b)))));
}

// A rotation of 1-30 deg about a random axis at least 10 deg away from each of `avoid`.
Eigen::Matrix3d RotationAwayFrom(std::mt19937_64& rng, const std::vector<Eigen::Vector3d>& avoid) {
  for (;;) {
    const Eigen::Vector3d axis = RandomUnit(rng);
    bool ok = true;
    for (const auto& a : avoid) ok = ok && AngleToDeg(axis, a) > 10.0;
    if (ok) return Eigen::AngleAxisd(DegToRad(Uniform(rng, 1.0, 30.0)), axis).toRotationMatrix();
  }
}

void ExpectRecovers(const Intrinsics& k, const Eigen::Matrix3d& orient, TwoViewConstraint c,
                    int trial) {
  const Eigen::Matrix3d h = RotationHomography(k, orient);
  for (const bool inverse : {false, true}) {
    auto r = CalibrateTwoView(inverse ? Eigen::Matrix3d(h.inverse()) : h, Opts(c));
    ASSERT_TRUE(r.has_value()) << "trial " << trial << ": " << r.error().ToString();
    EXPECT_LT(MaxRelError(r->intrinsics, k), 1e-9) << "trial " << trial << " inverse " << inverse;
    const Eigen::Matrix3d want = inverse ? Eigen::Matrix3d(orient.transpose()) : orient;
    EXPECT_THAT(r->ref_from_cam[1], EigenNear(want, 1e-9)) << "trial " << trial;
    EXPECT_NEAR(r->rotation_angle_deg, RadToDeg(Eigen::AngleAxisd(orient).angle()), 1e-9);
    EXPECT_THAT(r->unobservable, IsEmpty()) << "trial " << trial;
  }
}

TEST(CalibrateTwoView, NominalZeroSkew) {
  // Zero skew assumed; fx != fy and an off-centre principal point are free.
  std::mt19937_64 rng(31);
  for (int trial = 0; trial < 300; ++trial) {
    const double f = Uniform(rng, 300.0, 3000.0);
    const Intrinsics k{f, f * Uniform(rng, 0.85, 1.15), 0.0, 320.0 + Uniform(rng, -50, 50),
                       240.0 + Uniform(rng, -50, 50)};
    ExpectRecovers(k,
                   RotationAwayFrom(rng, {Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(),
                                          Eigen::Vector3d::UnitZ()}),
                   TwoViewConstraint::kZeroSkew, trial);
  }
}

TEST(CalibrateTwoView, NominalSquarePixels) {
  // Square pixels assumed (fx = fy, skew 0), off-centre principal point.
  std::mt19937_64 rng(37);
  for (int trial = 0; trial < 300; ++trial) {
    const double f = Uniform(rng, 300.0, 3000.0);
    const Intrinsics k{f, f, 0.0, 320.0 + Uniform(rng, -50, 50), 240.0 + Uniform(rng, -50, 50)};
    ExpectRecovers(k, RotationAwayFrom(rng, {Eigen::Vector3d::UnitZ()}),
                   TwoViewConstraint::kSquarePixels, trial);
  }
}

TEST(CalibrateTwoView, NominalSquarePixelsPanAboutY) {
  // Table 8's motion, noise-free: 19.29 deg about y, principal point (20, 30) off centre.
  const auto config = hartley_experiment::MakeTwoView({}, 3);
  auto r = hartley_experiment::RunTwoView(config, 0.0, TwoViewConstraint::kSquarePixels);
  ASSERT_TRUE(r.has_value()) << r.error().ToString();
  EXPECT_LT(MaxRelError(r->intrinsics, {1000, 1000, 0, 370, 260}), 1e-9);
  EXPECT_NEAR(r->rotation_angle_deg, 19.29, 1e-9);
  EXPECT_THAT(r->unobservable, IsEmpty());
  EXPECT_THAT(r->axis_in_cam, EigenNear(Eigen::Vector3d(0, 1, 0), 1e-9));
}

TEST(CalibrateTwoView, NumericalStabilityLongFocalSmallRotation) {
  // f = 3000 px, 1 deg: the homography is within 1e-2 of the identity.
  const Intrinsics k{3000, 2900, 0, 300, 260};
  const Eigen::Matrix3d orient =
      Eigen::AngleAxisd(DegToRad(1.0), Eigen::Vector3d(0.5, 0.7, 0.3).normalized()).toRotationMatrix();
  auto r = CalibrateTwoView(RotationHomography(k, orient), Opts(TwoViewConstraint::kZeroSkew));
  ASSERT_TRUE(r.has_value());
  EXPECT_LT(MaxRelError(r->intrinsics, k), 1e-9);
}

// Hartley Table 8 (Section 13.1): 100 matches, 50% overlap, square pixels, noise 0.5 px.
// Paper, single run: k_u 1011.7 (1.2% high), p_u 19.2, p_v 35.2, angle 19.07. Over 100 seeded
// runs the mean k_u must be within 3% of 1000 and the principal point within 15 px on average.
TEST(CalibrateTwoView, NoiseStabilityHartleyTable8) {
  double sum_ku = 0.0, sum_pp = 0.0, sum_angle = 0.0;
  int ok = 0;
  for (int run = 0; run < 100; ++run) {
    const auto config = hartley_experiment::MakeTwoView({}, 100 + run);
    auto r = hartley_experiment::RunTwoView(config, 0.5, TwoViewConstraint::kSquarePixels);
    if (!r) continue;
    ++ok;
    sum_ku += r->intrinsics.fx;
    sum_pp += std::hypot(r->intrinsics.cx - 370.0, r->intrinsics.cy - 260.0);
    sum_angle += r->rotation_angle_deg;
  }
  ASSERT_GE(ok, 98);
  std::printf("Table 8, noise 0.5, %d runs: mean k_u %.1f, mean pp error %.1f px, angle %.2f\n", ok,
              sum_ku / ok, sum_pp / ok, sum_angle / ok);
  EXPECT_NEAR(sum_ku / ok, 1000.0, 30.0);
  EXPECT_LT(sum_pp / ok, 15.0);
  EXPECT_NEAR(sum_angle / ok, 19.29, 0.5);
}

TEST(CalibrateTwoView, ExceptionalRotationAboutXZeroSkew) {
  // Hartley Section 12: about x, K diag(a, 1, 1) fits too; zero skew cannot fix fx.
  const Intrinsics k{1000, 950, 0, 340, 210};
  auto r = CalibrateTwoView(RotationHomography(k, OrientationFromPanTiltRollDeg({0, 12, 0})),
                            Opts(TwoViewConstraint::kZeroSkew));
  ASSERT_TRUE(r.has_value()) << r.error().ToString();
  EXPECT_THAT(r->unobservable, ElementsAre("fx"));
  // What the motion does fix is exact.
  EXPECT_NEAR(r->intrinsics.fy, k.fy, 1e-9 * k.fy);
  EXPECT_NEAR(r->intrinsics.cx, k.cx, 1e-9 * k.cx);
  EXPECT_NEAR(r->intrinsics.cy, k.cy, 1e-9 * k.cy);
  EXPECT_NEAR(r->intrinsics.skew, 0.0, 1e-9 * k.fx);
  EXPECT_TRUE(r->intrinsics.IsFinite());
  EXPECT_NEAR(r->rotation_angle_deg, 12.0, 1e-9);
  EXPECT_LT(r->conditioning, 1e-6);
  // With square pixels instead, the same motion is fine (fx is tied to fy).
  const Intrinsics ks{1000, 1000, 0, 340, 210};
  auto s = CalibrateTwoView(RotationHomography(ks, OrientationFromPanTiltRollDeg({0, 12, 0})),
                            Opts(TwoViewConstraint::kSquarePixels));
  ASSERT_TRUE(s.has_value());
  EXPECT_THAT(s->unobservable, IsEmpty());
  EXPECT_LT(MaxRelError(s->intrinsics, ks), 1e-9);
}

TEST(CalibrateTwoView, ExceptionalRotationAboutYZeroSkew) {
  const Intrinsics k{1000, 950, 0, 340, 210};
  auto r = CalibrateTwoView(RotationHomography(k, OrientationFromPanTiltRollDeg({15, 0, 0})),
                            Opts(TwoViewConstraint::kZeroSkew));
  ASSERT_TRUE(r.has_value()) << r.error().ToString();
  EXPECT_THAT(r->unobservable, ElementsAre("fy"));
  EXPECT_NEAR(r->intrinsics.fx, k.fx, 1e-9 * k.fx);
  EXPECT_NEAR(r->intrinsics.cx, k.cx, 1e-9 * k.cx);
  EXPECT_NEAR(r->intrinsics.cy, k.cy, 1e-9 * k.cy);
}

TEST(CalibrateTwoView, ExceptionalRotationAboutPrincipalAxis) {
  const Intrinsics k{1000, 1000, 0, 340, 210};
  for (auto c : {TwoViewConstraint::kZeroSkew, TwoViewConstraint::kSquarePixels}) {
    auto r = CalibrateTwoView(RotationHomography(k, OrientationFromPanTiltRollDeg({0, 0, 25})),
                              Opts(c));
    ASSERT_TRUE(r.has_value()) << r.error().ToString();
    EXPECT_THAT(r->unobservable, UnorderedElementsAre("focal", "fx", "fy", "skew"));
    // Only the principal point and fx / fy are fixed (Section 12).
    EXPECT_NEAR(r->intrinsics.cx, k.cx, 1e-9 * k.cx);
    EXPECT_NEAR(r->intrinsics.cy, k.cy, 1e-9 * k.cy);
    EXPECT_NEAR(r->intrinsics.fx / r->intrinsics.fy, 1.0, 1e-9);
    EXPECT_NEAR(r->rotation_angle_deg, 25.0, 1e-9);
  }
}

TEST(CalibrateTwoView, DegenerateIdenticalFrames) {
  for (auto c : {TwoViewConstraint::kZeroSkew, TwoViewConstraint::kSquarePixels}) {
    auto r = CalibrateTwoView(Eigen::Matrix3d::Identity(), Opts(c));
    ASSERT_FALSE(r.has_value());
    EXPECT_EQ(r.error().code, Errc::kDegenerateMotion);
  }
  // Identical frames seen through noisy matches: a DLT homography close to, not equal to, I.
  const auto config = hartley_experiment::MakeTwoView({0.0, 100, {1000, 1000, 0, 350, 230}}, 9);
  auto r = hartley_experiment::RunTwoView(config, 0.2, TwoViewConstraint::kSquarePixels);
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, Errc::kDegenerateMotion);
}

TEST(CalibrateTwoView, DegenerateBadInput) {
  Eigen::Matrix3d nan = Eigen::Matrix3d::Identity();
  nan(2, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(CalibrateTwoView(nan, Opts(TwoViewConstraint::kZeroSkew)).error().code,
            Errc::kNonFinite);
  EXPECT_EQ(CalibrateTwoView(Eigen::Matrix3d::Zero(), Opts(TwoViewConstraint::kZeroSkew))
                .error()
                .code,
            Errc::kDegenerateInput);
  TwoViewOptions bad = Opts(TwoViewConstraint::kZeroSkew);
  bad.image_size = {};
  EXPECT_EQ(CalibrateTwoView(Eigen::Matrix3d::Identity(), bad).error().code,
            Errc::kInvalidArgument);
}

TEST(CalibrateTwoView, DegenerateThreePointsNeverReachTheSolver) {
  // The pipeline's first step already refuses: three matches are too few for a homography.
  const std::vector<Eigen::Vector4d> three{{0, 0, 1, 1}, {100, 0, 101, 2}, {0, 100, 3, 99}};
  EXPECT_EQ(HomographyFromPoints(three).error().code, Errc::kTooFewPoints);
}

}  // namespace
}  // namespace ptzcal::calib
