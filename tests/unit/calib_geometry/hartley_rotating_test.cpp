#include "calib/geometry/hartley_rotating.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "calib/geometry/chaining.h"
#include "calib/geometry/hartley_experiment.h"
#include "calib/synthetic/synthetic_scene.h"
#include "tests/support/eigen_matchers.h"
#include "tests/unit/calib_geometry/test_util.h"

namespace ptzcal::calib {
namespace {

using ptzcal::testing::EigenNear;
using test::MaxRelError;
using test::RandomRotation;
using test::RotationHomography;
using test::Uniform;

const ImageSize kSize{640, 480};

// Hartley constant-K: principal point up to +-50 px off centre, skew up to +-5 px, fx != fy.
Intrinsics RandomGeneralIntrinsics(std::mt19937_64& rng) {
  const double f = Uniform(rng, 300.0, 3000.0);
  return {f, f * Uniform(rng, 0.85, 1.15), Uniform(rng, -5.0, 5.0), 320.0 + Uniform(rng, -50, 50),
          240.0 + Uniform(rng, -50, 50)};
}

TEST(UpperCholesky, UpperFactorWithPositiveDiagonal) {
  // Non-zero principal point and skew: the other factor (K^T K = C) would differ here.
  const Intrinsics k{900.0, 850.0, 4.0, 300.0, 210.0};
  const Eigen::Matrix3d c = k.K() * k.K().transpose();
  auto got = UpperCholesky(-7.0 * c);  // any scale and sign
  ASSERT_TRUE(got.has_value());
  EXPECT_THAT(*got, EigenNear(k.K(), 1e-9 * 900.0));
  EXPECT_EQ((*got)(1, 0), 0.0);
  EXPECT_EQ((*got)(2, 0), 0.0);
  EXPECT_EQ((*got)(2, 1), 0.0);
  const Eigen::Matrix3d indefinite = Eigen::Vector3d(1.0, 1.0, -1.0).asDiagonal();
  EXPECT_EQ(UpperCholesky(indefinite).error().code, Errc::kNotPositiveDefinite);
  EXPECT_EQ(UpperCholesky(Eigen::Matrix3d::Zero()).error().code, Errc::kNotPositiveDefinite);
}

TEST(CalibrateRotatingLinear, NominalRandomConfigurationsBothDirections) {
  std::mt19937_64 rng(101);
  double worst = 0.0;
  for (int trial = 0; trial < 400; ++trial) {
    const Intrinsics k = RandomGeneralIntrinsics(rng);
    const int n = 2 + trial % 4;
    std::vector<Eigen::Matrix3d> orient, hs, hs_inv;
    for (int j = 0; j < n; ++j) {
      orient.push_back(RandomRotation(rng));
      // Arbitrary scale: the solver must det-normalise.
      hs.push_back(Uniform(rng, 0.2, 5.0) * RotationHomography(k, orient.back()));
      hs_inv.push_back(hs.back().inverse());
    }
    auto r = CalibrateRotatingLinear(hs, {kSize});
    ASSERT_TRUE(r.has_value()) << "trial " << trial << ": " << r.error().ToString();
    const double err = MaxRelError(r->intrinsics, k);
    worst = std::max(worst, err);
    EXPECT_LT(err, 1e-9) << "trial " << trial;
    ASSERT_EQ(r->ref_from_cam.size(), static_cast<size_t>(n + 1));
    EXPECT_THAT(r->ref_from_cam[0], EigenNear(Eigen::Matrix3d::Identity(), 0.0));
    for (int j = 0; j < n; ++j)
      EXPECT_THAT(r->ref_from_cam[j + 1], EigenNear(orient[j], 1e-9)) << "trial " << trial;
    EXPECT_TRUE(r->unobservable.empty());
    EXPECT_LT(r->focal_rel_sigma, 1e-8);
    EXPECT_LT(r->singular_value_ratio, 1e-8);
    EXPECT_GE(r->condition_number, 1.0);

    // The other direction (x_0 ~ H^-1 x_j): the same K, the rotations transposed.
    auto ri = CalibrateRotatingLinear(hs_inv, {kSize});
    ASSERT_TRUE(ri.has_value()) << ri.error().ToString();
    EXPECT_LT(MaxRelError(ri->intrinsics, k), 1e-9) << "trial " << trial;
    for (int j = 0; j < n; ++j)
      EXPECT_THAT(ri->ref_from_cam[j + 1], EigenNear(Eigen::Matrix3d(orient[j].transpose()), 1e-9));
  }
  RecordProperty("worst_relative_error", std::to_string(worst));
}

TEST(CalibrateRotatingLinear, NominalThroughDltAndChaining) {
  // Synthetic points -> Section 5.2 chaining -> Section 6, noise-free.
  const Intrinsics k{1200.0, 1150.0, -3.0, 350.0, 200.0};
  std::vector<SyntheticView> views{{"a", k, Eigen::Matrix3d::Identity(), {}},
                                   {"b", k, OrientationFromPanTiltRollDeg({10.0, 2.0, 1.0}), {}},
                                   {"c", k, OrientationFromPanTiltRollDeg({-4.0, 8.0, -2.0}), {}},
                                   {"d", k, OrientationFromPanTiltRollDeg({6.0, -5.0, 20.0}), {}}};
  const SyntheticScene scene = MakeRotatingScene(views, {});
  std::vector<ImagePairMatches> matches;
  for (int a = 0; a < 4; ++a)
    for (int b = a + 1; b < 4; ++b) matches.push_back({a, b, scene.Correspondences(a, b)});
  ChainOptions co;
  co.reference = 0;
  auto chain = ChainTransforms(4, matches, co);
  ASSERT_TRUE(chain.has_value());
  std::vector<Eigen::Matrix3d> hs;
  for (int j = 1; j < 4; ++j) hs.push_back(chain->transforms[j]->h_from_ref);
  auto r = CalibrateRotatingLinear(hs, {kSize});
  ASSERT_TRUE(r.has_value()) << r.error().ToString();
  EXPECT_LT(MaxRelError(r->intrinsics, k), 1e-9);
  for (int j = 1; j < 4; ++j) EXPECT_THAT(r->ref_from_cam[j], EigenNear(views[j].ref_from_cam, 1e-9));
}

TEST(CalibrateRotatingLinear, NumericalStabilityScaleInvariance) {
  // Scaling pixel units by 10 (image and K) must scale K by 10 exactly; the conditioning makes
  // the solver indifferent to the unit. Also a long focal length with 1 deg rotations.
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 50; ++trial) {
    const Intrinsics k = RandomGeneralIntrinsics(rng);
    const Intrinsics k10{10 * k.fx, 10 * k.fy, 10 * k.skew, 10 * k.cx, 10 * k.cy};
    std::vector<Eigen::Matrix3d> hs, hs10;
    for (int j = 0; j < 3; ++j) {
      const Eigen::Matrix3d r = RandomRotation(rng, 1.0, 1.5);
      hs.push_back(RotationHomography(k, r));
      hs10.push_back(RotationHomography(k10, r));
    }
    auto a = CalibrateRotatingLinear(hs, {kSize});
    auto b = CalibrateRotatingLinear(hs10, {{6400, 4800}});
    ASSERT_TRUE(a && b);
    EXPECT_LT(MaxRelError(a->intrinsics, k), 1e-9);
    EXPECT_LT(MaxRelError(b->intrinsics, k10), 1e-9);
  }
}

// Hartley Table 3 protocol (Section 10.1): 3 views with principal rays within 10 deg of +z
// and arbitrary roll, 100 points on the sphere each seen by two views or more, 700 x 460,
// k_u = k_v = 1000, noise 1.0 px on each coordinate, 100 runs, Section 5.2 chaining + Section 6.
// Paper (Choleski rows): mean k_u 997.6, sigma 24.5. Statistics over the runs reported ok with the
// focal length observable; near-exceptional runs (Section 12) are counted. Asserted: the plain
// mean within 1.5% of 1000, at most 3 runs flagged or failed, none of the rest off by > 15%, the
// median within 1.5% and the robust sigma under 30. The plain sigma (33.1) is printed, not
// asserted: the unweighted equations are not efficient on this protocol; the weighted form
// (hartley_weighted_test.cpp) is, and is held to the paper's sigma.
TEST(CalibrateRotatingLinear, NoiseStabilityHartleyTable3) {
  const auto st = hartley_experiment::RunTable3(1.0, 1, 100, hartley_experiment::LinearMethod::kSection6);
  std::printf("Table 3, noise 1.0: mean k_u %.1f std %.1f (paper 997.6, 24.5) over %d runs; %d "
              "flagged focal-unobservable, %d failed; median %.1f robust sigma %.1f; %d off by > "
              "15%%\n",
              st.mean[0], st.sigma[0], st.ok, st.flagged, st.failed, st.ku_median,
              st.ku_robust_sigma, st.ku_far);
  EXPECT_EQ(st.ok + st.flagged + st.failed, 100);
  EXPECT_LE(st.flagged + st.failed, 3);
  EXPECT_NEAR(st.mean[0], 1000.0, 15.0);
  EXPECT_EQ(st.ku_far, 0);
  EXPECT_NEAR(st.ku_median, 1000.0, 15.0);
  EXPECT_LT(st.ku_robust_sigma, 30.0);
}

// Section 12 made quantitative: with every principal ray within 0.2 deg of +z and arbitrary roll,
// both rotations are nearly about the principal axis and 1 px of noise leaves the focal length
// undetermined; the method must say so for most draws rather than return a number. (Not all: the
// first-order sigma underestimates by about 2x, docs/geometry.md. At 1 deg the focal length is
// still determined to about 10%, and is not expected to be flagged.)
TEST(CalibrateRotatingLinear, NearExceptionalMotionIsFlagged) {
  int flagged = 0, total = 0;
  for (int run = 0; run < 20; ++run) {
    auto r = hartley_experiment::RunRotatingLinear(
        hartley_experiment::MakeMultiView({.cone_deg = 0.2}, 1 + run), 1.0);
    if (!r) continue;  // not positive definite: also no focal length
    ++total;
    if (!r->unobservable.empty()) {
      ++flagged;
      EXPECT_NE(std::find(r->unobservable.begin(), r->unobservable.end(), "focal"),
                r->unobservable.end());
      EXPECT_GE(r->focal_rel_sigma, 1.0 / 6.0);
    }
  }
  EXPECT_GE(total, 10);
  EXPECT_GT(2 * flagged, total) << flagged << " of " << total;
}

// The uncertainty is first order in the noise: with the same noise directions at half the level
// it halves, and it vanishes on exact data.
TEST(CalibrateRotatingLinear, FocalSigmaScalesWithNoise) {
  for (uint64_t seed : {1u, 2u, 3u}) {
    const auto config = hartley_experiment::MakeMultiView({}, seed);
    auto a = hartley_experiment::RunRotatingLinear(config, 0.5);
    auto b = hartley_experiment::RunRotatingLinear(config, 0.25);
    auto exact = hartley_experiment::RunRotatingLinear(config, 0.0);
    ASSERT_TRUE(a && b && exact);
    EXPECT_NEAR(b->focal_rel_sigma / a->focal_rel_sigma, 0.5, 0.05) << "seed " << seed;
    EXPECT_LT(exact->focal_rel_sigma, 1e-9);
    EXPECT_TRUE(exact->unobservable.empty());
  }
}

TEST(CalibrateRotatingLinear, DegenerateTooFewHomographies) {
  const std::vector<Eigen::Matrix3d> one{RotationHomography({800, 800, 0, 320, 240},
                                                            OrientationFromPanTiltRollDeg({5, 5, 0}))};
  EXPECT_EQ(CalibrateRotatingLinear(one, {kSize}).error().code, Errc::kTooFewPoints);
  EXPECT_EQ(CalibrateRotatingLinear({}, {kSize}).error().code, Errc::kTooFewPoints);
}

TEST(CalibrateRotatingLinear, DegenerateIdenticalFrames) {
  const std::vector<Eigen::Matrix3d> same(3, 2.0 * Eigen::Matrix3d::Identity());
  auto r = CalibrateRotatingLinear(same, {kSize});
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, Errc::kDegenerateMotion);
}

