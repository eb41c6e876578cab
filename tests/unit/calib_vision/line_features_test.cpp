#include "calib/vision/line_features.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <numeric>
#include <cstdio>
#include <random>

#include "calib/core/rotation.h"
#include "calib/vision/features.h"
#include "tests/unit/calib_vision/test_scene.h"

namespace ptzcal::calib::vision {
namespace {

using testing::DefaultSpec;
using testing::MaxGridError;
using testing::SharedRenderer;

const ImageSize kSize{640, 480};

Eigen::Matrix3d TrueHomography() {
  const Eigen::Matrix3d k0 = Intrinsics::SquarePixels(700.0, 320.0, 240.0).K();
  const Eigen::Matrix3d k1 = Intrinsics::SquarePixels(760.0, 318.0, 244.0).K();
  return k1 * OrientationFromPanTiltRollDeg({6.0, 4.0, -1.0}).transpose() * k0.inverse();
}

Eigen::Vector2d Map(const Eigen::Matrix3d& h, const Eigen::Vector2d& p) {
  return (h * p.homogeneous()).hnormalized();
}

struct SyntheticLines {
  std::vector<LineSegment> s0, s1;
  std::vector<LineMatch> matches;
  std::vector<uint8_t> is_inlier;
};

// Random segments in image 0, their exact images under h, a fraction replaced by unrelated
// segments (far from the true ones).
SyntheticLines MakeLines(const Eigen::Matrix3d& h, int n, double outlier_fraction, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uu(60.0, 580.0), vv(60.0, 420.0), ang(0.0, 3.14159), len(30.0, 120.0),
      u01(0.0, 1.0);
  SyntheticLines out;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d c(uu(rng), vv(rng));
    const double a = ang(rng), l = len(rng);
    const Eigen::Vector2d d(std::cos(a), std::sin(a));
    LineSegment s0{c - 0.5 * l * d, c + 0.5 * l * d};
    LineSegment s1{Map(h, s0.p0), Map(h, s0.p1)};
    const bool outlier = u01(rng) < outlier_fraction;
    if (outlier) {
      const Eigen::Vector2d shift(40.0 + 40.0 * u01(rng), -30.0 - 40.0 * u01(rng));
      const double turn = 0.5 + u01(rng);
      const Eigen::Rotation2Dd rot(turn);
      const Eigen::Vector2d mid = s1.Midpoint() + shift;
      s1 = {mid + rot * (s1.p0 - s1.Midpoint()), mid + rot * (s1.p1 - s1.Midpoint())};
    }
    out.s0.push_back(s0);
    out.s1.push_back(s1);
    out.matches.push_back({i, i, 0.0});
    out.is_inlier.push_back(outlier ? 0 : 1);
  }
  return out;
}

RobustHomographyOptions LineOptions() {
  RobustHomographyOptions o;
  o.image_size = kSize;
  return o;
}

// Eq 20 by hand: two horizontal segments one pixel apart, identity homography; each endpoint is
// 1 px from the other line, so each d is sqrt(1 + 1) and their mean is sqrt(2).
TEST(VisionLineMatchError, HandComputedValue) {
  const LineSegment a{{0.0, 0.0}, {10.0, 0.0}};
  const LineSegment b{{0.0, 1.0}, {10.0, 1.0}};
  EXPECT_NEAR(LineMatchError(Eigen::Matrix3d::Identity(), a, b), std::sqrt(2.0), 1e-12);
  // Scaling the homography changes nothing (the distance is normalised by |(a, b)|).
  EXPECT_NEAR(LineMatchError(3.0 * Eigen::Matrix3d::Identity(), a, b), std::sqrt(2.0), 1e-12);
  // A homography that maps a onto b gives zero.
  Eigen::Matrix3d shift = Eigen::Matrix3d::Identity();
  shift(1, 2) = 1.0;
  EXPECT_NEAR(LineMatchError(shift, a, b), 0.0, 1e-12);
}

TEST(VisionLineLmeds, NoiseFreeWithOutliersIsExact) {
  const Eigen::Matrix3d h = TrueHomography();
  const SyntheticLines l = MakeLines(h, 120, 0.25, 4);
  auto r = EstimateLineHomographyLmeds(l.s0, l.s1, l.matches, LineOptions());
  ASSERT_TRUE(r.has_value()) << r.error().ToString();
  EXPECT_TRUE(r->IsUsable()) << r->reason;
  EXPECT_LT(MaxGridError(r->h_1_from_0, h, kSize), 1e-7);
  EXPECT_EQ(r->inlier_mask, l.is_inlier);
}

TEST(VisionLineLmeds, ConcurrentLinesAreDegenerate) {
  // Every line through (320, 240): a pencil of lines does not fix a homography.
  std::vector<LineSegment> s0, s1;
  std::vector<LineMatch> m;
  for (int i = 0; i < 30; ++i) {
    const double a = 0.1 * i;
    const Eigen::Vector2d d(std::cos(a), std::sin(a));
    s0.push_back({Eigen::Vector2d(320, 240) + 20.0 * d, Eigen::Vector2d(320, 240) + 80.0 * d});
    s1.push_back(s0.back());
    m.push_back({i, i, 0.0});
  }
  auto r = EstimateLineHomographyLmeds(s0, s1, m, LineOptions());
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->status, PairStatus::kDegenerate) << r->reason;
}

