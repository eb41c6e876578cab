// Statistical behaviour of the bundle (fixed seeds):
//  - Hartley's 10-view set-up (Section 10.1), sigma 0.5 and 1.0 px, 200 Monte-Carlo runs: the RMSE
//    of fx is within 1.15x the Cramer-Rao bound of the same free parameters (fx = fy, cx, cy,
//    skew 0), and the reported standard deviations are honest (RMS within 20% of the RMSE).
//  - Hartley Section 13: on the Table 8 set-up at 2 px, a known rotation (held fixed, or priors of
//    0.001 deg) gives k_u within 0.5%, several times closer than with the rotation unknown.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "calib/bundle/bundle_scenes.h"
#include "calib/bundle/rotating_bundle.h"
#include "tests/unit/calib_bundle/crb.h"

namespace ptzcal::calib {
namespace {

// Start every run away from the truth: focal +-3%, principal point +-6 px, rotations ~0.5 deg,
// rays back-projected by the solver.
void Perturb(RotatingBundleProblem* p, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  auto& k = p->groups[0].intrinsics;
  k.fx = k.fy = k.fx * (1.0 + 0.03 * u(rng));
  k.cx += 6.0 * u(rng);
  k.cy += 6.0 * u(rng);
  for (size_t f = 1; f < p->frames.size(); ++f) {
    const Eigen::Vector3d w(u(rng), u(rng), u(rng));
    p->frames[f].ref_from_cam =
        p->frames[f].ref_from_cam * Eigen::AngleAxisd(DegToRad(0.5), w.normalized()).toRotationMatrix();
  }
  p->initial_rays.clear();
}

struct MonteCarlo {
  double rmse = 0.0;
  double rms_reported = 0.0;
  double crb = 0.0;
  int failures = 0;
};

MonteCarlo RunHartleyTenView(double sigma, int runs) {
  const BundleScene scene = MakeHartleyConeScene(10, 30.0, 100, 2024);
  MonteCarlo mc;
  mc.crb = testing::FocalCramerRaoBound(scene, sigma);
  double se = 0.0, sr = 0.0;
  int n = 0;
  RotatingBundleOptions o;
  o.square_pixels = true;
  o.zero_skew = true;
  o.rotation_model = BundleRotationModel::kGeneral;
  for (int r = 0; r < runs; ++r) {
    RotatingBundleProblem p = MakeBundleProblem(scene, sigma, 1000 + r);
    Perturb(&p, 5000 + r);
    const auto res = SolveRotatingBundle(p, o);
    if (!res || !res->stddev[0].fx) {
      ++mc.failures;
      continue;
    }
    se += std::pow(res->intrinsics[0].fx - 1000.0, 2);
    sr += std::pow(*res->stddev[0].fx, 2);
    ++n;
  }
  mc.rmse = std::sqrt(se / n);
  mc.rms_reported = std::sqrt(sr / n);
  return mc;
}

TEST(BundleStatistics, HartleyTenViewRmseNearCramerRaoAndHonestDeviation) {
  for (double sigma : {0.5, 1.0}) {
    const MonteCarlo mc = RunHartleyTenView(sigma, 200);
    EXPECT_EQ(mc.failures, 0);
    EXPECT_LT(mc.rmse, 1.15 * mc.crb) << "sigma " << sigma;
    EXPECT_NEAR(mc.rms_reported / mc.rmse, 1.0, 0.2) << "sigma " << sigma;
    // The bound itself scales with sigma and is a few pixels at 1 px for this geometry.
    EXPECT_GT(mc.crb, 0.0);
    std::printf("sigma %.2f: CRB %.3f px, RMSE %.3f px (%.3f x CRB), RMS reported %.3f px\n", sigma, mc.crb,
                mc.rmse, mc.rmse / mc.crb, mc.rms_reported);
  }
}

// Hartley Section 13, Table 8 set-up at 2 px.
TEST(BundleStatistics, KnownRotationPinsTheFocalLength) {
  const int runs = 100;
  double se_known = 0.0, se_prior = 0.0, se_unknown = 0.0;
  for (int r = 0; r < runs; ++r) {
    const BundleScene scene = MakeHartleyTwoViewScene(100, 77);
    RotatingBundleProblem truth = MakeBundleProblem(scene, 2.0, 300 + r);
    RotatingBundleOptions o;
    o.square_pixels = o.zero_skew = true;
    // Rotation unknown: from a perturbed start.
    RotatingBundleProblem p = truth;
    Perturb(&p, 900 + r);
    const auto unknown = SolveRotatingBundle(p, o);
    // Rotation known: held at the truth, intrinsics from the same perturbed start.
    RotatingBundleProblem q = p;
    for (size_t f = 0; f < q.frames.size(); ++f) q.frames[f].ref_from_cam = truth.frames[f].ref_from_cam;
    RotatingBundleOptions fixed = o;
    fixed.fix_rotations = true;
    const auto known = SolveRotatingBundle(q, fixed);
    // Rotation known through priors of 0.001 deg (the start keeps the perturbed orientation).
    RotatingBundleProblem w = p;
    w.frames[0].pan_deg = 0.0;
    w.frames[0].tilt_deg = 0.0;
    w.frames[1].pan_deg = 19.29;
    w.frames[1].tilt_deg = 0.0;
    RotatingBundleOptions prior = o;
    prior.prior_sigma_deg = 0.001;
    const auto with_prior = SolveRotatingBundle(w, prior);
    ASSERT_TRUE(unknown && known && with_prior);
    se_unknown += std::pow(unknown->intrinsics[0].fx / 1000.0 - 1.0, 2);
    se_known += std::pow(known->intrinsics[0].fx / 1000.0 - 1.0, 2);
    se_prior += std::pow(with_prior->intrinsics[0].fx / 1000.0 - 1.0, 2);
  }
  const double rms_unknown = std::sqrt(se_unknown / runs);
  const double rms_known = std::sqrt(se_known / runs);
  const double rms_prior = std::sqrt(se_prior / runs);
  std::printf("k_u relative RMS error at 2 px: unknown %.4f, fixed %.4f, priors 0.001 deg %.4f\n", rms_unknown,
              rms_known, rms_prior);
  EXPECT_LT(rms_known, 0.005);
  EXPECT_LT(rms_prior, 0.005);
  EXPECT_GT(rms_unknown, 3.0 * rms_known);
  EXPECT_GT(rms_unknown, 3.0 * rms_prior);
}

}  // namespace
}  // namespace ptzcal::calib
