#include "calib/geometry/homography.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "calib/synthetic/synthetic_scene.h"
#include "tests/support/eigen_matchers.h"
#include "tests/unit/calib_geometry/test_util.h"

namespace ptzcal::calib {
namespace {

using ptzcal::testing::EigenNear;
using test::RandomRotation;
using test::RotationHomography;
using test::Uniform;

Eigen::Matrix3d DetOne(const Eigen::Matrix3d& h) { return h / std::cbrt(h.determinant()); }

Intrinsics RandomIntrinsics(std::mt19937_64& rng) {
  const double f = Uniform(rng, 300.0, 3000.0);
  return {f, f * Uniform(rng, 0.9, 1.1), Uniform(rng, -5.0, 5.0), Uniform(rng, 270.0, 370.0),
          Uniform(rng, 190.0, 290.0)};
}

std::vector<Eigen::Vector4d> MapPoints(const Eigen::Matrix3d& h, int n, std::mt19937_64& rng) {
  std::vector<Eigen::Vector4d> pairs;
  while (static_cast<int>(pairs.size()) < n) {
    const Eigen::Vector2d p(Uniform(rng, 0.0, 640.0), Uniform(rng, 0.0, 480.0));
    const Eigen::Vector3d q = h * p.homogeneous();
    pairs.emplace_back(p.x(), p.y(), q.x() / q.z(), q.y() / q.z());
  }
  return pairs;
}

// The line through two points.
Eigen::Vector3d Line(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.homogeneous().cross(b.homogeneous());
}

TEST(HomographyFromPoints, NominalRecoversRotationHomographiesBothDirections) {
  std::mt19937_64 rng(11);
  for (int trial = 0; trial < 300; ++trial) {
    const Intrinsics k = RandomIntrinsics(rng);
    const Eigen::Matrix3d h_true = DetOne(RotationHomography(k, RandomRotation(rng)));
    const auto pairs = MapPoints(h_true, 4 + trial % 60, rng);
    auto h = HomographyFromPoints(pairs);
    ASSERT_TRUE(h.has_value()) << h.error().ToString();
    EXPECT_NEAR(h->determinant(), 1.0, 1e-12);
    EXPECT_THAT(*h, EigenNear(h_true, 1e-9 * h_true.norm())) << "trial " << trial;

    std::vector<Eigen::Vector4d> swapped;
    for (const auto& p : pairs) swapped.emplace_back(p(2), p(3), p(0), p(1));
    auto h_inv = HomographyFromPoints(swapped);
    ASSERT_TRUE(h_inv.has_value());
    const Eigen::Matrix3d inv_true = h_true.inverse();
    EXPECT_THAT(*h_inv, EigenNear(inv_true, 1e-9 * inv_true.norm())) << "trial " << trial;
  }
}

TEST(HomographyFromPoints, DeterminantNormalisationKeepsSignConvention) {
  // A homography with negative determinant (a reflection): its det-1 form is h / cbrt(det), so
  // flipping the input's sign must give the same result, and det is exactly +1.
  Eigen::Matrix3d h;
  h << -1.2, 0.1, 30.0, 0.05, 0.9, -12.0, 1e-4, -2e-4, 1.0;
  ASSERT_LT(h.determinant(), 0.0);
  std::mt19937_64 rng(5);
  const auto pairs = MapPoints(h, 20, rng);
  auto est = HomographyFromPoints(pairs);
  ASSERT_TRUE(est.has_value());
  EXPECT_NEAR(est->determinant(), 1.0, 1e-12);
  const Eigen::Matrix3d want = h / std::cbrt(h.determinant());
  EXPECT_THAT(*est, EigenNear(want, 1e-10 * want.norm()));
  auto a = NormalizeDeterminant(h);
  auto b = NormalizeDeterminant(-h);
  ASSERT_TRUE(a && b);
  EXPECT_THAT(*a, EigenNear(*b, 1e-15 * a->norm()));
}

TEST(HomographyFromPoints, NumericalStabilityFarFromOriginAndLargeScale) {
  // Pixel coordinates around 1e5 and a map with large translation: normalisation keeps the DLT
  // exact to near machine precision relative to the coordinates.
  std::mt19937_64 rng(3);
  for (int trial = 0; trial < 50; ++trial) {
    Eigen::Matrix3d h;
    h << Uniform(rng, 0.5, 2.0), Uniform(rng, -0.2, 0.2), Uniform(rng, -1e5, 1e5),
        Uniform(rng, -0.2, 0.2), Uniform(rng, 0.5, 2.0), Uniform(rng, -1e5, 1e5),
        Uniform(rng, -1e-7, 1e-7), Uniform(rng, -1e-7, 1e-7), 1.0;
    std::vector<Eigen::Vector4d> pairs;
    for (int i = 0; i < 30; ++i) {
      const Eigen::Vector2d p(1e5 + Uniform(rng, 0.0, 4000.0), 1e5 + Uniform(rng, 0.0, 3000.0));
      const Eigen::Vector3d q = h * p.homogeneous();
      pairs.emplace_back(p.x(), p.y(), q.x() / q.z(), q.y() / q.z());
    }
    auto est = HomographyFromPoints(pairs);
    ASSERT_TRUE(est.has_value()) << est.error().ToString();
    for (const auto& p : pairs) EXPECT_LT(std::sqrt(TransferErrorSq(*est, p)), 1e-9 * 2e5);
  }
}

TEST(HomographyFromPoints, NoiseStability) {
  // 100 points with sigma = 0.5 px in both images, 200 trials: the estimated map must predict
  // the true match with an RMS error well below the noise (about sigma * sqrt(2 * 8 / 100) for
  // an efficient estimator), and the one-way transfer residual must be about 2 sigma (noise of
  // both images, magnified little by near-identity maps).
  std::mt19937_64 rng(17);
  std::normal_distribution<double> g(0.0, 1.0);
  const double sigma = 0.5;
  double pred_sq = 0.0, resid_sq = 0.0;
  int count = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const Intrinsics k{1000.0, 1000.0, 0.0, 320.0, 240.0};
    const Eigen::Matrix3d h_true = RotationHomography(k, RandomRotation(rng, 1.0, 5.0));
    const auto clean = MapPoints(h_true, 100, rng);
    std::vector<Eigen::Vector4d> noisy;
    for (const auto& p : clean)
      noisy.push_back(p + sigma * Eigen::Vector4d(g(rng), g(rng), g(rng), g(rng)));
    auto h = HomographyFromPoints(noisy);
    ASSERT_TRUE(h.has_value());
    for (size_t i = 0; i < clean.size(); ++i) {
      pred_sq += TransferErrorSq(*h, clean[i]);
      resid_sq += TransferErrorSq(*h, noisy[i]);
      ++count;
    }
  }
  const double pred_rms = std::sqrt(pred_sq / count);
  const double resid_rms = std::sqrt(resid_sq / count);
  EXPECT_LT(pred_rms, 0.6 * sigma);
  EXPECT_GT(resid_rms, 1.6 * sigma);
  EXPECT_LT(resid_rms, 2.2 * sigma);
}

TEST(HomographyFromPoints, ThroughSyntheticScene) {
  const Intrinsics k{900.0, 880.0, 2.0, 330.0, 235.0};
  std::vector<SyntheticView> views{{"a", k, Eigen::Matrix3d::Identity(), {}},
                                   {"b", k, OrientationFromPanTiltRollDeg({12.0, -7.0, 3.0}), {}}};
  const SyntheticScene scene = MakeRotatingScene(views, {});
  const auto pairs = scene.Correspondences(0, 1);
  ASSERT_GE(pairs.size(), 50u);
  auto h = HomographyFromPoints(pairs);
  ASSERT_TRUE(h.has_value());
  const Eigen::Matrix3d want = DetOne(RotationHomography(k, views[1].ref_from_cam));
  EXPECT_THAT(*h, EigenNear(want, 1e-9 * want.norm()));
}

TEST(HomographyFromPoints, DegenerateTooFewPoints) {
  const std::vector<Eigen::Vector4d> three{{0, 0, 1, 1}, {10, 0, 11, 1}, {0, 10, 1, 11}};
  auto h = HomographyFromPoints(three);
  ASSERT_FALSE(h.has_value());
  EXPECT_EQ(h.error().code, Errc::kTooFewPoints);
  EXPECT_FALSE(HomographyFromPoints({}).has_value());
}

TEST(HomographyFromPoints, DegenerateNonFinite) {
  std::vector<Eigen::Vector4d> pts{{0, 0, 1, 1}, {10, 0, 11, 1}, {0, 10, 1, 11}, {10, 10, 11, 11}};
  pts[2](3) = std::numeric_limits<double>::quiet_NaN();
  auto h = HomographyFromPoints(pts);
  ASSERT_FALSE(h.has_value());
  EXPECT_EQ(h.error().code, Errc::kNonFinite);
  pts[2](3) = std::numeric_limits<double>::infinity();
  EXPECT_EQ(HomographyFromPoints(pts).error().code, Errc::kNonFinite);
}

TEST(HomographyFromPoints, DegenerateCollinearAndCoincident) {
  // All collinear in image 0.
  std::vector<Eigen::Vector4d> line;
  for (int i = 0; i < 10; ++i) line.emplace_back(10.0 * i, 5.0 * i + 3.0, 7.0 * i, i * i);
  EXPECT_EQ(HomographyFromPoints(line).error().code, Errc::kDegenerateInput);
  // All collinear in image 1 only.
  std::vector<Eigen::Vector4d> line1;
  for (int i = 0; i < 10; ++i) line1.emplace_back(10.0 * i, i * i, 7.0 * i, 2.0 * i);
  EXPECT_EQ(HomographyFromPoints(line1).error().code, Errc::kDegenerateInput);
  // A minimal set with three collinear points.
  const std::vector<Eigen::Vector4d> three_collinear{
      {0, 0, 0, 0}, {10, 10, 12, 9}, {20, 20, 25, 19}, {0, 30, 1, 33}};
  EXPECT_EQ(HomographyFromPoints(three_collinear).error().code, Errc::kDegenerateInput);
  // A minimal set with two coincident points.
  const std::vector<Eigen::Vector4d> coincident{
      {0, 0, 0, 0}, {0, 0, 0, 0}, {20, 5, 25, 6}, {3, 30, 1, 33}};
  EXPECT_EQ(HomographyFromPoints(coincident).error().code, Errc::kDegenerateInput);
  // All points the same.
  const std::vector<Eigen::Vector4d> same(6, Eigen::Vector4d(5, 5, 6, 6));
  EXPECT_EQ(HomographyFromPoints(same).error().code, Errc::kDegenerateInput);
  // Many points on one line plus a single point off it: the DLT system is rank-deficient.
  std::vector<Eigen::Vector4d> rank_deficient;
  for (int i = 0; i < 8; ++i) rank_deficient.emplace_back(10.0 * i, 0.0, 11.0 * i, 1.0);
  rank_deficient.emplace_back(5.0, 40.0, 6.0, 44.0);
  rank_deficient.emplace_back(5.0, 40.0, 6.0, 44.0);
  EXPECT_EQ(HomographyFromPoints(rank_deficient).error().code, Errc::kDegenerateInput);
}

TEST(HomographyFromPoints, DuplicatesAmongManyPointsAreFine) {
  const Eigen::Matrix3d h_true = DetOne(RotationHomography({800, 800, 0, 320, 240},
                                                           OrientationFromPanTiltRollDeg({5, 3, 0})));
  std::mt19937_64 rng(2);
  auto pairs = MapPoints(h_true, 6, rng);
  pairs.push_back(pairs[0]);
  pairs.push_back(pairs[1]);
  auto h = HomographyFromPoints(pairs);
  ASSERT_TRUE(h.has_value());
  EXPECT_THAT(*h, EigenNear(h_true, 1e-9 * h_true.norm()));
}

TEST(HomographyFromLines, NominalBothDirections) {
  std::mt19937_64 rng(23);
  for (int trial = 0; trial < 300; ++trial) {
    const Intrinsics k = RandomIntrinsics(rng);
    const Eigen::Matrix3d h_true = DetOne(RotationHomography(k, RandomRotation(rng)));
    const Eigen::Matrix3d h_it = h_true.inverse().transpose();
    std::vector<LinePair> lines;
    const int n = 4 + trial % 30;
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector2d a(Uniform(rng, 0, 640), Uniform(rng, 0, 480));
      const Eigen::Vector2d b(Uniform(rng, 0, 640), Uniform(rng, 0, 480));
      const Eigen::Vector3d l0 = Line(a, b);
      lines.push_back({l0, Uniform(rng, 0.1, 10.0) * (h_it * l0)});
    }
    auto h = HomographyFromLines(lines);
    ASSERT_TRUE(h.has_value()) << h.error().ToString();
    EXPECT_THAT(*h, EigenNear(h_true, 1e-9 * h_true.norm())) << "trial " << trial;
    std::vector<LinePair> swapped;
    for (const auto& l : lines) swapped.push_back({l.l1, l.l0});
    auto h_inv = HomographyFromLines(swapped);
    ASSERT_TRUE(h_inv.has_value());
    const Eigen::Matrix3d inv_true = h_true.inverse();
    EXPECT_THAT(*h_inv, EigenNear(inv_true, 1e-9 * inv_true.norm())) << "trial " << trial;
  }
}