TEST(CalibrateRotatingLinear, DegenerateOneAxis) {
  // Every rotation about the same axis (here pure pans): a one-parameter family of K fits.
  const Intrinsics k{800, 820, 1, 300, 250};
  std::vector<Eigen::Matrix3d> hs{RotationHomography(k, OrientationFromPanTiltRollDeg({5, 0, 0})),
                                  RotationHomography(k, OrientationFromPanTiltRollDeg({-12, 0, 0})),
                                  RotationHomography(k, OrientationFromPanTiltRollDeg({20, 0, 0}))};
  auto r = CalibrateRotatingLinear(hs, {kSize});
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, Errc::kDegenerateMotion);
  // One rotating view and one identical frame: the same.
  std::vector<Eigen::Matrix3d> one_moving{hs[0], Eigen::Matrix3d::Identity()};
  EXPECT_EQ(CalibrateRotatingLinear(one_moving, {kSize}).error().code, Errc::kDegenerateMotion);
}

TEST(CalibrateRotatingLinear, DegenerateNotPositiveDefinite) {
  // Lorentz boosts preserve the indefinite conic diag(1, 1, -1) (B C B^T = C, which is eq 4), so
  // the linear solution is that conic: no real K. Built in conditioned units and mapped to pixels.
  auto boost = [](double rapidity, bool along_x) {
    Eigen::Matrix3d b = Eigen::Matrix3d::Identity();
    const int i = along_x ? 0 : 1;
    b(i, i) = b(2, 2) = std::cosh(rapidity);
    b(i, 2) = b(2, i) = std::sinh(rapidity);
    return b;
  };
  const double s = 0.5 * (kSize.width + kSize.height);
  Eigen::Matrix3d t;
  t << 1 / s, 0, -320 / s, 0, 1 / s, -240 / s, 0, 0, 1;
  // Composed with rotations about z (which preserve the conic too) so that the trace still
  // reads as a rotation angle and the views are not discarded as identical frames.
  std::vector<Eigen::Matrix3d> hs{t.inverse() * boost(0.2, true) * RotZ(DegToRad(60.0)) * t,
                                  t.inverse() * boost(0.15, false) * RotZ(DegToRad(-40.0)) * t};
  ASSERT_GT(ConjugateRotationAngleDeg(hs[0]), 1.0);
  ASSERT_GT(ConjugateRotationAngleDeg(hs[1]), 1.0);
  auto r = CalibrateRotatingLinear(hs, {kSize});
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, Errc::kNotPositiveDefinite);
}