TEST(VisionLineLmeds, FlagsTooFewAndRejectsBadIndices) {
  const SyntheticLines l = MakeLines(TrueHomography(), 5, 0.0, 2);
  auto r = EstimateLineHomographyLmeds(l.s0, l.s1, l.matches, LineOptions());
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->status, PairStatus::kTooFewMatches);
  std::vector<LineMatch> bad{{0, 7, 0.0}};
  EXPECT_EQ(EstimateLineHomographyLmeds(l.s0, l.s1, bad, LineOptions()).error().code, Errc::kInvalidArgument);
}

// Proximity matching pairs each segment with its own image when the homography is right and the
// segments are well separated.
TEST(VisionMatchLines, ProximityRuleFindsTheTruePartners) {
  const Eigen::Matrix3d h = TrueHomography();
  SyntheticLines l = MakeLines(h, 60, 0.0, 8);
  // Shuffle image 1 so that the index carries no information.
  std::vector<int> perm(l.s1.size());
  std::iota(perm.begin(), perm.end(), 0);
  std::shuffle(perm.begin(), perm.end(), std::mt19937_64(3));
  std::vector<LineSegment> shuffled(l.s1.size());
  for (size_t i = 0; i < perm.size(); ++i) shuffled[static_cast<size_t>(perm[i])] = l.s1[i];
  auto m = MatchLinesByProximity(l.s0, shuffled, h, {});
  ASSERT_TRUE(m.has_value());
  EXPECT_GT(m->size(), 50u);
  for (const LineMatch& x : *m) {
    EXPECT_EQ(x.index1, perm[static_cast<size_t>(x.index0)]);
    EXPECT_LT(x.error_px, 1e-9);
  }
}

TEST(VisionDetectLineSegments, BlankImageHasNoSegmentsAndBadImagesAreRejected) {
  auto s = DetectLineSegments(cv::Mat(240, 320, CV_8U, cv::Scalar(100)), {});
  ASSERT_TRUE(s.has_value());
  EXPECT_TRUE(s->empty());
  EXPECT_EQ(DetectLineSegments(cv::Mat(), {}).error().code, Errc::kInvalidArgument);
}

// A drawn rectangle: LSD finds its four sides to sub-pixel accuracy, in the project's pixel
// convention (a filled rectangle over pixel columns 100..299 has its left edge at u = 100).
TEST(VisionDetectLineSegments, FindsTheSidesOfARectangle) {
  cv::Mat img(300, 400, CV_8U, cv::Scalar(60));
  img(cv::Rect(100, 80, 200, 120)).setTo(200);
  auto s = DetectLineSegments(img, {});
  ASSERT_TRUE(s.has_value());
  ASSERT_GE(s->size(), 4u);
  auto near_vertical_at = [&](double u) {
    for (const auto& seg : *s)
      if (std::abs(seg.p0.x() - u) < 0.3 && std::abs(seg.p1.x() - u) < 0.3 && seg.Length() > 100) return true;
    return false;
  };
  auto near_horizontal_at = [&](double v) {
    for (const auto& seg : *s)
      if (std::abs(seg.p0.y() - v) < 0.3 && std::abs(seg.p1.y() - v) < 0.3 && seg.Length() > 150) return true;
    return false;
  };
  EXPECT_TRUE(near_vertical_at(100.0));
  EXPECT_TRUE(near_vertical_at(300.0));
  EXPECT_TRUE(near_horizontal_at(80.0));
  EXPECT_TRUE(near_horizontal_at(200.0));
}

