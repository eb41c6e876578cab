// Kim-Hong refinement (Section 3, eqs 18-20): derivatives of every cost function, noise-free
// recovery for one pair and for a reference with many frames (points, line segments, both
// rotation compositions), ratio-only behaviour at pure zoom, and bad input.
#include <ceres/ceres.h>
#include <ceres/gradient_checker.h>
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "calib/core/rotation.h"
#include "calib/pantilt/pan_tilt_closed_form.h"
#include "calib/pantilt/pan_tilt_cost_functions.h"
#include "calib/pantilt/pan_tilt_refine.h"

namespace ptzcal::calib {
namespace {

using pantilt_internal::OneSidedPointCost;
using pantilt_internal::SegmentCost;
using pantilt_internal::TwoSidedPointCost;

constexpr ImageSize kSize{640, 480};

// ref_from_cam of frame k in the composition the data are generated with (independent of the
// library's Homography()).
Eigen::Matrix3d Orientation(PanTiltComposition c, double a1, double a2) {
  return c == PanTiltComposition::kKimHong ? Eigen::Matrix3d(RotX(a1) * RotY(a2))
                                           : Eigen::Matrix3d(RotY(a1) * RotX(a2));
}

Eigen::Matrix3d TrueH(PanTiltComposition c, double f0, double fk, double a1, double a2) {
  const Eigen::Matrix3d k0 = Eigen::Vector3d(f0, f0, 1.0).asDiagonal();
  const Eigen::Matrix3d kk = Eigen::Vector3d(fk, fk, 1.0).asDiagonal();
  return kk * Orientation(c, a1, a2).transpose() * k0.inverse();
}

Eigen::Vector2d ToPixel(const Eigen::Matrix3d& h, const Eigen::Vector2d& px0) {
  const Eigen::Vector2d c = kSize.Centre();
  const Eigen::Vector3d p = h * Eigen::Vector3d(px0.x() - c.x(), px0.y() - c.y(), 1.0);
  return p.head<2>() / p.z() + c;
}

std::vector<Eigen::Vector4d> Points(const Eigen::Matrix3d& h, int n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, kSize.width), v(0.0, kSize.height);
  std::vector<Eigen::Vector4d> out;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d a(u(rng), v(rng));
    const Eigen::Vector2d b = ToPixel(h, a);
    out.emplace_back(a.x(), a.y(), b.x(), b.y());
  }
  return out;
}

// Segments: a line through two random points of image 0; in image k, two other points of the
// transferred line (the end points need not correspond).
std::vector<SegmentPair> Segments(const Eigen::Matrix3d& h, int n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, kSize.width), v(0.0, kSize.height), t(-0.3, 1.3);
  std::vector<SegmentPair> out;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d a(u(rng), v(rng)), b(u(rng), v(rng));
    const Eigen::Vector2d ak = ToPixel(h, a), bk = ToPixel(h, b);
    const double t1 = t(rng);  // two distinct points along the line, 0.7 segment lengths apart
    const Eigen::Vector2d p1 = ak + t1 * (bk - ak), p2 = ak + (t1 + 0.7) * (bk - ak);
    out.push_back({Eigen::Vector4d(a.x(), a.y(), b.x(), b.y()), Eigen::Vector4d(p1.x(), p1.y(), p2.x(), p2.y())});
  }
  return out;
}

void ExpectGradientOk(const ceres::CostFunction& cost, const std::vector<double*>& blocks) {
  // Ridders' first step is relative to the whole block, whose norm is dominated by log f (about
  // 7): Ceres' default 1e-2 would move the angles (0.05 rad) by 4 degrees, where the segment
  // distance is far from linear and the extrapolation is fooled. 1e-4 of the block is 0.04 deg.
  ceres::NumericDiffOptions nd;
  nd.ridders_relative_initial_step_size = 1e-4;
  ceres::GradientChecker checker(&cost, static_cast<const std::vector<const ceres::Manifold*>*>(nullptr), nd);
  ceres::GradientChecker::ProbeResults results;
  EXPECT_TRUE(checker.Probe(blocks.data(), 1e-6, &results)) << results.error_log;
}

TEST(PanTiltCostFunctions, GradientsMatchFiniteDifferences) {
  for (PanTiltComposition comp : {PanTiltComposition::kKimHong, PanTiltComposition::kPhysicalHead}) {
    double log_f0 = std::log(950.0);
    double frame[3] = {std::log(1130.0), DegToRad(3.0), DegToRad(-7.0)};
    double x[2] = {40.0, -75.0};
    ceres::AutoDiffCostFunction<OneSidedPointCost, 2, 1, 3> one(
        new OneSidedPointCost({-120.0, 80.0}, {-100.0, 95.0}, comp));
    ExpectGradientOk(one, {&log_f0, frame});
    ceres::AutoDiffCostFunction<TwoSidedPointCost, 4, 1, 3, 2> two(
        new TwoSidedPointCost({41.0, -74.0}, {60.0, -50.0}, comp));
    ExpectGradientOk(two, {&log_f0, frame, x});
    ceres::AutoDiffCostFunction<SegmentCost, 1, 1, 3> seg(
        new SegmentCost({-200.0, -50.0, 150.0, 120.0}, {-180.0, -20.0, 170.0, 160.0}, comp));
    ExpectGradientOk(seg, {&log_f0, frame});
  }
}

