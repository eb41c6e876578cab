// PanTiltFromPoints: pixel pairs from the shared synthetic generator (calib/synthetic), shifted
// by the image centre, through the DLT and the closed form; the statistical pure-zoom test.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "calib/core/rotation.h"
#include "calib/pantilt/pan_tilt_closed_form.h"
#include "calib/synthetic/synthetic_scene.h"

namespace ptzcal::calib {
namespace {

constexpr ImageSize kSize{640, 480};

std::vector<Eigen::Vector4d> ScenePairs(double f0, double fk, double alpha, double beta,
                                        double sigma, uint64_t seed) {
  SyntheticView v0;
  v0.id = "ref";
  v0.intrinsics = Intrinsics::SquarePixels(f0, kSize.Centre().x(), kSize.Centre().y());
  SyntheticView v1;
  v1.id = "k";
  v1.intrinsics = Intrinsics::SquarePixels(fk, kSize.Centre().x(), kSize.Centre().y());
  v1.ref_from_cam = KimHongToOrientation(alpha, beta);
  SyntheticSceneOptions options;
  options.image_size = kSize;
  options.points_per_view = 100;
  options.noise_sigma_px = sigma;
  options.seed = seed;
  return MakeRotatingScene({v0, v1}, options).Correspondences(0, 1);
}

TEST(PanTiltFromPoints, NoiseFreeSceneRecovered) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> f(300.0, 3000.0), ang(3.0, 20.0);
  std::bernoulli_distribution sign(0.5);
  for (int i = 0; i < 200; ++i) {
    const double f0 = f(rng), fk = f(rng);
    const double a = DegToRad(ang(rng)) * (sign(rng) ? 1 : -1);
    const double b = DegToRad(ang(rng)) * (sign(rng) ? 1 : -1);
    const auto pairs = ScenePairs(f0, fk, a, b, 0.0, 100 + i);
    if (pairs.size() < 20) continue;  // a narrow zoomed view may see few points of the other
    const auto r = PanTiltFromPoints(pairs, kSize);
    ASSERT_TRUE(r.has_value()) << r.error().ToString();
    const PanTiltCalibration& c = r->calibration;
    ASSERT_TRUE(c.focal_observable);
    // The DLT's SVD on conditioned coordinates loses a few digits against the exact H.
    EXPECT_NEAR(c.f0_px, f0, 1e-8 * f0) << i;
    EXPECT_NEAR(c.fk_px, fk, 1e-8 * fk) << i;
    EXPECT_NEAR(c.alpha_rad, a, 1e-8 * std::abs(a)) << i;
    EXPECT_NEAR(c.beta_rad, b, 1e-8 * std::abs(b)) << i;
    EXPECT_LT(r->rms_px, 1e-8);
  }
}

TEST(PanTiltFromPoints, NoisyPureZoomIsRatioOnly) {
  for (uint64_t seed = 1; seed <= 50; ++seed) {
    const auto r = PanTiltFromPoints(ScenePairs(1000.0, 1200.0, 0.0, 0.0, 1.0, seed), kSize);
    ASSERT_TRUE(r.has_value()) << r.error().ToString();
    EXPECT_FALSE(r->calibration.focal_observable) << "seed " << seed << " chi2 " << r->pure_zoom_chi2;
    EXPECT_NEAR(r->calibration.focal_ratio, 1.2, 0.01);
  }
}

TEST(PanTiltFromPoints, NoisyClearRotationIsObservable) {
  for (uint64_t seed = 1; seed <= 50; ++seed) {
    const auto r =
        PanTiltFromPoints(ScenePairs(1000.0, 1200.0, DegToRad(2.0), DegToRad(3.0), 1.0, seed), kSize);
    ASSERT_TRUE(r.has_value()) << r.error().ToString();
    EXPECT_TRUE(r->calibration.focal_observable) << "seed " << seed;
  }
}

TEST(PanTiltFromPoints, BadInput) {
  auto pairs = ScenePairs(1000.0, 1100.0, 0.05, 0.05, 0.0, 9);
  ASSERT_GE(pairs.size(), 10u);
  EXPECT_EQ(PanTiltFromPoints(std::span(pairs).first(4), kSize).error().code, Errc::kTooFewPoints);
  EXPECT_EQ(PanTiltFromPoints(pairs, ImageSize{0, 480}).error().code, Errc::kInvalidArgument);
  std::vector<Eigen::Vector4d> same(30, Eigen::Vector4d(10.0, 20.0, 30.0, 40.0));
  EXPECT_EQ(PanTiltFromPoints(same, kSize).error().code, Errc::kDegenerateInput);
  pairs[3](1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(PanTiltFromPoints(pairs, kSize).error().code, Errc::kNonFinite);
}

}  // namespace
}  // namespace ptzcal::calib