TEST(HomographyFromLines, Degenerate) {
  const Eigen::Vector3d a = Line({0, 0}, {100, 10});
  const Eigen::Vector3d b = Line({0, 50}, {100, 40});
  const Eigen::Vector3d c = Line({20, 0}, {30, 100});
  const Eigen::Vector3d d = Line({80, 0}, {60, 100});
  EXPECT_EQ(HomographyFromLines(std::vector<LinePair>{{a, a}, {b, b}, {c, c}}).error().code,
            Errc::kTooFewPoints);
  // Four lines, three through one point (50, 50).
  const Eigen::Vector3d p1 = Line({50, 50}, {0, 0}), p2 = Line({50, 50}, {100, 0}),
                        p3 = Line({50, 50}, {0, 70});
  EXPECT_EQ(HomographyFromLines(std::vector<LinePair>{{p1, p1}, {p2, p2}, {p3, p3}, {a, a}})
                .error()
                .code,
            Errc::kDegenerateInput);
  // All concurrent.
  const Eigen::Vector3d p4 = Line({50, 50}, {13, 99});
  EXPECT_EQ(HomographyFromLines(std::vector<LinePair>{{p1, p1}, {p2, p2}, {p3, p3}, {p4, p4},
                                                      {p1, p1}})
                .error()
                .code,
            Errc::kDegenerateInput);
  // A repeated line in a minimal set.
  EXPECT_EQ(HomographyFromLines(std::vector<LinePair>{{a, a}, {a, a}, {c, c}, {d, d}}).error().code,
            Errc::kDegenerateInput);
  // The line at infinity.
  const Eigen::Vector3d inf(0, 0, 1);
  EXPECT_EQ(HomographyFromLines(std::vector<LinePair>{{inf, inf}, {b, b}, {c, c}, {d, d}})
                .error()
                .code,
            Errc::kDegenerateInput);
  Eigen::Vector3d nan_line = a;
  nan_line.y() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(HomographyFromLines(std::vector<LinePair>{{a, nan_line}, {b, b}, {c, c}, {d, d}})
                .error()
                .code,
            Errc::kNonFinite);
  // Four lines in general position: the identity.
  auto h = HomographyFromLines(std::vector<LinePair>{{a, a}, {b, b}, {c, c}, {d, d}});
  ASSERT_TRUE(h.has_value());
  EXPECT_THAT(*h, EigenNear(Eigen::Matrix3d::Identity(), 1e-12));
}