TEST(PanTiltCostFunctions, SegmentDistanceIsInPixels) {
  // Identity homography (f0 = fk, no rotation): a segment of image k 3 px below a horizontal
  // segment of image 0 has d = sqrt(3^2 + 3^2) both ways, so the residual of eq 19 is 3 sqrt(2).
  double log_f0 = std::log(1000.0);
  double frame[3] = {std::log(1000.0), 0.0, 0.0};
  SegmentCost cost({-100.0, 10.0, 100.0, 10.0}, {-50.0, 13.0, 70.0, 13.0}, PanTiltComposition::kKimHong);
  double r = 0.0;
  ASSERT_TRUE(cost(&log_f0, frame, &r));
  EXPECT_NEAR(r, 3.0 * std::sqrt(2.0), 1e-9);
}

TEST(PanTiltHomography, MatchesBothCompositions) {
  const double f0 = 850.0, fk = 1230.0, a1 = DegToRad(12.0), a2 = DegToRad(-7.0);
  for (PanTiltComposition comp : {PanTiltComposition::kKimHong, PanTiltComposition::kPhysicalHead}) {
    const Eigen::Matrix3d h = PanTiltHomography(f0, {fk, a1, a2}, comp);
    EXPECT_TRUE(h.isApprox(TrueH(comp, f0, fk, a1, a2), 1e-12));
  }
  EXPECT_TRUE(PanTiltHomography(f0, {fk, a1, a2}, PanTiltComposition::kKimHong)
                  .isApprox(KimHongHomography(f0, fk, a1, a2), 1e-12));
  // Eq 18's matching error of exact parameters is 0, and of a 1 px shifted image k is 1 px^2.
  const Eigen::Matrix3d h = TrueH(PanTiltComposition::kKimHong, f0, fk, a1, a2);
  auto pts = Points(h, 30, 2);
  EXPECT_LT(PanTiltPointMatchingError(pts, kSize, f0, {fk, a1, a2}, PanTiltComposition::kKimHong), 1e-18);
  for (auto& p : pts) p(2) += 1.0;
  EXPECT_NEAR(PanTiltPointMatchingError(pts, kSize, f0, {fk, a1, a2}, PanTiltComposition::kKimHong), 1.0, 1e-9);
}

struct Truth {
  double f0;
  std::vector<PanTiltFrameParams> frames;
};

void ExpectRecovered(const PanTiltRefineResult& r, const Truth& t, double rel) {
  EXPECT_NEAR(r.f0_px, t.f0, rel * t.f0);
  ASSERT_EQ(r.frames.size(), t.frames.size());
  for (size_t i = 0; i < t.frames.size(); ++i) {
    EXPECT_NEAR(r.frames[i].params.fk_px, t.frames[i].fk_px, rel * t.frames[i].fk_px) << i;
    EXPECT_NEAR(r.frames[i].params.angle_1_rad, t.frames[i].angle_1_rad,
                rel * std::abs(t.frames[i].angle_1_rad)) << i;
    EXPECT_NEAR(r.frames[i].params.angle_2_rad, t.frames[i].angle_2_rad,
                rel * std::abs(t.frames[i].angle_2_rad)) << i;
  }
}

class PanTiltRefineNoiseFree
    : public ::testing::TestWithParam<std::tuple<PanTiltComposition, PanTiltObjective>> {};

TEST_P(PanTiltRefineNoiseFree, OnePairFromPerturbedStart) {
  const auto [comp, objective] = GetParam();
  const Truth t{900.0, {{1150.0, DegToRad(6.0), DegToRad(-9.0)}}};
  const Eigen::Matrix3d h = TrueH(comp, t.f0, t.frames[0].fk_px, t.frames[0].angle_1_rad,
                                  t.frames[0].angle_2_rad);
  const PanTiltFrameMatches m{Points(h, 60, 1), {}};
  const PanTiltFrameParams start{1.15 * 1150.0, DegToRad(6.5), DegToRad(-8.2)};
  PanTiltRefineOptions options{.image_size = kSize, .objective = objective, .composition = comp};
  const auto r = RefinePanTilt(std::span(&m, 1), 0.8 * t.f0, std::span(&start, 1), options);
  ASSERT_TRUE(r.has_value()) << r.error().ToString();
  ExpectRecovered(*r, t, 1e-8);
  EXPECT_LT(r->rms_final_px, 1e-7);
  EXPECT_LT(r->frames[0].point_error_final, 1e-12);
  EXPECT_GT(r->frames[0].point_error_initial, 1.0);
  // The rotation is reported in the project convention whatever the parameterisation.
  EXPECT_TRUE(r->frames[0].ref_from_cam.isApprox(
      Orientation(comp, t.frames[0].angle_1_rad, t.frames[0].angle_2_rad), 1e-8));
}

