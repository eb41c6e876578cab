// Noise-free and degenerate cases of the Kim-Hong closed form (eqs 11-15) and of the "previous"
// varying-focal linear method (eqs 5-10). Homographies are built here from the rotation.h
// convention (H = K_k ref_from_cam^T K_0^-1 with ref_from_cam = R_x(alpha) R_y(beta), eq 11's
// composition), not from the library's KimHongHomography, so a sign slip in either is caught.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <random>

#include "calib/core/rotation.h"
#include "calib/pantilt/pan_tilt_closed_form.h"
#include "calib/pantilt/varying_focal_linear.h"
#include "tests/support/eigen_matchers.h"

namespace ptzcal::calib {
namespace {

struct Config {
  double f0, fk, alpha, beta;
};

Eigen::Matrix3d Diag(double f) { return Eigen::Vector3d(f, f, 1.0).asDiagonal(); }

Eigen::Matrix3d TrueHomography(const Config& c) {
  const Eigen::Matrix3d ref_from_cam = RotX(c.alpha) * RotY(c.beta);
  return Diag(c.fk) * ref_from_cam.transpose() * Diag(c.f0).inverse();
}

// f in [300, 3000] px, |angles| in [1, 30] deg with random signs, an arbitrary scale on H.
std::vector<Config> RandomConfigs(int n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> f(300.0, 3000.0);
  std::uniform_real_distribution<double> ang(1.0, 30.0);
  std::bernoulli_distribution sign(0.5);
  std::vector<Config> out;
  for (int i = 0; i < n; ++i) {
    const double a = DegToRad(ang(rng)) * (sign(rng) ? 1.0 : -1.0);
    const double b = DegToRad(ang(rng)) * (sign(rng) ? 1.0 : -1.0);
    out.push_back({f(rng), f(rng), a, b});
  }
  return out;
}

void ExpectRel(double actual, double expected, double rel, const char* what, int i) {
  EXPECT_LE(std::abs(actual - expected), rel * std::abs(expected))
      << what << " config " << i << ": " << actual << " vs " << expected;
}

TEST(PanTiltClosedForm, RecoversRandomConfigurationsToMachinePrecision) {
  const auto configs = RandomConfigs(500, 42);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> scale(-5.0, 5.0);
  for (size_t i = 0; i < configs.size(); ++i) {
    const Config& c = configs[i];
    double s = scale(rng);
    if (std::abs(s) < 0.1) s = 1.0;
    const auto r = PanTiltFromHomography(s * TrueHomography(c));
    ASSERT_TRUE(r.has_value()) << r.error().ToString();
    ExpectRel(r->f0_px, c.f0, 1e-9, "f0", i);
    ExpectRel(r->fk_px, c.fk, 1e-9, "fk", i);
    ExpectRel(r->focal_ratio, c.fk / c.f0, 1e-9, "ratio", i);
    ExpectRel(r->alpha_rad, c.alpha, 1e-9, "alpha", i);
    ExpectRel(r->beta_rad, c.beta, 1e-9, "beta", i);
    EXPECT_TRUE(r->focal_observable);
    EXPECT_LT(r->structure_error, 1e-9);
    const Eigen::Matrix3d want = RotX(c.alpha) * RotY(c.beta);
    EXPECT_THAT(r->ref_from_cam, testing::EigenNear(want, 1e-9));
    // The project-convention angles describe the same rotation.
    EXPECT_THAT(OrientationFromPanTiltRollDeg(r->angles), testing::EigenNear(want, 1e-9));
  }
}

TEST(PanTiltClosedForm, SignsFollowProjectConvention) {
  // Tilt up (alpha > 0) alone: the project tilt is +alpha, pan and roll 0.
  const auto up = PanTiltFromHomography(TrueHomography({1000, 1000, DegToRad(5.0), 0.0}));
  ASSERT_TRUE(up.has_value()) << up.error().ToString();
  EXPECT_NEAR(up->angles.tilt_deg, 5.0, 1e-9);
  EXPECT_NEAR(up->angles.pan_deg, 0.0, 1e-9);
  EXPECT_NEAR(up->angles.roll_deg, 0.0, 1e-9);
  EXPECT_EQ(up->f0_formula, KimHongF0Formula::kH23H32);
  // A point on the optical axis of the reference moves down in image k when the camera tilts
  // up (y down): check the homography itself, so the convention is not circular.
  const Eigen::Vector3d p = TrueHomography({1000, 1000, DegToRad(5.0), 0.0}) * Eigen::Vector3d::UnitZ();
  EXPECT_GT(p.y() / p.z(), 0.0);
  // Pan right alone.
  const auto right = PanTiltFromHomography(TrueHomography({800, 1200, 0.0, DegToRad(7.0)}));
  ASSERT_TRUE(right.has_value()) << right.error().ToString();
  EXPECT_NEAR(right->angles.pan_deg, 7.0, 1e-9);
  EXPECT_NEAR(right->angles.tilt_deg, 0.0, 1e-9);
  EXPECT_NEAR(right->f0_px, 800.0, 800.0 * 1e-9);
  EXPECT_NEAR(right->fk_px, 1200.0, 1200.0 * 1e-9);
  EXPECT_EQ(right->f0_formula, KimHongF0Formula::kH13H31);
}

TEST(PanTiltClosedForm, PureZoomReportsRatioOnly) {
  const Eigen::Matrix3d h = Diag(1100.0) * Diag(1000.0).inverse();
  const auto r = PanTiltFromHomography(h);
  ASSERT_TRUE(r.has_value()) << r.error().ToString();
  EXPECT_FALSE(r->focal_observable);
  EXPECT_EQ(r->f0_formula, KimHongF0Formula::kNone);
  EXPECT_NEAR(r->focal_ratio, 1.1, 1.1e-12);
  EXPECT_EQ(r->alpha_rad, 0.0);
  EXPECT_EQ(r->beta_rad, 0.0);
  EXPECT_TRUE(std::isfinite(r->f0_px));
  EXPECT_TRUE(std::isfinite(r->fk_px));
}

TEST(PanTiltClosedForm, InverseDirectionIsRejected) {
  // H^-1 maps image k to the reference. For rotations about both axes it is not of the eq 11
  // form (its (2,1) entry is sin(alpha) sin(beta) after conditioning) and must be refused rather
  // than returned with f0 and fk swapped.
  const auto configs = RandomConfigs(300, 11);
  for (size_t i = 0; i < configs.size(); ++i) {
    const auto r = PanTiltFromHomography(TrueHomography(configs[i]).inverse());
    ASSERT_FALSE(r.has_value()) << "config " << i << " f0 " << r->f0_px << " fk " << r->fk_px;
    EXPECT_EQ(r.error().code, Errc::kDegenerateInput) << r.error().ToString();
  }
}

TEST(PanTiltClosedForm, TransposeIsRejected) {
  const auto configs = RandomConfigs(300, 12);
  for (size_t i = 0; i < configs.size(); ++i) {
    const auto r = PanTiltFromHomography(TrueHomography(configs[i]).transpose());
    EXPECT_FALSE(r.has_value()) << "config " << i << " f0 " << r->f0_px;
  }
}

TEST(PanTiltClosedForm, InverseOfSingleAxisRotationIsAmbiguousAndDocumented) {
  // About one axis only, H^-1 is itself an exact eq 11 homography (of the inverse motion), so no
  // check on H can tell the directions apart: the closed form reads it as the inverse motion.
  // This pins the documented behaviour (docs/pantilt.md): f0 and fk swapped, the angle negated.
  const auto r = PanTiltFromHomography(TrueHomography({900, 1300, DegToRad(4.0), 0.0}).inverse());
  ASSERT_TRUE(r.has_value()) << r.error().ToString();
  EXPECT_NEAR(r->f0_px, 1300.0, 1300.0 * 1e-9);
  EXPECT_NEAR(r->fk_px, 900.0, 900.0 * 1e-9);
  EXPECT_NEAR(r->alpha_rad, DegToRad(-4.0), 1e-12);
}

TEST(PanTiltClosedForm, RollIsRejected) {
  const Config c{1000, 1100, DegToRad(3.0), DegToRad(4.0)};
  const Eigen::Matrix3d ref_from_cam = RotX(c.alpha) * RotY(c.beta) * RotZ(DegToRad(2.0));
  const Eigen::Matrix3d h = Diag(c.fk) * ref_from_cam.transpose() * Diag(c.f0).inverse();
  const auto r = PanTiltFromHomography(h);
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, Errc::kDegenerateInput);
}

TEST(PanTiltClosedForm, BadInputGivesErrors) {
  Eigen::Matrix3d h = TrueHomography({1000, 1100, 0.01, 0.02});
  h(1, 2) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(PanTiltFromHomography(h).error().code, Errc::kNonFinite);
  h(1, 2) = std::numeric_limits<double>::infinity();
  EXPECT_EQ(PanTiltFromHomography(h).error().code, Errc::kNonFinite);
  EXPECT_EQ(PanTiltFromHomography(Eigen::Matrix3d::Zero()).error().code, Errc::kDegenerateInput);
  Eigen::Matrix3d singular = Eigen::Matrix3d::Identity();
  singular(1, 1) = 0.0;
  EXPECT_EQ(PanTiltFromHomography(singular).error().code, Errc::kDegenerateInput);
  PanTiltClosedFormOptions bad;
  bad.nominal_f0_px = -1.0;
  EXPECT_EQ(PanTiltFromHomography(Eigen::Matrix3d::Identity(), bad).error().code,
            Errc::kInvalidArgument);
}

TEST(VaryingFocalLinear, RecoversRandomConfigurationsToMachinePrecision) {
  const auto configs = RandomConfigs(500, 43);
  for (double scale : {1.0, 500.0}) {
    for (size_t i = 0; i < configs.size(); ++i) {
      const Config& c = configs[i];
      const auto r = VaryingFocalFromHomography(-2.5 * TrueHomography(c), {.conditioning_scale_px = scale});
      ASSERT_TRUE(r.has_value()) << r.error().ToString();
      ExpectRel(r->f0_px, c.f0, 1e-9, "f0", i);
      ExpectRel(r->fk_px, c.fk, 1e-9, "fk", i);
      ExpectRel(r->alpha_rad, c.alpha, 1e-9, "alpha", i);
      ExpectRel(r->beta_rad, c.beta, 1e-9, "beta", i);
      EXPECT_THAT(r->ref_from_cam, testing::EigenNear(Eigen::Matrix3d(RotX(c.alpha) * RotY(c.beta)), 1e-9));
    }
  }
}

TEST(VaryingFocalLinear, PureZoomIsDegenerateMotion) {
  const auto r = VaryingFocalFromHomography(Diag(1.1), {.conditioning_scale_px = 500.0});
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, Errc::kDegenerateMotion);
}

TEST(VaryingFocalLinear, BadInputGivesErrors) {
  Eigen::Matrix3d h = TrueHomography({1000, 1100, 0.01, 0.02});
  EXPECT_EQ(VaryingFocalFromHomography(h, {.conditioning_scale_px = 0.0}).error().code,
            Errc::kInvalidArgument);
  h(0, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(VaryingFocalFromHomography(h).error().code, Errc::kNonFinite);
  EXPECT_EQ(VaryingFocalFromHomography(Eigen::Matrix3d::Zero()).error().code,
            Errc::kDegenerateInput);
}

}  // namespace
}  // namespace ptzcal::calib
