// Kim-Hong Section 4.1 protocol (500 x 500, 100 random grid points, f0 = 1000, f1 = 1100,
// alpha = beta = 0..1 deg step 0.05, noise on both images, 100 trials): the acceptance of
// the closed forms. The expected figures are the paper's (Fig. 1a/b and its text:
// the previous method fails up to 0.25 deg at sigma 0.5 and 0.55 deg at sigma 1.0), with the
// ranges given by the issue, never our own output.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "calib/core/rotation.h"
#include "calib/pantilt/kim_hong_simulation.h"
#include "calib/pantilt/pan_tilt_closed_form.h"

namespace ptzcal::calib {
namespace {

constexpr int kTrials = 100;
constexpr int kSteps = 20;  // 0 .. 1 deg in 0.05 deg

std::vector<KimHongClosedFormStats> RunSweep(double sigma) {
  KimHongProtocol protocol;
  protocol.noise_sigma_px = sigma;
  std::vector<KimHongClosedFormStats> out;
  for (int i = 0; i <= kSteps; ++i)
    out.push_back(RunKimHongClosedForm(protocol, 0.05 * i, kTrials, 100000 * (i + 1) + 17));
  return out;
}

// The smallest angle from which the previous method succeeds in every trial at every larger
// angle of the sweep (+infinity if it never does up to 1 deg).
double PreviousThresholdDeg(const std::vector<KimHongClosedFormStats>& sweep) {
  double threshold = INFINITY;
  for (int i = kSteps; i >= 0; --i) {
    if (sweep[i].previous_ok != kTrials) break;
    threshold = sweep[i].angle_deg;
  }
  return threshold;
}

TEST(KimHongProtocol, ProtocolDataMatchTheSetup) {
  KimHongProtocol protocol;
  const KimHongTrial t = MakeKimHongTrial(protocol, DegToRad(1.0), 5);
  ASSERT_EQ(t.noisy.size(), 100u);
  // Noise-free pairs satisfy eq 11's homography exactly, and the closed form recovers it.
  const auto r = PanTiltFromPoints(t.truth, protocol.image_size);
  ASSERT_TRUE(r.has_value()) << r.error().ToString();
  EXPECT_NEAR(r->calibration.f0_px, 1000.0, 1e-6);
  EXPECT_NEAR(r->calibration.fk_px, 1100.0, 1e-6);
  EXPECT_NEAR(r->calibration.alpha_rad, DegToRad(1.0), 1e-10);
  EXPECT_NEAR(r->calibration.beta_rad, DegToRad(1.0), 1e-10);
  // Every pair lies inside both images, on the grid in the reference one.
  for (const auto& p : t.truth) {
    EXPECT_GE(p.minCoeff(), 0.0);
    EXPECT_LT(p.maxCoeff(), 500.0);
    EXPECT_NEAR(std::fmod(p(0) - 5.0, 10.0), 0.0, 1e-9);
  }
  // Noise is on both images with the protocol's sigma (400 draws: within 4 standard errors).
  double ss = 0.0;
  for (size_t i = 0; i < t.noisy.size(); ++i) ss += (t.noisy[i] - t.truth[i]).squaredNorm();
  const double sigma_hat = std::sqrt(ss / (4.0 * t.noisy.size()));
  EXPECT_NEAR(sigma_hat, 1.0, 4.0 / std::sqrt(800.0));
}

TEST(KimHongProtocol, ProposedAlwaysSucceedsRatioOnlyAtZero) {
  for (double sigma : {0.5, 1.0, 1.5, 2.0}) {
    const auto sweep = RunSweep(sigma);
    for (const auto& s : sweep) {
      EXPECT_EQ(s.proposed_ok, kTrials) << "sigma " << sigma << " angle " << s.angle_deg;
      EXPECT_NEAR(s.proposed_mean_ratio, 1.1, 1.1e-3) << "sigma " << sigma << " angle " << s.angle_deg;
    }
    EXPECT_EQ(sweep[0].proposed_ratio_only, kTrials) << "sigma " << sigma;
  }
}

TEST(KimHongProtocol, PreviousMethodThresholdsAsInThePaper) {
  const double t05 = PreviousThresholdDeg(RunSweep(0.5));
  EXPECT_GE(t05, 0.2 - 1e-9);
  EXPECT_LE(t05, 0.45 + 1e-9);
  const double t10 = PreviousThresholdDeg(RunSweep(1.0));
  EXPECT_GE(t10, 0.5 - 1e-9);
  EXPECT_LE(t10, 0.85 + 1e-9);
}

TEST(KimHongProtocol, ProposedF0IsBiasedLowByTheEq14Rule) {
  // Documented property (math notes): with alpha = beta the eq 14 selection is correlated with
  // the noise, so the mean f0 near 1 deg is a few percent low. This pins the sign, so that a
  // change that hides or flips it is noticed.
  KimHongProtocol protocol;
  protocol.noise_sigma_px = 1.0;
  const auto s = RunKimHongClosedForm(protocol, 1.0, 400, 99);
  EXPECT_LT(s.proposed_mean_f0_px, 990.0);
  EXPECT_GT(s.proposed_mean_f0_px, 900.0);
}

}  // namespace
}  // namespace ptzcal::calib
