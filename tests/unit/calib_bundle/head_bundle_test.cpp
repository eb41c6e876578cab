// The head's geometry in the bundle: a head with every term non-zero, three zoom settings of a 6x
// lens. Noise-free to near machine precision from a start at the ideal head; with noise and
// quantised encoders within a few reported sd; the confounds reported as null with their reason.
#include <gtest/gtest.h>

#include <cmath>

#include "calib/bundle/head_estimation.h"
#include "calib/bundle/head_scenes.h"

namespace ptzcal::calib {
namespace {

HeadGeometry AcceptanceHead() {
  // A mock reporting 1.004 x true pan and 0.997 x true tilt + 0.7 deg: true = scale x reported + offset.
  HeadGeometry h;
  h.pan_scale = 1.0 / 1.004;
  h.tilt_scale = 1.0 / 0.997;
  h.tilt_offset_deg = -0.7 / 0.997;
  h.collimation_deg = 0.3;
  h.trunnion_deg = 0.2;
  h.camera_roll_deg = 0.5;
  return h;
}

BundleZoomGroup Lens(double f, double cx, double cy, double k1) {
  BundleZoomGroup g;
  g.intrinsics = Intrinsics::SquarePixels(f, cx, cy);
  g.distortion.model = DistortionModel::kPoly;
  g.distortion.coeffs = {k1, 0.0, 0.0};
  return g;
}

// Rings sized to each field: about +-0.3 field in pan and +-0.2 field in tilt.
HeadSceneSetting Setting(double f, double cx, double cy, double k1, double centre_tilt = 0.0) {
  HeadSceneSetting s;
  s.lens = Lens(f, cx, cy, k1);
  const double hfov = 2.0 * RadToDeg(std::atan(320.0 / f));
  s.pans_deg = {-0.6 * hfov, -0.3 * hfov, 0.0, 0.3 * hfov, 0.6 * hfov};
  s.tilts_deg = {-0.4 * hfov, 0.0, 0.4 * hfov};
  s.centre_tilt_deg = centre_tilt;
  return s;
}

HeadSceneOptions SixTimes(double sigma_px, double step_deg, uint64_t seed) {
  HeadSceneOptions o;
  o.head = AcceptanceHead();
  o.settings = {Setting(700.0, 326.0, 236.0, -0.08, 5.0), Setting(1714.6, 329.0, 234.0, -0.08),
                Setting(4200.0, 331.0, 232.0, -0.08)};
  o.pixel_sigma = sigma_px;
  o.step_deg = step_deg;
  o.points_per_view = 30;
  o.seed = seed;
  return o;
}

HeadEstimationOptions Options(double step_deg) {
  HeadEstimationOptions o;
  o.bundle.distortion_model = DistortionModel::kPoly;
  o.bundle.square_pixels = true;
  o.bundle.zero_skew = true;
  const double sigma = step_deg > 0.0 ? step_deg / std::sqrt(12.0) : 1e-4;
  o.head.pan_sigma_deg = sigma;
  o.head.tilt_sigma_deg = sigma;
  return o;
}

// Starts every setting 2% off in focal, 4 px off in the principal point, no distortion.
void PerturbStart(RotatingBundleProblem* p) {
  for (auto& g : p->groups) {
    g.intrinsics.fx *= 1.02;
    g.intrinsics.fy *= 1.02;
    g.intrinsics.cx -= 4.0;
    g.intrinsics.cy += 3.0;
    g.distortion.coeffs = {0.0, 0.0, 0.0};
  }
  p->initial_rays.clear();
}

double Term(const HeadGeometry& h, int i) {
  const double v[kNumHeadTerms] = {h.pan_scale, h.tilt_scale, h.tilt_offset_deg, h.collimation_deg, h.trunnion_deg,
                                   h.camera_roll_deg};
  return v[i];
}

TEST(HeadBundle, NoiseFreeRecoversEveryTerm) {
  auto scene = MakeHeadScene(SixTimes(0.0, 0.0, 3));
  ASSERT_TRUE(scene) << scene.error().ToString();
  RotatingBundleProblem p = scene->problem;
  PerturbStart(&p);
  auto r = EstimateHead(p, Options(0.0));
  ASSERT_TRUE(r) << r.error().ToString();
  EXPECT_TRUE(r->bundle.converged) << r->bundle.termination;
  for (int i = 0; i < kNumHeadTerms; ++i) {
    // (No stddev check here: with no noise the measured pixel noise is zero, and so is the
    // weight the priors get; the noisy test checks them.)
    EXPECT_NEAR(Term(r->head, i), Term(scene->head, i), i <= 1 ? 1e-9 : 1e-7) << kHeadTermNames[i];
  }
  for (size_t g = 0; g < scene->intrinsics.size(); ++g) {
    EXPECT_NEAR(r->bundle.intrinsics[g].fx / scene->intrinsics[g].fx, 1.0, 1e-9);
    EXPECT_NEAR(r->bundle.intrinsics[g].cx, scene->intrinsics[g].cx, 1e-6);
    EXPECT_NEAR(r->bundle.intrinsics[g].cy, scene->intrinsics[g].cy, 1e-6);
  }
  // The record's meaning, and the numbers of the mock that reports 1.004 x true on pan and
  // 0.997 x true + 0.7 on tilt.
  EXPECT_NEAR(r->head.pan_scale, 0.99602, 5e-6);
  EXPECT_NEAR(r->head.tilt_scale, 1.00301, 5e-6);
  EXPECT_NEAR(r->head.tilt_offset_deg, -0.7021, 5e-5);
  EXPECT_DOUBLE_EQ(r->bundle.encoder.pan_scale, r->head.pan_scale);
}

TEST(HeadBundle, NoisyQuantisedRecoveryIsWithinItsStddev) {
  double worst = 0.0;
  for (uint64_t seed : {11u, 12u}) {
    auto scene = MakeHeadScene(SixTimes(0.3, 0.01, seed));
    ASSERT_TRUE(scene) << scene.error().ToString();
    RotatingBundleProblem p = scene->problem;
    PerturbStart(&p);
    auto r = EstimateHead(p, Options(0.01));
    ASSERT_TRUE(r) << r.error().ToString();
    EXPECT_NEAR(r->pixel_noise_px, 0.3, 0.03);
    for (int i = 0; i < kNumHeadTerms; ++i) {
      ASSERT_TRUE(r->uncertainty[i].stddev) << kHeadTermNames[i] << ": " << r->uncertainty[i].reason;
      const double sd = *r->uncertainty[i].stddev;
      EXPECT_LT(sd, i <= 1 ? 5e-4 : 0.05) << kHeadTermNames[i];
      worst = std::max(worst, std::abs(Term(r->head, i) - Term(scene->head, i)) / sd);
    }
  }
  // Twelve normalised errors: all within 4 (a Gaussian exceeds it once in 16000).
  EXPECT_LT(worst, 4.0);
}

// With no tilt at all, trunnion and camera roll are the same roll: both null, with that reason.
TEST(HeadBundle, TrunnionAndRollAreOneRollWhenNothingTilts) {
  HeadSceneOptions o = SixTimes(0.0, 0.0, 5);
  o.settings.resize(1);
  o.settings[0].tilts_deg = {0.0};
  o.settings[0].centre_tilt_deg = 0.0;
  o.reading_jitter_deg = 0.0;
  o.head.tilt_offset_deg = 0.0;
  auto scene = MakeHeadScene(o);
  ASSERT_TRUE(scene) << scene.error().ToString();
  HeadEstimationOptions eo = Options(0.0);
  eo.head.estimate = {true, false, false, true, true, true};  // no tilt: the tilt terms are held
  auto r = EstimateHead(scene->problem, eo);
  ASSERT_TRUE(r) << r.error().ToString();
  for (int i : {4, 5}) {
    EXPECT_FALSE(r->uncertainty[i].stddev) << kHeadTermNames[i];
    EXPECT_NE(r->uncertainty[i].reason.find("roll"), std::string::npos) << r->uncertainty[i].reason;
  }
  EXPECT_EQ(r->uncertainty[1].reason, "held at its given value");
  EXPECT_TRUE(r->uncertainty[0].stddev);
}

TEST(HeadBundle, RefusesFramesWithoutReportedAngles) {
  auto scene = MakeHeadScene(SixTimes(0.0, 0.0, 3));
  ASSERT_TRUE(scene);
  RotatingBundleProblem p = scene->problem;
  p.frames[2].tilt_deg.reset();
  auto r = EstimateHead(p, Options(0.01));
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kInvalidArgument);
  HeadEstimationOptions bad = Options(0.01);
  bad.bundle.prior_sigma_deg = 0.5;
  EXPECT_EQ(EstimateHead(scene->problem, bad).error().code, Errc::kInvalidArgument);
}

}  // namespace
}  // namespace ptzcal::calib