TEST_P(PanTiltRefineNoiseFree, ManyFramesSharedF0WithPointsAndLines) {
  const auto [comp, objective] = GetParam();
  const Truth t{1200.0,
                {{1000.0, DegToRad(2.0), DegToRad(3.0)},
                 {1500.0, DegToRad(-4.0), DegToRad(1.0)},
                 {1250.0, DegToRad(0.5), DegToRad(-25.0)}}};
  std::vector<PanTiltFrameMatches> frames;
  std::vector<PanTiltFrameParams> start;
  for (size_t i = 0; i < t.frames.size(); ++i) {
    const auto& p = t.frames[i];
    const Eigen::Matrix3d h = TrueH(comp, t.f0, p.fk_px, p.angle_1_rad, p.angle_2_rad);
    PanTiltFrameMatches m;
    if (i != 1) m.points = Points(h, 40, 10 + i);
    if (i != 0) m.segments = Segments(h, 30, 20 + i);  // frame 1: lines only
    frames.push_back(m);
    start.push_back({p.fk_px * 0.93, p.angle_1_rad + 0.004, p.angle_2_rad - 0.003});
  }
  PanTiltRefineOptions options{.image_size = kSize, .objective = objective, .composition = comp};
  const auto r = RefinePanTilt(frames, 1.1 * t.f0, start, options);
  ASSERT_TRUE(r.has_value()) << r.error().ToString();
  ExpectRecovered(*r, t, 1e-8);
  EXPECT_GT(r->frames[1].line_error_initial, 1e-2);
  EXPECT_LT(r->frames[1].line_error_final, 1e-14);
}

INSTANTIATE_TEST_SUITE_P(
    PanTilt, PanTiltRefineNoiseFree,
    ::testing::Combine(::testing::Values(PanTiltComposition::kKimHong, PanTiltComposition::kPhysicalHead),
                       ::testing::Values(PanTiltObjective::kOneSided, PanTiltObjective::kTwoSided)));

TEST(PanTiltCalibrate, ClosedFormThenRefineNoiseFree) {
  const Truth t{700.0, {{820.0, DegToRad(1.5), DegToRad(2.5)}}};
  const Eigen::Matrix3d h = TrueH(PanTiltComposition::kKimHong, t.f0, 820.0, DegToRad(1.5), DegToRad(2.5));
  const PanTiltFrameMatches m{Points(h, 100, 3), {}};
  const auto r = CalibratePanTilt(std::span(&m, 1), {.image_size = kSize});
  ASSERT_TRUE(r.has_value()) << r.error().ToString();
  ExpectRecovered(*r, t, 1e-8);
}

TEST(PanTiltCalibrate, PureZoomReportsF0PoorlyDetermined) {
  const Eigen::Matrix3d h = TrueH(PanTiltComposition::kKimHong, 1000.0, 1100.0, 0.0, 0.0);
  const PanTiltFrameMatches m{Points(h, 100, 4), {}};
  const auto r = CalibratePanTilt(std::span(&m, 1), {.image_size = kSize});
  ASSERT_TRUE(r.has_value()) << r.error().ToString();
  EXPECT_TRUE(r->f0_poorly_determined);
  EXPECT_FALSE(r->f0_stddev_px < 0.2 * r->f0_px);
  EXPECT_NEAR(r->frames[0].focal_ratio, 1.1, 1.1e-9);
  EXPECT_TRUE(std::isfinite(r->f0_px));
}

std::vector<Eigen::Vector4d> Noisy(std::vector<Eigen::Vector4d> pts, double sigma, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0.0, sigma);
  for (auto& p : pts)
    for (int k = 0; k < 4; ++k) p(k) += n(rng);
  return pts;
}

