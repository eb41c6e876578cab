// The generalised-least-squares form of Hartley's Section 6 (CalibrateRotatingWeighted) and the
// first-order homography covariance that weights it (HomographyCovariance).
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "calib/geometry/chaining.h"
#include "calib/geometry/hartley_experiment.h"
#include "calib/geometry/hartley_rotating.h"
#include "calib/geometry/homography.h"
#include "tests/support/eigen_matchers.h"
#include "tests/unit/calib_geometry/test_util.h"

namespace ptzcal::calib {
namespace {

using ptzcal::testing::EigenNear;
using test::MaxRelError;
using test::RandomRotation;
using test::RotationHomography;
using test::Uniform;
using Matrix9d = Eigen::Matrix<double, 9, 9>;
using Vector9d = Eigen::Matrix<double, 9, 1>;

const ImageSize kSize{640, 480};

// Exact pairs of a homography: n pixels uniform in the image, mapped.
std::vector<Eigen::Vector4d> ExactPairs(const Eigen::Matrix3d& h, int n, std::mt19937_64& rng) {
  std::vector<Eigen::Vector4d> pairs;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d x(Uniform(rng, 0, kSize.width), Uniform(rng, 0, kSize.height));
    const Eigen::Vector2d y = (h * x.homogeneous()).hnormalized();
    pairs.emplace_back(x.x(), x.y(), y.x(), y.y());
  }
  return pairs;
}

TEST(HomographyCovariance, MatchesMonteCarloOfTheDlt) {
  std::mt19937_64 rng(5);
  const Intrinsics k{800.0, 800.0, 0.0, 320.0, 240.0};
  const Eigen::Matrix3d h =
      RotationHomography(k, OrientationFromPanTiltRollDeg({8.0, -3.0, 2.0}));
  const auto clean = ExactPairs(h, 60, rng);
  const double sigma = 0.7;
  auto predicted = HomographyCovariance(h, clean, sigma);
  ASSERT_TRUE(predicted.has_value()) << predicted.error().ToString();

  // Sample covariance of the det-normalised DLT over noise draws on both images.
  std::normal_distribution<double> g(0.0, sigma);
  const int draws = 4000;
  std::vector<Vector9d> samples;
  Vector9d mean = Vector9d::Zero();
  for (int d = 0; d < draws; ++d) {
    auto noisy = clean;
    for (auto& p : noisy)
      for (int c = 0; c < 4; ++c) p(c) += g(rng);
    auto est = HomographyFromPoints(noisy);
    ASSERT_TRUE(est.has_value());
    samples.push_back(Eigen::Map<const Vector9d>(est->data()));
    mean += samples.back();
  }
  mean /= draws;
  Matrix9d empirical = Matrix9d::Zero();
  for (const auto& s : samples) empirical += (s - mean) * (s - mean).transpose();
  empirical /= draws - 1;
  // Compare the variance along every eigen-direction of the prediction that carries variance
  // (8 of them; the 9th, the scale, is fixed by det = 1): a sample variance of 4000 draws is
  // within +-10% of the truth at more than 4 sigma.
  const Eigen::SelfAdjointEigenSolver<Matrix9d> es(*predicted);
  for (int i = 1; i < 9; ++i) {
    const Vector9d u = es.eigenvectors().col(i);
    const double ratio = u.dot(empirical * u) / es.eigenvalues()(i);
    EXPECT_NEAR(ratio, 1.0, 0.1) << "direction " << i;
  }
  EXPECT_LT(es.eigenvalues()(0), 1e-9 * es.eigenvalues()(8));
}

TEST(HomographyCovariance, EstimatesTheNoiseLevelAndIsZeroOnExactData) {
  std::mt19937_64 rng(6);
  const Intrinsics k{1000.0, 1000.0, 0.0, 320.0, 240.0};
  const Eigen::Matrix3d h = RotationHomography(k, OrientationFromPanTiltRollDeg({5.0, 4.0, 0.0}));
  auto clean = ExactPairs(h, 400, rng);
  auto zero = HomographyCovariance(h, clean);
  ASSERT_TRUE(zero.has_value());
  EXPECT_LT(zero->norm(), 1e-20);

  // The residual variance of one fit has a relative sd of sqrt(2 / 792) = 0.05 with 400 pairs:
  // the mean ratio over 20 noise draws is within 0.05 of 1 at 4 sigma.
  std::normal_distribution<double> g(0.0, 1.5);
  double ratio_sum = 0.0;
  for (int draw = 0; draw < 20; ++draw) {
    auto noisy = clean;
    for (auto& p : noisy)
      for (int c = 0; c < 4; ++c) p(c) += g(rng);
    auto fit = HomographyFromPoints(noisy);
    ASSERT_TRUE(fit.has_value());
    auto estimated = HomographyCovariance(*fit, noisy);
    auto known = HomographyCovariance(*fit, noisy, 1.5);
    ASSERT_TRUE(estimated && known);
    ratio_sum += estimated->trace() / known->trace();
  }
  EXPECT_NEAR(ratio_sum / 20.0, 1.0, 0.05);
}

TEST(HomographyCovariance, BadInput) {
  const Eigen::Matrix3d h = Eigen::Matrix3d::Identity();
  std::vector<Eigen::Vector4d> four{{0, 0, 0, 0}, {1, 0, 1, 0}, {0, 1, 0, 1}, {1, 1, 1, 1}};
  EXPECT_EQ(HomographyCovariance(h, four).error().code, Errc::kTooFewPoints);  // sigma estimated
  EXPECT_TRUE(HomographyCovariance(h, four, 1.0).has_value());
  EXPECT_EQ(HomographyCovariance(h, std::span(four).first(3), 1.0).error().code, Errc::kTooFewPoints);
  EXPECT_EQ(HomographyCovariance(h, four, -1.0).error().code, Errc::kInvalidArgument);
  EXPECT_EQ(HomographyCovariance(Eigen::Matrix3d::Zero(), four, 1.0).error().code,
            Errc::kDegenerateInput);
  auto bad = four;
  bad[2](1) = std::nan("");
  EXPECT_EQ(HomographyCovariance(h, bad, 1.0).error().code, Errc::kNonFinite);
  // Collinear points leave the homography undetermined.
  std::vector<Eigen::Vector4d> line{{0, 0, 0, 0}, {1, 1, 1, 1}, {2, 2, 2, 2}, {3, 3, 3, 3}, {4, 4, 4, 4}};
  EXPECT_EQ(HomographyCovariance(h, line, 1.0).error().code, Errc::kDegenerateInput);
}

// Exact homographies between every pair of 3-5 views, each with the (non-zero) covariance of 1 px
// noise, so that the weighted rounds run: the weights change nothing on exact data.
TEST(CalibrateRotatingWeighted, NoiseFreeRandomConfigurations) {
  std::mt19937_64 rng(202);
  for (int trial = 0; trial < 200; ++trial) {
    const double f = Uniform(rng, 300.0, 3000.0);
    const Intrinsics k{f, f * Uniform(rng, 0.85, 1.15), Uniform(rng, -5.0, 5.0),
                       320.0 + Uniform(rng, -50, 50), 240.0 + Uniform(rng, -50, 50)};
    const int n = 3 + trial % 3;
    std::vector<Eigen::Matrix3d> orient{Eigen::Matrix3d::Identity()};
    for (int j = 1; j < n; ++j) orient.push_back(RandomRotation(rng));
    std::vector<PairwiseHomography> edges;
    edges.reserve(n * (n - 1) / 2);
    for (int a = 0; a < n; ++a)
      for (int b = a + 1; b < n; ++b) {
        // x_b ~ K R_b^T R_a K^-1 x_a; either direction of an edge is allowed.
        Eigen::Matrix3d h = k.K() * orient[b].transpose() * orient[a] * k.K().inverse();
        PairwiseHomography e{a, b, h, 50, std::nullopt};
        if ((trial + a + b) % 2 == 1) e = {b, a, h.inverse(), 50, std::nullopt};
        const auto pairs = ExactPairs(e.to_from_from, 50, rng);
        auto cov = HomographyCovariance(e.to_from_from, pairs, 1.0);
        ASSERT_TRUE(cov.has_value());
        e.covariance = *cov;
        e.to_from_from *= Uniform(rng, 0.3, 3.0);  // any scale
        edges.push_back(e);
      }
    auto r = CalibrateRotatingWeighted(n, edges, {kSize});
    ASSERT_TRUE(r.has_value()) << "trial " << trial << ": " << r.error().ToString();
    EXPECT_LT(MaxRelError(r->intrinsics, k), 1e-9) << "trial " << trial;
    EXPECT_EQ(r->num_equation_sets, n * (n - 1) / 2);
    ASSERT_EQ(r->ref_from_cam.size(), static_cast<size_t>(n));
    for (int j = 0; j < n; ++j) EXPECT_THAT(r->ref_from_cam[j], EigenNear(orient[j], 1e-9));
    // The covariances say "1 px of noise", so the reported sigma is what 1 px would give; it is
    // first order in the noise: covariances 4 times larger give the same K and twice the sigma.
    EXPECT_GT(r->focal_rel_sigma, 0.0);
    for (auto& e : edges) *e.covariance *= 4.0;
    auto r4 = CalibrateRotatingWeighted(n, edges, {kSize});
    ASSERT_TRUE(r4.has_value());
    EXPECT_LT(MaxRelError(r4->intrinsics, k), 1e-9);
    if (r->unobservable.empty()) {
      EXPECT_NEAR(r4->focal_rel_sigma / r->focal_rel_sigma, 2.0, 1e-6) << "trial " << trial;
    }
  }
}

TEST(CalibrateRotatingWeighted, UnweightedWhenNoCovarianceIsGiven) {
  std::mt19937_64 rng(3);
  const Intrinsics k{900.0, 880.0, 2.0, 300.0, 250.0};
  std::vector<Eigen::Matrix3d> orient{Eigen::Matrix3d::Identity(), RandomRotation(rng),
                                      RandomRotation(rng)};
  std::vector<PairwiseHomography> edges;
  for (int b = 1; b < 3; ++b)
    edges.push_back({0, b, k.K() * orient[b].transpose() * k.K().inverse(), 20, std::nullopt});
  auto r = CalibrateRotatingWeighted(3, edges, {kSize});
  ASSERT_TRUE(r.has_value()) << r.error().ToString();
  EXPECT_LT(MaxRelError(r->intrinsics, k), 1e-9);
}

TEST(CalibrateRotatingWeighted, BadInputAndDegenerateMotion) {
  const Intrinsics k{900.0, 900.0, 0.0, 320.0, 240.0};
  const Eigen::Matrix3d h1 = RotationHomography(k, OrientationFromPanTiltRollDeg({5.0, 1.0, 0.0}));
  const Eigen::Matrix3d h2 = RotationHomography(k, OrientationFromPanTiltRollDeg({-2.0, 6.0, 0.0}));
  const std::vector<PairwiseHomography> good{{0, 1, h1, 20, std::nullopt}, {0, 2, h2, 20, std::nullopt}};
  EXPECT_TRUE(CalibrateRotatingWeighted(3, good, {kSize}).has_value());
  EXPECT_EQ(CalibrateRotatingWeighted(2, std::span(good).first(1), {kSize}).error().code,
            Errc::kTooFewPoints);
  EXPECT_EQ(CalibrateRotatingWeighted(3, good, {{0, 0}}).error().code, Errc::kInvalidArgument);
  auto out_of_range = good;
  out_of_range[1].to = 3;
  EXPECT_EQ(CalibrateRotatingWeighted(3, out_of_range, {kSize}).error().code, Errc::kInvalidArgument);
  auto self = good;
  self[1].from = 2;
  EXPECT_EQ(CalibrateRotatingWeighted(3, self, {kSize}).error().code, Errc::kInvalidArgument);
  auto mixed = good;
  mixed[0].covariance = Matrix9d::Identity() * 1e-8;
  EXPECT_EQ(CalibrateRotatingWeighted(3, mixed, {kSize}).error().code, Errc::kInvalidArgument);
  auto nan_cov = mixed;
  nan_cov[1].covariance = Matrix9d::Constant(std::nan(""));
  EXPECT_EQ(CalibrateRotatingWeighted(3, nan_cov, {kSize}).error().code, Errc::kNonFinite);
  // Views 2 and 3 only see each other: view 3 is not connected to the reference.
  const std::vector<PairwiseHomography> split{{0, 1, h1, 20, std::nullopt},
                                              {0, 2, h2, 20, std::nullopt},
                                              {3, 4, h1, 20, std::nullopt}};
  EXPECT_EQ(CalibrateRotatingWeighted(5, split, {kSize}).error().code, Errc::kTooFewPoints);
  const std::vector<PairwiseHomography> identical{{0, 1, Eigen::Matrix3d::Identity(), 20, std::nullopt},
                                                  {0, 2, 2.0 * Eigen::Matrix3d::Identity(), 20, std::nullopt}};
  EXPECT_EQ(CalibrateRotatingWeighted(3, identical, {kSize}).error().code, Errc::kDegenerateMotion);
  // All rotations about one axis: Section 11's one-parameter family.
  const std::vector<PairwiseHomography> one_axis{
      {0, 1, RotationHomography(k, OrientationFromPanTiltRollDeg({5.0, 0.0, 0.0})), 20, std::nullopt},
      {0, 2, RotationHomography(k, OrientationFromPanTiltRollDeg({9.0, 0.0, 0.0})), 20, std::nullopt}};
  EXPECT_EQ(CalibrateRotatingWeighted(3, one_axis, {kSize}).error().code, Errc::kDegenerateMotion);
}

// Hartley Table 3 protocol (Section 10.1): 3 views with principal rays within 10 deg of +z and
// arbitrary roll, 100 points on the sphere each seen by two views or more, 700 x 460,
// k_u = k_v = 1000, noise 1.0 px on each coordinate, 100 runs (seeds 1-100). Paper, Choleski rows:
// mean k_u 997.6, sigma 24.5. The weighted method over the three pairwise homographies; the
// statistics are over the runs reported ok with the focal length observable.
TEST(CalibrateRotatingWeighted, HartleyTable3) {
  const auto st = hartley_experiment::RunTable3(1.0, 1, 100, hartley_experiment::LinearMethod::kWeighted);
  std::printf("Table 3 (weighted), noise 1.0: mean k_u %.1f std %.1f (paper 997.6, 24.5) over %d "
              "runs; %d flagged, %d failed; k_v %.1f std %.1f, p_u std %.1f, p_v std %.1f\n",
              st.mean[0], st.sigma[0], st.ok, st.flagged, st.failed, st.mean[1], st.sigma[1],
              st.sigma[2], st.sigma[3]);
  EXPECT_EQ(st.ok + st.flagged + st.failed, 100);
  EXPECT_LE(st.flagged + st.failed, 3);
  EXPECT_NEAR(st.mean[0], 1000.0, 15.0);
  EXPECT_NEAR(st.mean[1], 1000.0, 15.0);
  EXPECT_LT(st.sigma[0], 30.0);
  EXPECT_LT(st.sigma[1], 30.0);
  EXPECT_EQ(st.ku_far, 0);
}

// The reported deviation is first order in well-weighted equations, so it should describe the
// actual error: over 300 Table 3 configurations the median of |k_u - 1000| / (1000 sigma) is that
// of a unit normal, 0.674, within sampling error and the small curvature of the Cholesky map
// (+-0.12 is over 2.5 sigma of the median of 300 draws).
TEST(CalibrateRotatingWeighted, ReportedFocalSigmaDescribesTheError) {
  std::vector<double> z;
  for (int seed = 1; seed <= 300; ++seed) {
    auto r = hartley_experiment::RunRotatingWeighted(hartley_experiment::MakeMultiView({}, seed), 1.0);
    if (!r || !r->unobservable.empty()) continue;
    z.push_back(std::abs(r->intrinsics.fx - 1000.0) / (1000.0 * r->focal_rel_sigma));
  }
  ASSERT_GE(z.size(), 295u);
  std::nth_element(z.begin(), z.begin() + z.size() / 2, z.end());
  EXPECT_NEAR(z[z.size() / 2], 0.674, 0.12);
}

// Section 12: principal rays within 0.2 deg of +z with arbitrary roll leave the focal length
// undetermined at 1 px; with calibrated weights every run that returns says so.
TEST(CalibrateRotatingWeighted, NearExceptionalMotionIsFlagged) {
  int total = 0;
  for (int run = 0; run < 20; ++run) {
    auto r = hartley_experiment::RunRotatingWeighted(
        hartley_experiment::MakeMultiView({.cone_deg = 0.2}, 1 + run), 1.0);
    if (!r) continue;  // not positive definite: also no focal length
    ++total;
    EXPECT_NE(std::find(r->unobservable.begin(), r->unobservable.end(), "focal"), r->unobservable.end())
        << "run " << run << ": k_u " << r->intrinsics.fx << " sigma " << r->focal_rel_sigma;
  }
  EXPECT_GE(total, 10);
}

}  // namespace
}  // namespace ptzcal::calib
