#include "calib/vision/features.h"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include <algorithm>
#include <limits>
#include <set>

#include "calib/vision/robust_homography.h"
#include "tests/unit/calib_vision/test_scene.h"

namespace ptzcal::calib::vision {
namespace {

using testing::DefaultSpec;
using testing::Median;
using testing::RenderViewPair;
using testing::SharedRenderer;

struct DetectorCase {
  DetectorType type;
  double max_median_px;  // localisation of the detector on clean frames
};

class VisionDetectorTest : public ::testing::TestWithParam<DetectorCase> {};

// Each detector finds matches between two views that agree with the true homography. SIFT and
// AKAZE localise to sub-pixel accuracy; ORB (FAST corners on an integer grid per pyramid level)
// to about a pixel.
TEST_P(VisionDetectorTest, MatchesAgreeWithTheTrueHomography) {
  auto views = RenderViewPair({7.0, 3.0, 0.0}, GetParam().type);
  ASSERT_TRUE(views.has_value());
  const RenderedFrame* fa = &views->a;
  const RenderedFrame* fb = &views->b;
  const Features* f0 = &views->f0;
  const Features* f1 = &views->f1;
  EXPECT_GT(f0->points.size(), 500u);
  ASSERT_EQ(f0->points.size(), f0->keypoints.size());
  ASSERT_EQ(f0->descriptors.rows, static_cast<int>(f0->keypoints.size()));
  auto m = MatchFeatures(*f0, *f1, {});
  ASSERT_TRUE(m.has_value());
  const auto rows = MatchRows(*f0, *f1, *m);
  const Eigen::Matrix3d h = InfiniteHomography(fa->truth, fb->truth);
  std::vector<double> good;
  for (const auto& r : rows) {
    const double e = TransferError(h, r);
    if (e < 3.0) good.push_back(e);
  }
  EXPECT_GT(good.size(), 300u);
  EXPECT_GT(static_cast<double>(good.size()), 0.85 * static_cast<double>(rows.size()));
  EXPECT_LT(Median(good), GetParam().max_median_px);
}

INSTANTIATE_TEST_SUITE_P(Detectors, VisionDetectorTest,
                         ::testing::Values(DetectorCase{DetectorType::kSift, 0.1},
                                           DetectorCase{DetectorType::kOrb, 1.2},
                                           DetectorCase{DetectorType::kAkaze, 0.15}),
                         [](const auto& info) { return std::string(ToString(info.param.type)); });

// Mirroring an image mirrors every feature: a keypoint at x in a W-wide image is at W - x in its
// mirror (project convention), so the mean of x + x' - W over features found in both is twice
// the detector's positional bias. OpenCV's SIFT alone puts +0.25 px there (its doubled base
// image), ORB a level-dependent amount; DetectFeatures must remove both, in both axes.
TEST_P(VisionDetectorTest, KeypointsAreUnbiasedUnderMirroring) {
  auto frame = SharedRenderer().Render(DefaultSpec());
  ASSERT_TRUE(frame.has_value());
  const cv::Mat& image = frame->grey;
  FeatureOptions fo;
  fo.detector = GetParam().type;
  fo.max_features = 3000;
  auto f = DetectFeatures(image, fo);
  ASSERT_TRUE(f.has_value());
  for (int flip_code : {1, 0}) {  // about the vertical axis (x), then the horizontal one (y)
    cv::Mat mirrored;
    cv::flip(image, mirrored, flip_code);
    auto g = DetectFeatures(mirrored, fo);
    ASSERT_TRUE(g.has_value());
    const double extent = flip_code == 1 ? image.cols : image.rows;
    double sum = 0.0;
    int n = 0;
    for (const Eigen::Vector2d& p : f->points) {
      Eigen::Vector2d q = p;
      q[flip_code == 1 ? 0 : 1] = extent - q[flip_code == 1 ? 0 : 1];
      double best = 0.5;
      const Eigen::Vector2d* partner = nullptr;
      for (const Eigen::Vector2d& r : g->points)
        if ((r - q).norm() < best) best = (r - q).norm(), partner = &r;
      if (partner == nullptr) continue;
      const int axis = flip_code == 1 ? 0 : 1;
      sum += p[axis] + (*partner)[axis] - extent;
      ++n;
    }
    ASSERT_GT(n, 300) << "flip " << flip_code;
    EXPECT_NEAR(sum / n / 2.0, 0.0, 0.02) << "flip " << flip_code << ", " << n << " features";
  }
}

// Detection on a halved image (max_detection_pixels below the frame's area) maps its points back
// to the input exactly: mirroring still shows no bias, and the points span the input, not the
// half-size image.
TEST(VisionDetectFeatures, HalvedDetectionIsUnbiasedUnderMirroring) {
  auto frame = SharedRenderer().Render(DefaultSpec());
  ASSERT_TRUE(frame.has_value());
  const cv::Mat& image = frame->grey;
  ASSERT_EQ(image.cols % 2, 0);
  FeatureOptions fo;
  fo.max_features = 3000;
  fo.max_detection_pixels = 0.3 * static_cast<double>(image.total());
  auto f = DetectFeatures(image, fo);
  ASSERT_TRUE(f.has_value());
  double max_u = 0.0;
  for (const Eigen::Vector2d& p : f->points) max_u = std::max(max_u, p.x());
  EXPECT_GT(max_u, 0.9 * image.cols);
  cv::Mat mirrored;
  cv::flip(image, mirrored, 1);
  auto g = DetectFeatures(mirrored, fo);
  ASSERT_TRUE(g.has_value());
  double sum = 0.0;
  int n = 0;
  for (const Eigen::Vector2d& p : f->points) {
    const Eigen::Vector2d q(image.cols - p.x(), p.y());
    double best = 0.5;
    const Eigen::Vector2d* partner = nullptr;
    for (const Eigen::Vector2d& r : g->points)
      if ((r - q).norm() < best) best = (r - q).norm(), partner = &r;
    if (partner == nullptr) continue;
    sum += p.x() + partner->x() - image.cols;
    ++n;
  }
  ASSERT_GT(n, 150);
  EXPECT_NEAR(sum / n / 2.0, 0.0, 0.04) << n << " features";
}

// Guided by the true homography, matching finds the true partners, at least as many as brute
// force finds correct ones (the ratio test among the few candidates near the prediction rejects
// less); guided by a homography 60 px off, no feature's true partner is a candidate, so what
// comes back, if anything, disagrees with the truth.
TEST(VisionMatchFeaturesGuided, TrueHomographyGivesTheTrueMatchesWrongOneNone) {
  auto views = RenderViewPair({7.0, 3.0, 0.0});
  ASSERT_TRUE(views.has_value());
  const Features* f0 = &views->f0;
  const Features* f1 = &views->f1;
  const Eigen::Matrix3d h = InfiniteHomography(views->a.truth, views->b.truth);
  auto count_good = [&](const std::vector<Match>& m) {
    int good = 0;
    for (const auto& r : MatchRows(*f0, *f1, m)) good += TransferError(h, r) < 3.0;
    return good;
  };
  auto brute = MatchFeatures(*f0, *f1, {});
  auto guided = MatchFeaturesGuided(*f0, *f1, h, 8.0, {});
  ASSERT_TRUE(brute && guided);
  const int good = count_good(*guided);
  EXPECT_GT(good, 300);
  EXPECT_GT(static_cast<double>(good), 0.95 * static_cast<double>(guided->size()));
  EXPECT_GE(good, count_good(*brute));
  std::set<int> seen0, seen1;
  for (const Match& m : *guided) {
    EXPECT_TRUE(seen0.insert(m.index0).second);
    EXPECT_TRUE(seen1.insert(m.index1).second);
  }

  Eigen::Matrix3d shift = Eigen::Matrix3d::Identity();
  shift(0, 2) = 60.0;
  auto off = MatchFeaturesGuided(*f0, *f1, shift * h, 8.0, {});
  ASSERT_TRUE(off.has_value());
  EXPECT_EQ(count_good(*off), 0);

  Eigen::Matrix3d bad = h;
  bad(0, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(MatchFeaturesGuided(*f0, *f1, bad, 8.0, {}).has_value());
  EXPECT_FALSE(MatchFeaturesGuided(*f0, *f1, h, 0.0, {}).has_value());
  EXPECT_FALSE(MatchFeaturesGuided(*f0, *f1, h, std::numeric_limits<double>::infinity(), {}).has_value());
}

// The subset holds n features in decreasing response, each the same (keypoint, point, descriptor)
// as at its index in the full set, and reaches every populated cell of the 8 x 8 grid.
TEST(VisionStrongestFeatures, SubsetIsSpreadSortedAndConsistent) {
  auto frame = SharedRenderer().Render(DefaultSpec());
  ASSERT_TRUE(frame.has_value());
  FeatureOptions fo;
  fo.max_features = 2000;
  auto f = DetectFeatures(frame->grey, fo);
  ASSERT_TRUE(f.has_value());
  ASSERT_GT(f->keypoints.size(), 1000u);
  std::vector<int> index;
  const Features s = StrongestFeatures(*f, 256, &index);
  ASSERT_EQ(s.keypoints.size(), 256u);
  ASSERT_EQ(s.points.size(), 256u);
  ASSERT_EQ(index.size(), 256u);
  ASSERT_EQ(s.descriptors.rows, 256);
  std::set<int> distinct(index.begin(), index.end());
  EXPECT_EQ(distinct.size(), 256u);
  float min_x = 1e9f, max_x = -1e9f, min_y = 1e9f, max_y = -1e9f;
  for (const auto& k : f->keypoints) {
    min_x = std::min(min_x, k.pt.x), max_x = std::max(max_x, k.pt.x);
    min_y = std::min(min_y, k.pt.y), max_y = std::max(max_y, k.pt.y);
  }
  auto cell = [&](const cv::Point2f& p) {
    const int cx = std::min(7, static_cast<int>((p.x - min_x) / ((max_x - min_x) / 8)));
    const int cy = std::min(7, static_cast<int>((p.y - min_y) / ((max_y - min_y) / 8)));
    return cy * 8 + cx;
  };
  std::set<int> full_cells, subset_cells;
  for (const auto& k : f->keypoints) full_cells.insert(cell(k.pt));
  for (size_t k = 0; k < s.keypoints.size(); ++k) {
    const int i = index[k];
    EXPECT_EQ(s.keypoints[k].pt, f->keypoints[i].pt);
    EXPECT_EQ(s.points[k], f->points[i]);
    EXPECT_EQ(cv::norm(s.descriptors.row(static_cast<int>(k)), f->descriptors.row(i), cv::NORM_L1), 0.0);
    if (k > 0) {
      EXPECT_GE(s.keypoints[k - 1].response, s.keypoints[k].response);
    }
    subset_cells.insert(cell(s.keypoints[k].pt));
  }
  EXPECT_EQ(subset_cells, full_cells);
  // n at or above the number of features: all of them.
  EXPECT_EQ(StrongestFeatures(*f, 100000, nullptr).keypoints.size(), f->keypoints.size());
}

// The mutual check keeps only pairs that are each other's nearest neighbour: no feature appears
// twice, and switching it off can only add matches.
TEST(VisionMatchFeatures, MutualCheckGivesOneToOneMatches) {
  FrameSpec a = DefaultSpec();
  FrameSpec b = a;
  b.angles = {-5.0, 2.0, 0.0};
  auto fa = SharedRenderer().Render(a);
  auto fb = SharedRenderer().Render(b);
  ASSERT_TRUE(fa && fb);
  FeatureOptions fo;
  fo.max_features = 1500;
  auto f0 = DetectFeatures(fa->grey, fo);
  auto f1 = DetectFeatures(fb->grey, fo);
  ASSERT_TRUE(f0 && f1);
  MatchOptions mo;
  auto mutual = MatchFeatures(*f0, *f1, mo);
  mo.mutual = false;
  auto one_way = MatchFeatures(*f0, *f1, mo);
  ASSERT_TRUE(mutual && one_way);
  std::set<int> seen0, seen1;
  for (const Match& m : *mutual) {
    EXPECT_TRUE(seen0.insert(m.index0).second);
    EXPECT_TRUE(seen1.insert(m.index1).second);
  }
  EXPECT_GE(one_way->size(), mutual->size());
  // A stricter ratio keeps a subset.
  mo.mutual = true;
  mo.ratio = 0.5;
  auto strict = MatchFeatures(*f0, *f1, mo);
  ASSERT_TRUE(strict.has_value());
  EXPECT_LT(strict->size(), mutual->size());
}

TEST(VisionMatchFeatures, RejectsMixedDetectorsAndBadRatio) {
  Features sift, orb;
  sift.detector = DetectorType::kSift;
  orb.detector = DetectorType::kOrb;
  EXPECT_EQ(MatchFeatures(sift, orb, {}).error().code, Errc::kInvalidArgument);
  MatchOptions mo;
  mo.ratio = 1.5;
  EXPECT_EQ(MatchFeatures(sift, sift, mo).error().code, Errc::kInvalidArgument);
}

TEST(VisionDetectFeatures, RejectsBadImages) {
  EXPECT_EQ(DetectFeatures(cv::Mat(), {}).error().code, Errc::kInvalidArgument);
  EXPECT_EQ(DetectFeatures(cv::Mat(10, 10, CV_32F), {}).error().code, Errc::kInvalidArgument);
  FeatureOptions fo;
  fo.max_features = 0;
  EXPECT_EQ(DetectFeatures(cv::Mat(10, 10, CV_8U), fo).error().code, Errc::kInvalidArgument);
}

// Uniform grey frames have no features at all; the pair says so instead of crashing or
// returning a homography.
TEST(VisionRegisterPair, TexturelessFramesGiveAClearVerdict) {
  const cv::Mat grey(480, 640, CV_8U, cv::Scalar(128));
  for (DetectorType t : {DetectorType::kSift, DetectorType::kOrb, DetectorType::kAkaze}) {
    FeatureOptions fo;
    fo.detector = t;
    auto f0 = DetectFeatures(grey, fo);
    auto f1 = DetectFeatures(grey, fo);
    ASSERT_TRUE(f0 && f1);
    EXPECT_TRUE(f0->points.empty());
    for (RobustMethod method : {RobustMethod::kLmeds, RobustMethod::kMagsac}) {
      RobustHomographyOptions ro;
      ro.method = method;
      auto reg = RegisterPair(*f0, *f1, {}, ro);
      ASSERT_TRUE(reg.has_value());
      EXPECT_EQ(reg->homography.status, PairStatus::kNoFeatures);
      EXPECT_FALSE(reg->homography.IsUsable());
      EXPECT_NE(reg->homography.reason.find("features"), std::string::npos) << reg->homography.reason;
    }
  }
}

// Two-stage registration finds the homography full brute-force matching finds (to a small
// fraction of a pixel over the frame, against the true one too), from matches that obey it; on
// frames without features it gives the same verdict.
TEST(VisionRegisterPairTwoStage, SameHomographyAsBruteForce) {
  auto views = RenderViewPair({7.0, 3.0, 0.0}, DetectorType::kSift);
  ASSERT_TRUE(views.has_value());
  RobustHomographyOptions ro;
  ro.image_size = {views->a.grey.cols, views->a.grey.rows};
  auto brute = RegisterPair(views->f0, views->f1, {}, ro);
  auto two = RegisterPairTwoStage(views->f0, views->f1, 500, 10.0, {}, ro);
  ASSERT_TRUE(brute.has_value() && two.has_value());
  ASSERT_TRUE(brute->homography.IsUsable());
  ASSERT_TRUE(two->homography.IsUsable()) << two->homography.reason;
  const Eigen::Matrix3d truth = InfiniteHomography(views->a.truth, views->b.truth);
  double worst_vs_brute = 0.0, worst_vs_truth = 0.0;
  for (double u : {40.0, 320.0, 600.0})
    for (double v : {40.0, 240.0, 440.0}) {
      const Eigen::Vector3d x(u, v, 1.0);
      const Eigen::Vector3d pb = brute->homography.h_1_from_0 * x, pt = two->homography.h_1_from_0 * x,
                            ph = truth * x;
      worst_vs_brute = std::max(worst_vs_brute, (pb.hnormalized() - pt.hnormalized()).norm());
      worst_vs_truth = std::max(worst_vs_truth, (ph.hnormalized() - pt.hnormalized()).norm());
    }
  EXPECT_LT(worst_vs_brute, 0.1);
  EXPECT_LT(worst_vs_truth, 0.2);
  // Most of the brute-force inliers are found again (the guided search sees every feature).
  const auto inliers = [](const PairRegistration& r) {
    return std::count(r.homography.inlier_mask.begin(), r.homography.inlier_mask.end(), true);
  };
  EXPECT_GT(inliers(*two), 0.9 * inliers(*brute));

  const cv::Mat grey(480, 640, CV_8U, cv::Scalar(128));
  auto f0 = DetectFeatures(grey, {});
  ASSERT_TRUE(f0.has_value());
  auto none = RegisterPairTwoStage(*f0, *f0, 500, 10.0, {}, ro);
  ASSERT_TRUE(none.has_value());
  EXPECT_EQ(none->homography.status, PairStatus::kNoFeatures);
}

// KLT for small motions between consecutive frames: tracks obey the homography to a small
// fraction of a pixel.
TEST(VisionTrackKlt, SmallMotionTracksObeyTheHomography) {
  FrameSpec a = DefaultSpec();
  FrameSpec b = a;
  b.angles = {0.6, -0.3, 0.0};
  auto fa = SharedRenderer().Render(a);
  auto fb = SharedRenderer().Render(b);
  ASSERT_TRUE(fa && fb);
  auto rows = TrackKlt(fa->grey, fb->grey, {});
  ASSERT_TRUE(rows.has_value());
  EXPECT_GT(rows->size(), 500u);
  const Eigen::Matrix3d h = InfiniteHomography(fa->truth, fb->truth);
  std::vector<double> e;
  for (const auto& r : *rows) e.push_back(TransferError(h, r));
  EXPECT_LT(Median(e), 0.1);
  // The forward-backward check removes gross failures.
  EXPECT_LT(*std::max_element(e.begin(), e.end()), 2.0);
}

TEST(VisionTrackKlt, RejectsMismatchedImagesAndHandlesBlankOnes) {
  EXPECT_EQ(TrackKlt(cv::Mat(10, 10, CV_8U), cv::Mat(12, 10, CV_8U), {}).error().code, Errc::kInvalidArgument);
  const cv::Mat grey(120, 160, CV_8U, cv::Scalar(90));
  auto rows = TrackKlt(grey, grey, {});
  ASSERT_TRUE(rows.has_value());
  EXPECT_TRUE(rows->empty());
}

}  // namespace
}  // namespace ptzcal::calib::vision