TEST(CalibrateRotatingLinear, DegenerateBadInput) {
  Eigen::Matrix3d nan = Eigen::Matrix3d::Identity();
  nan(0, 1) = std::numeric_limits<double>::quiet_NaN();
  const Eigen::Matrix3d ok = RotationHomography({800, 800, 0, 320, 240},
                                                OrientationFromPanTiltRollDeg({5, 5, 0}));
  EXPECT_EQ(CalibrateRotatingLinear(std::vector<Eigen::Matrix3d>{ok, nan}, {kSize}).error().code,
            Errc::kNonFinite);
  EXPECT_EQ(CalibrateRotatingLinear(std::vector<Eigen::Matrix3d>{ok, Eigen::Matrix3d::Zero()},
                                    {kSize})
                .error()
                .code,
            Errc::kDegenerateInput);
  EXPECT_EQ(CalibrateRotatingLinear(std::vector<Eigen::Matrix3d>{ok, ok}, {{0, 480}}).error().code,
            Errc::kInvalidArgument);
}

TEST(ConjugateRotationAngleDeg, MatchesTheRotation) {
  const Intrinsics k{700, 690, 2, 310, 250};
  EXPECT_NEAR(ConjugateRotationAngleDeg(
                  3.0 * RotationHomography(k, OrientationFromPanTiltRollDeg({17.0, 0, 0}))),
              17.0, 1e-9);
  EXPECT_NEAR(ConjugateRotationAngleDeg(Eigen::Matrix3d::Identity()), 0.0, 1e-12);
}

}  // namespace
}  // namespace ptzcal::calib
