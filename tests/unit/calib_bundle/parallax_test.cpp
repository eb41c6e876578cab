// The rotating bundle with the camera centre off the rotation centre (RotatingBundleOptions::
// parallax): noise-free tracks of a scene at 3-50 m seen from a centre 5 cm off give back the
// offset's direction, every track's offset / distance and the intrinsics to near machine
// precision, from the parallax terms switched on and from the automatic test; without parallax the
// test stays silent and the solve is the rays-at-infinity one, bit for bit; bad input is refused.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "calib/bundle/bundle_costs.h"
#include "calib/bundle/rotating_bundle.h"
#include "calib/core/distortion.h"
#include "calib/core/rotation.h"

namespace ptzcal::calib {
namespace {

using ::testing::Contains;
using ::testing::Not;

struct ParallaxScene {
  RotatingBundleProblem problem;  // noise-free observations, true initial values
  Intrinsics k;
  Eigen::Vector3d offset_m;             // camera axes
  std::vector<double> distance_m;       // per point, from the rotation centre
  std::vector<Eigen::Vector3d> rays;    // per point, unit, reference frame
};

// The camera's own projection, written out here rather than taken from the bundle: centre
// C_k = R_k o, the point X = D d, seen at R_k^T (X - C_k), pinhole and distortion model (6).
bool ProjectPoint(const Intrinsics& k, const Distortion& dist, const Eigen::Matrix3d& r, const Eigen::Vector3d& offset,
                  const Eigen::Vector3d& x_world, Eigen::Vector2d* pixel) {
  const Eigen::Vector3d p = r.transpose() * (x_world - r * offset);
  if (p.z() <= 0.1) return false;
  const double x = p.x() / p.z(), y = p.y() / p.z();
  const double f = 1.0 + dist.coeffs[0] * (x * x + y * y);
  *pixel = {k.fx * x * f + k.cx, k.fy * y * f + k.cy};
  return true;
}

// 800x600 at 1100 px, principal point (409.6, 292.8), k1 -0.15; a pan-tilt grid of +-16 deg;
// points drawn per view at distances log-uniform in [3, 50] m; the centre `offset_m` off.
ParallaxScene MakeScene(const Eigen::Vector3d& offset_m, uint64_t seed, int points_per_view = 60) {
  ParallaxScene s;
  s.k = Intrinsics::SquarePixels(1100.0, 409.6, 292.8);
  s.offset_m = offset_m;
  Distortion dist = Distortion::Identity(DistortionModel::kPoly);
  dist.coeffs[0] = -0.15;
  RotatingBundleProblem& p = s.problem;
  p.image_size = {800, 600};
  p.groups.push_back({s.k, dist});
  std::vector<Eigen::Matrix3d> rs;
  for (double tilt : {0.0, -16.0, 16.0}) {
    for (double pan : {0.0, -16.0, 16.0}) {
      BundleFrame f;
      f.id = std::to_string(p.frames.size());
      f.ref_from_cam = OrientationFromPanTiltRoll(DegToRad(pan), DegToRad(tilt), 0.0);
      rs.push_back(f.ref_from_cam);
      p.frames.push_back(f);
    }
  }
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> ux(40.0, 760.0), uy(40.0, 560.0), ld(std::log(3.0), std::log(50.0));
  for (size_t v = 0; v < rs.size(); ++v) {
    for (int n = 0; n < points_per_view; ++n) {
      // Back-project a pixel of view v (undistorted: the distortion is small enough near the
      // middle for the point to stay in the image) to a point at distance D from the rotation
      // centre, along the ray from the camera centre.
      const Eigen::Vector3d ray_cam((ux(rng) - s.k.cx) / s.k.fx, (uy(rng) - s.k.cy) / s.k.fy, 1.0);
      const double dist_m = std::exp(ld(rng));
      const Eigen::Vector3d c = rs[v] * offset_m;
      const Eigen::Vector3d dir = (rs[v] * ray_cam).normalized();
      // |c + t dir| = D for t > 0.
      const double b = c.dot(dir), cc = c.squaredNorm() - dist_m * dist_m;
      const double t = -b + std::sqrt(b * b - cc);
      const Eigen::Vector3d x = c + t * dir;
      std::vector<BundleObservation> obs;
      const int id = static_cast<int>(s.rays.size());
      for (size_t k = 0; k < rs.size(); ++k) {
        Eigen::Vector2d px;
        if (!ProjectPoint(s.k, dist, rs[k], offset_m, x, &px)) continue;
        if (px.x() < 0 || px.x() > 800 || px.y() < 0 || px.y() > 600) continue;
        obs.push_back({static_cast<int>(k), id, px});
      }
      if (obs.size() < 2) continue;
      s.rays.push_back(x.normalized());
      s.distance_m.push_back(x.norm());
      p.observations.insert(p.observations.end(), obs.begin(), obs.end());
    }
  }
  return s;
}

// Starts off the truth: focal 2% high, principal point 6 px off, no distortion, rotations 0.3 deg
// off (the reference held), rays seeded by the solver.
void Perturb(RotatingBundleProblem* p) {
  p->groups[0].intrinsics.fx *= 1.02;
  p->groups[0].intrinsics.fy *= 1.02;
  p->groups[0].intrinsics.cx += 6.0;
  p->groups[0].intrinsics.cy -= 4.0;
  p->groups[0].distortion = Distortion::Identity(DistortionModel::kPoly);
  for (size_t f = 1; f < p->frames.size(); ++f)
    p->frames[f].ref_from_cam = p->frames[f].ref_from_cam * OrientationFromPanTiltRoll(DegToRad(0.3), DegToRad(-0.2), 0.0);
}

RotatingBundleOptions Options(BundleParallax mode) {
  RotatingBundleOptions o;
  o.square_pixels = true;
  o.zero_skew = true;
  o.distortion_model = DistortionModel::kPoly;
  o.parallax.mode = mode;
  // Exact data: iterate to the last bits.
  o.function_tolerance = 1e-16;
  o.gradient_tolerance = 1e-16;
  o.parameter_tolerance = 1e-15;
  return o;
}

void ExpectExact(const ParallaxScene& s, const RotatingBundleResult& r) {
  ASSERT_TRUE(r.parallax.estimated);
  EXPECT_TRUE(r.converged) << r.termination;
  EXPECT_LT(r.rms_px, 1e-7);
  const Intrinsics& k = r.intrinsics[0];
  EXPECT_NEAR(k.fx / s.k.fx, 1.0, 1e-9);
  EXPECT_NEAR(k.cx, s.k.cx, 1e-6);
  EXPECT_NEAR(k.cy, s.k.cy, 1e-6);
  EXPECT_NEAR(r.distortion[0].coeffs[0], -0.15, 1e-9);
  EXPECT_LT((r.parallax.direction - s.offset_m.normalized()).norm(), 1e-8);
  ASSERT_EQ(r.parallax.parallax.size(), s.distance_m.size());
  double worst = 0.0;
  for (size_t i = 0; i < s.distance_m.size(); ++i) {
    // q = |offset| / D: the distance in metres from the known offset.
    const double d_est = s.offset_m.norm() / r.parallax.parallax[i];
    worst = std::max(worst, std::abs(d_est / s.distance_m[i] - 1.0));
    EXPECT_LT((r.rays[i] - s.rays[i]).norm(), 1e-9) << i;
  }
  EXPECT_LT(worst, 1e-7);
  ASSERT_TRUE(r.parallax.direction_sd_deg.has_value());
  EXPECT_THAT(r.unobservable, Not(Contains("parallax_direction")));
}

TEST(RotatingBundleParallax, NoiseFreeOffsetAndDistancesRecoveredWithTheTermsOn) {
  const Eigen::Vector3d offset(0.01, -0.02, 0.045);
  ParallaxScene s = MakeScene(offset, 5);
  ASSERT_GT(s.rays.size(), 300u);
  Perturb(&s.problem);
  RotatingBundleOptions o = Options(BundleParallax::kOn);
  // A start 30 deg off the true direction, every track at infinity.
  o.parallax.initial_direction = Eigen::AngleAxisd(DegToRad(30.0), Eigen::Vector3d::UnitX()) * offset.normalized();
  auto r = SolveRotatingBundle(s.problem, o);
  ASSERT_TRUE(r.has_value()) << r.error().message;
  ExpectExact(s, *r);
  EXPECT_FALSE(r->parallax.test.run);
}

TEST(RotatingBundleParallax, NoiseFreeParallaxFoundByTheTestAndRecovered) {
  // Lateral and forward offsets both, one mostly forward (a lens in front of the tilt axis).
  for (const Eigen::Vector3d& offset : {Eigen::Vector3d(0.01, -0.02, 0.045), Eigen::Vector3d(0.015, 0.01, 0.07),
                                       Eigen::Vector3d(-0.04, 0.01, 0.0)}) {
    SCOPED_TRACE(::testing::Message() << "offset " << offset.transpose());
    ParallaxScene s = MakeScene(offset, 7);
    Perturb(&s.problem);
    auto r = SolveRotatingBundle(s.problem, Options(BundleParallax::kAuto));
    ASSERT_TRUE(r.has_value()) << r.error().message;
    EXPECT_TRUE(r->parallax.test.run);
    std::printf("parallax %.3f m: test strength %.3f anisotropy %.3f over %d tracks\n", offset.norm(),
                r->parallax.test.strength, r->parallax.test.anisotropy, r->parallax.test.tracks);
    EXPECT_TRUE(r->parallax.test.detected);
    ExpectExact(s, *r);
  }
}

// The rays-at-infinity model on the same data is wrong by more than noise: what the terms fix.
TEST(RotatingBundleParallax, WithoutTheTermsTheSameDataGiveAWrongCamera) {
  ParallaxScene s = MakeScene(Eigen::Vector3d(0.01, -0.02, 0.045), 7);
  Perturb(&s.problem);
  auto r = SolveRotatingBundle(s.problem, Options(BundleParallax::kOff));
  ASSERT_TRUE(r.has_value()) << r.error().message;
  EXPECT_FALSE(r->parallax.estimated);
  EXPECT_GT(r->rms_px, 0.05);
  EXPECT_GT(std::abs(r->intrinsics[0].fx / s.k.fx - 1.0) + std::abs(r->intrinsics[0].cx - s.k.cx) / 1100.0, 1e-4);
}

TEST(RotatingBundleParallax, WithoutParallaxTheTestIsSilentAndTheSolveUnchanged) {
  for (const double sigma : {0.0, 0.5}) {
    SCOPED_TRACE(::testing::Message() << "noise " << sigma);
    ParallaxScene s = MakeScene(Eigen::Vector3d::Zero(), 11);
    std::mt19937_64 rng(3);
    std::normal_distribution<double> noise(0.0, sigma > 0 ? sigma : 1.0);
    if (sigma > 0) {
      for (auto& ob : s.problem.observations) ob.pixel += Eigen::Vector2d(noise(rng), noise(rng));
    }
    Perturb(&s.problem);
    auto off = SolveRotatingBundle(s.problem, Options(BundleParallax::kOff));
    auto automatic = SolveRotatingBundle(s.problem, Options(BundleParallax::kAuto));
    ASSERT_TRUE(off.has_value() && automatic.has_value());
    EXPECT_TRUE(automatic->parallax.test.run);
    EXPECT_FALSE(automatic->parallax.test.detected)
        << "strength " << automatic->parallax.test.strength << " anisotropy " << automatic->parallax.test.anisotropy;
    std::printf("no parallax, noise %.1f px: test strength %.3f anisotropy %.3f over %d tracks\n", sigma,
                automatic->parallax.test.strength, automatic->parallax.test.anisotropy, automatic->parallax.test.tracks);
    EXPECT_FALSE(automatic->parallax.estimated);
    // The same solve, to rounding. Ceres orders blocks by address, so its sums differ in the last
    // bits between the two solves; on exact data that stays at the last bits, but on noisy data
    // the flat minimum lets the final iterate move by up to about 1e-6 px (seen: 7.4e-7 px in cx,
    // depending on heap layout), two millionths of cx's standard deviation. The bound is a
    // hundred-thousandth of that standard deviation: any real change of the solve is far above it.
    ASSERT_FALSE(off->stddev.empty());
    ASSERT_TRUE(automatic->stddev[0].cx && off->stddev[0].cx);
    EXPECT_NEAR(automatic->intrinsics[0].fx, off->intrinsics[0].fx, 1e-9 * off->intrinsics[0].fx);
    EXPECT_NEAR(automatic->intrinsics[0].cx, off->intrinsics[0].cx, sigma == 0.0 ? 1e-7 : 1e-5 * *off->stddev[0].cx);
    EXPECT_NEAR(*automatic->stddev[0].cx, *off->stddev[0].cx, 1e-6 * *off->stddev[0].cx + 1e-12);
    EXPECT_NEAR(automatic->rms_px, off->rms_px, 1e-6 * off->rms_px + 1e-12);
    if (sigma == 0.0) {
      EXPECT_NEAR(off->intrinsics[0].fx, s.k.fx, 1e-6);
    }
  }
}

// The parallax terms switched on without parallax in the data: the direction is undetermined
// and said so, and the solve still ends at the truth.
TEST(RotatingBundleParallax, TermsOnWithoutParallaxLeaveTheDirectionUndetermined) {
  ParallaxScene s = MakeScene(Eigen::Vector3d::Zero(), 13);
  Perturb(&s.problem);
  auto r = SolveRotatingBundle(s.problem, Options(BundleParallax::kOn));
  ASSERT_TRUE(r.has_value()) << r.error().message;
  EXPECT_TRUE(r->parallax.estimated);
  EXPECT_NEAR(r->intrinsics[0].fx, s.k.fx, 1e-6);
  EXPECT_LT(r->parallax.max_parallax, 1e-9);
  EXPECT_FALSE(r->parallax.direction_sd_deg.has_value());
  EXPECT_THAT(r->unobservable, Contains("parallax_direction"));
}

TEST(RotatingBundleParallax, BadInputIsRefused) {
  ParallaxScene s = MakeScene(Eigen::Vector3d(0.0, 0.0, 0.05), 17, 10);
  {
    RotatingBundleProblem p = s.problem;
    p.initial_parallax.assign(s.rays.size(), 0.01);
    p.initial_parallax[3] = -0.1;
    auto r = SolveRotatingBundle(p, Options(BundleParallax::kOn));
    ASSERT_FALSE(r.has_value());
    EXPECT_EQ(r.error().code, Errc::kInvalidArgument);
  }
  {
    RotatingBundleProblem p = s.problem;
    p.initial_parallax.assign(2, 0.0);  // fewer than the points
    auto r = SolveRotatingBundle(p, Options(BundleParallax::kOn));
    ASSERT_FALSE(r.has_value());
    EXPECT_EQ(r.error().code, Errc::kInvalidArgument);
  }
  {
    RotatingBundleOptions o = Options(BundleParallax::kOn);
    o.parallax.initial_direction = Eigen::Vector3d::Zero();
    auto r = SolveRotatingBundle(s.problem, o);
    ASSERT_FALSE(r.has_value());
    EXPECT_EQ(r.error().code, Errc::kInvalidArgument);
  }
}

// The parallax residual's derivatives against central differences, all three rotation models.
TEST(RotatingBundleParallax, DerivativesMatchNumericDifferences) {
  bundle_internal::IntrinsicsLayout layout;
  layout.square_pixels = true;
  const Eigen::Vector2d observed(400.0, 300.0);
  std::array<double, 5> k{1100.0, 1100.0, 0.0, 409.6, 292.8};
  std::array<double, 3> dist{-0.15, 0.02, 0.0};
  Eigen::Quaterniond q(Eigen::AngleAxisd(0.2, Eigen::Vector3d(0.3, 1.0, 0.1).normalized()));
  std::array<double, 4> quat{q.x(), q.y(), q.z(), q.w()};
  std::array<double, 2> angles{0.2, -0.1};
  std::array<double, 6> head{1.0, 1.0, 0.001, 0.002, 0.0, 0.0};
  const Eigen::Vector3d d = (q.toRotationMatrix() * Eigen::Vector3d(0.1, -0.05, 1.0)).normalized();
  std::array<double, 4> track{d.x(), d.y(), d.z(), 0.01};
  std::array<double, 3> u{0.2, -0.4, 0.89};
  for (const auto kind : {bundle_internal::ParallaxRotationKind::kGeneral, bundle_internal::ParallaxRotationKind::kPanTilt,
                          bundle_internal::ParallaxRotationKind::kHead}) {
    std::unique_ptr<ceres::CostFunction> cost(
        bundle_internal::CreateParallaxCost(kind, false, layout, DistortionModel::kPoly, 1.0, observed));
    std::vector<double*> blocks{k.data(), dist.data()};
    if (kind == bundle_internal::ParallaxRotationKind::kGeneral) blocks.push_back(quat.data());
    if (kind != bundle_internal::ParallaxRotationKind::kGeneral) blocks.push_back(angles.data());
    if (kind == bundle_internal::ParallaxRotationKind::kHead) blocks.push_back(head.data());
    blocks.push_back(track.data());
    blocks.push_back(u.data());
    const auto& sizes = cost->parameter_block_sizes();
    ASSERT_EQ(sizes.size(), blocks.size());
    std::vector<std::vector<double>> jac(blocks.size());
    std::vector<double*> jp;
    for (size_t b = 0; b < blocks.size(); ++b) {
      jac[b].resize(2 * sizes[b]);
      jp.push_back(jac[b].data());
    }
    double r0[2];
    ASSERT_TRUE(cost->Evaluate(blocks.data(), r0, jp.data()));
    for (size_t b = 0; b < blocks.size(); ++b) {
      for (int i = 0; i < sizes[b]; ++i) {
        const double h = 1e-6 * std::max(1.0, std::abs(blocks[b][i]));
        const double keep = blocks[b][i];
        double rp[2], rm[2];
        blocks[b][i] = keep + h;
        ASSERT_TRUE(cost->Evaluate(blocks.data(), rp, nullptr));
        blocks[b][i] = keep - h;
        ASSERT_TRUE(cost->Evaluate(blocks.data(), rm, nullptr));
        blocks[b][i] = keep;
        for (int row = 0; row < 2; ++row) {
          const double numeric = (rp[row] - rm[row]) / (2 * h);
          EXPECT_NEAR(jac[b][row * sizes[b] + i], numeric, 1e-5 * std::max(1.0, std::abs(numeric)))
              << "block " << b << " element " << i << " row " << row;
        }
      }
    }
  }
}

}  // namespace
}  // namespace ptzcal::calib