// A scene with straight edges: a large plane in front of the camera (the centre on the rotation
// axes, so the plane obeys the infinite homography exactly) whose texture is the procedural one
// with filled rotated rectangles drawn over it. Straight lines on a plane stay straight in every
// view; lines drawn on the equirectangular panorama would not.
FrameRenderer MakeLineScene() {
  // Low-contrast texture, dark or bright rectangles: each edge keeps one gradient sign along its
  // length, which LSD's region growing needs (on a high-contrast texture an edge's sign flips
  // with the background and LSD breaks it up).
  cv::Mat tex = MakeProceduralTexture(2048, 1536, 77, false);
  tex.convertTo(tex, CV_8U, 0.35, 128 * 0.65);
  cv::RNG rng(5);
  for (int i = 0; i < 700; ++i) {
    const cv::RotatedRect rect(cv::Point2f(static_cast<float>(rng.uniform(60, 1988)), static_cast<float>(rng.uniform(60, 1476))),
                               cv::Size2f(static_cast<float>(rng.uniform(30, 110)), static_cast<float>(rng.uniform(30, 110))),
                               static_cast<float>(rng.uniform(0.0, 180.0)));
    cv::Point2f pts[4];
    rect.points(pts);
    std::vector<cv::Point> poly;
    for (const auto& p : pts) poly.emplace_back(static_cast<int>(p.x), static_cast<int>(p.y));
    const int grey = rng.uniform(0, 2) ? rng.uniform(0, 60) : rng.uniform(196, 256);
    cv::fillConvexPoly(tex, poly, cv::Scalar(grey), cv::LINE_AA);
  }
  SceneOptions so;
  so.panorama_width = 1024;
  TexturedPlane plane;
  plane.centre_m = Eigen::Vector3d(0.0, 0.0, 3.0);
  plane.half_width_m = 4.0;
  plane.half_height_m = 3.0;
  plane.texture = tex;
  so.planes.push_back(plane);
  auto r = FrameRenderer::Create(so);
  EXPECT_TRUE(r.has_value());
  return std::move(*r);
}

// The whole line path on rendered frames: point homography, proximity matching, LMedS over the
// line matches; the line homography agrees with the truth over the image to a fraction of a
// pixel (LSD localises a long edge to a few hundredths of a pixel; the grid error is dominated
// by the extrapolation to the image corners).
TEST(VisionLinesImages, LineHomographyFromRenderedFrames) {
  const FrameRenderer renderer = MakeLineScene();
  FrameSpec a = DefaultSpec();
  FrameSpec b = a;
  b.angles = {6.0, -3.0, 0.0};
  a.noise_sigma = b.noise_sigma = 2.0;
  b.frame_index = 1;
  auto fa = renderer.Render(a);
  auto fb = renderer.Render(b);
  ASSERT_TRUE(fa && fb);
  ASSERT_GT(fa->truth.plane_fraction, 0.999);
  FeatureOptions fo;
  fo.max_features = 2000;
  auto f0 = DetectFeatures(fa->grey, fo);
  auto f1 = DetectFeatures(fb->grey, fo);
  ASSERT_TRUE(f0 && f1);
  RobustHomographyOptions ro;
  ro.image_size = kSize;
  auto reg = RegisterPair(*f0, *f1, {}, ro);
  ASSERT_TRUE(reg && reg->homography.IsUsable());

  auto s0 = DetectLineSegments(fa->grey, {});
  auto s1 = DetectLineSegments(fb->grey, {});
  ASSERT_TRUE(s0 && s1);
  EXPECT_GT(s0->size(), 40u);
  auto m = MatchLinesByProximity(*s0, *s1, reg->homography.h_1_from_0, {});
  ASSERT_TRUE(m.has_value());
  EXPECT_GT(m->size(), 25u);
  auto r = EstimateLineHomographyLmeds(*s0, *s1, *m, ro);
  ASSERT_TRUE(r.has_value());
  ASSERT_TRUE(r->IsUsable()) << r->reason;
  const Eigen::Matrix3d truth = InfiniteHomography(fa->truth, fb->truth);
  EXPECT_LT(r->inlier_rms_px, 0.3);
  EXPECT_LT(MaxGridError(r->h_1_from_0, truth, kSize), 1.0);
  std::printf("lines: %zu segments, %zu matches, %d inliers, rms %.3f px, grid error %.3f px\n", s0->size(),
              m->size(), r->num_inliers, r->inlier_rms_px, MaxGridError(r->h_1_from_0, truth, kSize));
}

}  // namespace
}  // namespace ptzcal::calib::vision