TEST(TransferError, KnownValues) {
  Eigen::Matrix3d t = Eigen::Matrix3d::Identity();
  t(0, 2) = 3.0;
  t(1, 2) = 4.0;
  EXPECT_DOUBLE_EQ(TransferErrorSq(t, {0, 0, 3, 4}), 0.0);
  EXPECT_DOUBLE_EQ(TransferErrorSq(t, {0, 0, 0, 0}), 25.0);
  // Back-transfer of (0, 0) by the inverse is (-3, -4): another 25.
  EXPECT_DOUBLE_EQ(SymmetricTransferErrorSq(t, {0, 0, 0, 0}), 50.0);
  // A scale by 2: forward error |(2,2) - (1,1)|^2 = 2, backward |(0.5,0.5) - (1,1)|^2 = 0.5.
  const Eigen::Matrix3d s = Eigen::Vector3d(2, 2, 1).asDiagonal();
  EXPECT_DOUBLE_EQ(TransferErrorSq(s, {1, 1, 1, 1}), 2.0);
  EXPECT_DOUBLE_EQ(SymmetricTransferErrorSq(s, {1, 1, 1, 1}), 2.5);
  EXPECT_DOUBLE_EQ(RmsTransferError(t, std::vector<Eigen::Vector4d>{{0, 0, 3, 4}, {0, 0, 0, 0}}),
                   std::sqrt(12.5));
}

TEST(TransferError, PointMappedToInfinityIsInfiniteNotNan) {
  Eigen::Matrix3d h = Eigen::Matrix3d::Identity();
  h(2, 0) = 1.0;  // maps u = -1 to infinity
  h(2, 2) = 1.0;
  const double e = TransferErrorSq(h, {-1.0, 0.0, 0.0, 0.0});
  EXPECT_TRUE(std::isinf(e));
  EXPECT_TRUE(std::isinf(SymmetricTransferErrorSq(Eigen::Matrix3d::Zero(), {1, 1, 1, 1})));
}

TEST(NormalizeDeterminant, SingularIsAnError) {
  Eigen::Matrix3d h = Eigen::Matrix3d::Identity();
  h(2, 2) = 0.0;
  EXPECT_EQ(NormalizeDeterminant(h).error().code, Errc::kDegenerateInput);
  h(2, 2) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(NormalizeDeterminant(h).error().code, Errc::kNonFinite);
}

}  // namespace
}  // namespace ptzcal::calib