// At a large rotation the likelihood is close to Gaussian in f0, so the profile interval (found by
// re-solving at fixed f0) must agree with the linearised stddev (from the covariance): two
// independent computations of the same thing.
TEST(PanTiltRefine, ProfileIntervalMatchesLinearisationAtLargeRotation) {
  const Eigen::Matrix3d h = TrueH(PanTiltComposition::kKimHong, 1000.0, 1100.0, 0.15, 0.12);
  for (PanTiltObjective obj : {PanTiltObjective::kOneSided, PanTiltObjective::kTwoSided}) {
    const PanTiltFrameMatches m{Noisy(Points(h, 100, 11), 1.0, 12), {}};
    const auto r = CalibratePanTilt(std::span(&m, 1), {.image_size = kSize, .objective = obj});
    ASSERT_TRUE(r.has_value()) << r.error().ToString();
    const double sd = r->f0_stddev_px;
    ASSERT_GT(sd, 0.0);
    EXPECT_LT(sd, 0.05 * r->f0_px);
    EXPECT_NEAR(r->f0_interval_high_px - r->f0_px, sd, 0.1 * sd);
    EXPECT_NEAR(r->f0_px - r->f0_interval_low_px, sd, 0.1 * sd);
    EXPECT_FALSE(r->f0_poorly_determined);
  }
}

// With no rotation the data do not see f0: even the affine limit f0 -> infinity fits as well.
TEST(PanTiltRefine, ProfileIntervalUnboundedAtNoisyPureZoom) {
  const Eigen::Matrix3d h = TrueH(PanTiltComposition::kKimHong, 1000.0, 1100.0, 0.0, 0.0);
  const PanTiltFrameMatches m{Noisy(Points(h, 100, 13), 1.0, 14), {}};
  const PanTiltFrameParams start{1100.0, 1e-3, 1e-3};
  const auto r = RefinePanTilt(std::span(&m, 1), 1000.0, std::span(&start, 1), {.image_size = kSize});
  ASSERT_TRUE(r.has_value()) << r.error().ToString();
  EXPECT_EQ(r->f0_interval_high_px, std::numeric_limits<double>::infinity());
  EXPECT_TRUE(r->f0_poorly_determined);
  EXPECT_NEAR(r->frames[0].focal_ratio, 1.1, 1e-3);
}

TEST(PanTiltRefine, BadInputIsAnErrorNotAnAbort) {
  const Eigen::Matrix3d h = TrueH(PanTiltComposition::kKimHong, 1000.0, 1100.0, 0.02, 0.03);
  const PanTiltFrameParams start{1100.0, 0.02, 0.03};
  const PanTiltRefineOptions options{.image_size = kSize};
  auto run = [&](const PanTiltFrameMatches& m) {
    return RefinePanTilt(std::span(&m, 1), 1000.0, std::span(&start, 1), options);
  };
  // Too few matches.
  EXPECT_EQ(run({Points(h, 3, 5), {}}).error().code, Errc::kTooFewPoints);
  // All points identical.
  std::vector<Eigen::Vector4d> same(20, Eigen::Vector4d(100.0, 100.0, 120.0, 110.0));
  EXPECT_EQ(run({same, {}}).error().code, Errc::kDegenerateInput);
  // All collinear in the reference image.
  std::vector<Eigen::Vector4d> line;
  for (int i = 0; i < 20; ++i) line.emplace_back(10.0 * i, 5.0 * i, 10.0 * i + 1.0, 5.0 * i);
  EXPECT_EQ(run({line, {}}).error().code, Errc::kDegenerateInput);
  // NaN.
  auto pts = Points(h, 20, 6);
  pts[4](2) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(run({pts, {}}).error().code, Errc::kNonFinite);
  // Zero-length segment.
  auto segs = Segments(h, 10, 7);
  segs[2].segment_k = Eigen::Vector4d(5.0, 5.0, 5.0, 5.0);
  EXPECT_EQ(run({{}, segs}).error().code, Errc::kDegenerateInput);
  // Contract errors.
  const PanTiltFrameMatches good{Points(h, 20, 8), {}};
  EXPECT_EQ(RefinePanTilt({}, 1000.0, {}, options).error().code, Errc::kInvalidArgument);
  EXPECT_EQ(RefinePanTilt(std::span(&good, 1), 1000.0, {}, options).error().code,
            Errc::kInvalidArgument);
  EXPECT_EQ(RefinePanTilt(std::span(&good, 1), -5.0, std::span(&start, 1), options).error().code,
            Errc::kInvalidArgument);
  const PanTiltFrameParams bad_start{0.0, 0.0, 0.0};
  EXPECT_EQ(RefinePanTilt(std::span(&good, 1), 1000.0, std::span(&bad_start, 1), options).error().code,
            Errc::kInvalidArgument);
  EXPECT_EQ(RefinePanTilt(std::span(&good, 1), 1000.0, std::span(&start, 1), PanTiltRefineOptions{})
                .error()
                .code,
            Errc::kInvalidArgument);
  // The closed-form entry point on too few points.
  const PanTiltFrameMatches few{Points(h, 4, 9), {}};
  EXPECT_EQ(CalibratePanTilt(std::span(&few, 1), options).error().code, Errc::kTooFewPoints);
}

}  // namespace
}  // namespace ptzcal::calib
