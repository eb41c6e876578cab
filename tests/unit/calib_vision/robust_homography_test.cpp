#include "calib/vision/robust_homography.h"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include <random>

#include "calib/core/rotation.h"
#include "tests/unit/calib_vision/test_scene.h"

namespace ptzcal::calib::vision {
namespace {

using testing::DefaultSpec;
using testing::MaxGridError;
using testing::SharedRenderer;

const ImageSize kSize{640, 480};

Eigen::Matrix3d TrueHomography() {
  const Eigen::Matrix3d k0 = Intrinsics::SquarePixels(800.0, 320.0, 240.0).K();
  const Eigen::Matrix3d k1 = Intrinsics::SquarePixels(880.0, 322.0, 237.0).K();
  const Eigen::Matrix3d r = OrientationFromPanTiltRollDeg({8.0, -5.0, 1.0});
  return k1 * r.transpose() * k0.inverse();
}

struct SyntheticMatches {
  std::vector<Eigen::Vector4d> rows;
  std::vector<uint8_t> is_inlier;
};

// Points uniform in image 0, mapped by h, Gaussian noise on both images; a fraction replaced by
// gross outliers at least 10 px from their true match.
SyntheticMatches MakeMatches(const Eigen::Matrix3d& h, int n, double outlier_fraction, double sigma,
                             uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uu(0.0, kSize.width), vv(0.0, kSize.height), u01(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, sigma > 0.0 ? sigma : 1.0);
  SyntheticMatches m;
  while (static_cast<int>(m.rows.size()) < n) {
    const Eigen::Vector2d p0(uu(rng), vv(rng));
    const Eigen::Vector2d p1 = (h * p0.homogeneous()).hnormalized();
    if (p1.x() < 0 || p1.y() < 0 || p1.x() > kSize.width || p1.y() > kSize.height) continue;
    Eigen::Vector4d row(p0.x(), p0.y(), p1.x(), p1.y());
    const bool outlier = u01(rng) < outlier_fraction;
    if (outlier) {
      Eigen::Vector2d q;
      do q = Eigen::Vector2d(uu(rng), vv(rng)); while ((q - p1).norm() < 10.0);
      row.tail<2>() = q;
    }
    if (sigma > 0.0)
      for (int i = 0; i < 4; ++i) row(i) += noise(rng);
    m.rows.push_back(row);
    m.is_inlier.push_back(outlier ? 0 : 1);
  }
  return m;
}

RobustHomographyOptions Options(RobustMethod method) {
  RobustHomographyOptions o;
  o.method = method;
  o.image_size = kSize;
  return o;
}

class VisionRobustMethodTest : public ::testing::TestWithParam<RobustMethod> {};

// Noise-free inliers with 30% gross outliers: the homography to near machine precision and the
// inlier set exactly.
TEST_P(VisionRobustMethodTest, NoiseFreeWithOutliersIsExact) {
  const Eigen::Matrix3d h = TrueHomography();
  const SyntheticMatches m = MakeMatches(h, 300, 0.3, 0.0, 3);
  auto r = EstimateRobustHomography(m.rows, Options(GetParam()));
  ASSERT_TRUE(r.has_value()) << r.error().ToString();
  EXPECT_TRUE(r->IsUsable()) << r->reason;
  // LMedS ends with a DLT over exact inliers; MAGSAC++'s final weighted fit is iterative.
  const double tol = GetParam() == RobustMethod::kLmeds ? 1e-8 : 1e-6;
  EXPECT_LT(MaxGridError(r->h_1_from_0, h, kSize), tol);
  EXPECT_EQ(r->inlier_mask, m.is_inlier);
  EXPECT_NEAR(r->h_1_from_0.determinant(), 1.0, 1e-9);
  EXPECT_GT(r->quality, 0.6);
  EXPECT_LE(r->quality, 1.0);
}

// sigma = 0.5 px and 25% outliers over 20 seeds: every outlier rejected, almost every inlier
// kept, and the homography as accurate as the oracle (the DLT over exactly the true inliers):
// the robust step must lose nothing to the outliers. The grid includes regions outside the
// overlap, where any fit extrapolates, which is why the oracle is the reference and not a fixed
// pixel bound.
TEST_P(VisionRobustMethodTest, NoisyWithOutliersIsAsGoodAsTheOracle) {
  const Eigen::Matrix3d h = TrueHomography();
  double sum_grid = 0.0, sum_oracle = 0.0;
  int kept_inliers = 0, total_inliers = 0, kept_outliers = 0;
  constexpr int kTrials = 20;
  for (int t = 0; t < kTrials; ++t) {
    const SyntheticMatches m = MakeMatches(h, 300, 0.25, 0.5, 100 + t);
    RobustHomographyOptions o = Options(GetParam());
    o.seed = 7 + t;
    auto r = EstimateRobustHomography(m.rows, o);
    ASSERT_TRUE(r.has_value());
    ASSERT_TRUE(r->IsUsable()) << r->reason;
    std::vector<Eigen::Vector4d> true_inliers;
    for (size_t i = 0; i < m.rows.size(); ++i)
      if (m.is_inlier[i]) true_inliers.push_back(m.rows[i]);
    auto oracle = FitHomography(true_inliers);
    ASSERT_TRUE(oracle.has_value());
    sum_grid += MaxGridError(r->h_1_from_0, h, kSize);
    sum_oracle += MaxGridError(*oracle, h, kSize);
    for (size_t i = 0; i < m.rows.size(); ++i) {
      total_inliers += m.is_inlier[i];
      kept_inliers += m.is_inlier[i] && r->inlier_mask[i];
      kept_outliers += !m.is_inlier[i] && r->inlier_mask[i];
    }
  }
  // Dropping the ~1% of inliers beyond the threshold costs about 1% of the accuracy.
  EXPECT_LT(sum_grid, 1.05 * sum_oracle);
  EXPECT_EQ(kept_outliers, 0);
  EXPECT_GT(static_cast<double>(kept_inliers) / total_inliers, 0.97);
}

TEST_P(VisionRobustMethodTest, DeterministicForASeed) {
  const SyntheticMatches m = MakeMatches(TrueHomography(), 200, 0.3, 0.7, 5);
  auto a = EstimateRobustHomography(m.rows, Options(GetParam()));
  auto b = EstimateRobustHomography(m.rows, Options(GetParam()));
  ASSERT_TRUE(a && b);
  EXPECT_EQ(a->h_1_from_0, b->h_1_from_0);
  EXPECT_EQ(a->inlier_mask, b->inlier_mask);
}

TEST_P(VisionRobustMethodTest, FlagsTooFewMatches) {
  const SyntheticMatches m = MakeMatches(TrueHomography(), 3, 0.0, 0.0, 1);
  auto r = EstimateRobustHomography(m.rows, Options(GetParam()));
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->status, PairStatus::kTooFewMatches);
  EXPECT_FALSE(r->reason.empty());
  EXPECT_EQ(r->inlier_mask.size(), 3u);
}

// Matches with no common homography (every one a gross outlier): flagged, never usable.
TEST_P(VisionRobustMethodTest, FlagsRandomMatches) {
  const SyntheticMatches m = MakeMatches(TrueHomography(), 200, 1.0, 0.0, 9);
  auto r = EstimateRobustHomography(m.rows, Options(GetParam()));
  ASSERT_TRUE(r.has_value());
  EXPECT_FALSE(r->IsUsable());
  EXPECT_TRUE(r->status == PairStatus::kNoConsensus || r->status == PairStatus::kTooFewInliers)
      << ToString(r->status);
  EXPECT_FALSE(r->reason.empty());
}

TEST_P(VisionRobustMethodTest, FlagsNearIdentity) {
  Eigen::Matrix3d h = Eigen::Matrix3d::Identity();
  h(0, 2) = 0.1;  // a tenth of a pixel
  const SyntheticMatches m = MakeMatches(h, 200, 0.0, 0.0, 2);
  auto r = EstimateRobustHomography(m.rows, Options(GetParam()));
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->status, PairStatus::kNearIdentity) << r->reason;
  EXPECT_LT(r->max_corner_motion_px, 0.5);
  // The homography is still there for whoever wants it (a mosaic, a zoom check).
  EXPECT_LT(MaxGridError(r->h_1_from_0, h, kSize), 1e-6);
}

TEST_P(VisionRobustMethodTest, RejectsNonFiniteMatches) {
  SyntheticMatches m = MakeMatches(TrueHomography(), 50, 0.0, 0.0, 2);
  m.rows[10](2) = std::nan("");
  auto r = EstimateRobustHomography(m.rows, Options(GetParam()));
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, Errc::kNonFinite);
}

INSTANTIATE_TEST_SUITE_P(Methods, VisionRobustMethodTest,
                         ::testing::Values(RobustMethod::kLmeds, RobustMethod::kMagsac),
                         [](const auto& info) { return std::string(ToString(info.param)); });

TEST(VisionLmeds, CollinearMatchesAreDegenerate) {
  std::vector<Eigen::Vector4d> rows;
  for (int i = 0; i < 50; ++i) rows.emplace_back(10.0 * i, 5.0 * i + 3.0, 11.0 * i, 5.5 * i);
  auto r = EstimateRobustHomography(rows, Options(RobustMethod::kLmeds));
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->status, PairStatus::kDegenerate) << r->reason;
}

TEST(VisionLmeds, RejectsBadOptions) {
  const SyntheticMatches m = MakeMatches(TrueHomography(), 50, 0.0, 0.0, 2);
  RobustHomographyOptions o = Options(RobustMethod::kLmeds);
  o.lmeds_percentile = 1.0;
  EXPECT_EQ(EstimateRobustHomography(m.rows, o).error().code, Errc::kInvalidArgument);
  o = Options(RobustMethod::kLmeds);
  o.min_inliers = 3;
  EXPECT_EQ(EstimateRobustHomography(m.rows, o).error().code, Errc::kInvalidArgument);
  o = Options(RobustMethod::kMagsac);
  o.magsac_threshold_px = 0.0;
  EXPECT_EQ(EstimateRobustHomography(m.rows, o).error().code, Errc::kInvalidArgument);
}

// Hartley's sets: equal sizes (within one), north above south, west left of east in each half.
TEST(VisionQuadrantPartition, FourEqualSetsByPosition) {
  const SyntheticMatches m = MakeMatches(TrueHomography(), 101, 0.0, 0.0, 4);
  const auto q = QuadrantPartition(m.rows);
  size_t total = 0, smallest = m.rows.size(), largest = 0;
  for (const auto& s : q) {
    total += s.size();
    smallest = std::min(smallest, s.size());
    largest = std::max(largest, s.size());
  }
  EXPECT_EQ(total, m.rows.size());
  EXPECT_LE(largest - smallest, 1u);
  auto v = [&](int i) { return m.rows[static_cast<size_t>(i)](1); };
  auto u = [&](int i) { return m.rows[static_cast<size_t>(i)](0); };
  double max_north_v = 0.0, min_south_v = 1e9;
  for (int i : q[0]) max_north_v = std::max(max_north_v, v(i));
  for (int i : q[1]) max_north_v = std::max(max_north_v, v(i));
  for (int i : q[2]) min_south_v = std::min(min_south_v, v(i));
  for (int i : q[3]) min_south_v = std::min(min_south_v, v(i));
  EXPECT_LE(max_north_v, min_south_v);
  for (int half = 0; half < 2; ++half) {
    double max_west_u = 0.0, min_east_u = 1e9;
    for (int i : q[static_cast<size_t>(2 * half)]) max_west_u = std::max(max_west_u, u(i));
    for (int i : q[static_cast<size_t>(2 * half + 1)]) min_east_u = std::min(min_east_u, u(i));
    EXPECT_LE(max_west_u, min_east_u);
  }
}

// Rendered frames with moving objects over about 20% of each frame: the movers produce many
// matches that follow their own motion, and both methods exclude them from the inliers while
// still finding the camera's homography.
TEST(VisionRobustHomographyImages, MovingObjectsAreExcluded) {
  SceneOptions so;
  so.seed = 21;
  const FrameSpec base = DefaultSpec();
  const Eigen::Matrix3d k_inv = base.intrinsics.K().inverse();
  const std::vector<Eigen::Vector2d> centres{{170, 140}, {470, 150}, {320, 360}};
  const std::vector<Eigen::Vector3d> velocities{{0.0, 0.03, 0.0}, {0.03, 0.0, 0.0}, {-0.02, -0.02, 0.0}};
  for (size_t i = 0; i < centres.size(); ++i) {
    MovingObject m;
    m.direction = k_inv * centres[i].homogeneous();
    m.angular_velocity_rad = velocities[i];
    m.radius_rad = 0.102;
    m.texture_seed = 40 + i;
    so.movers.push_back(m);
  }
  auto renderer = FrameRenderer::Create(so);
  ASSERT_TRUE(renderer.has_value());
  FrameSpec a = base;
  FrameSpec b = base;
  b.frame_index = 1;
  b.angles = {5.0, 2.0, 0.0};
  a.noise_sigma = b.noise_sigma = 2.0;
  auto fa = renderer->Render(a);
  auto fb = renderer->Render(b);
  ASSERT_TRUE(fa && fb);
  EXPECT_GT(fa->truth.mover_fraction, 0.18);
  EXPECT_GT(fb->truth.mover_fraction, 0.15);

  FeatureOptions fo;
  fo.max_features = 2000;
  auto f0 = DetectFeatures(fa->grey, fo);
  auto f1 = DetectFeatures(fb->grey, fo);
  ASSERT_TRUE(f0 && f1);
  const Eigen::Matrix3d truth = InfiniteHomography(fa->truth, fb->truth);
  for (RobustMethod method : {RobustMethod::kLmeds, RobustMethod::kMagsac}) {
    RobustHomographyOptions o = Options(method);
    auto reg = RegisterPair(*f0, *f1, {}, o);
    ASSERT_TRUE(reg.has_value());
    const RobustHomography& r = reg->homography;
    ASSERT_TRUE(r.IsUsable()) << r.reason;
    int wrong = 0, wrong_kept = 0;
    for (size_t i = 0; i < reg->matches.size(); ++i) {
      if (TransferError(truth, reg->matches[i]) > 3.0) {
        ++wrong;
        wrong_kept += r.inlier_mask[i];
      }
    }
    EXPECT_GT(wrong, static_cast<int>(0.1 * static_cast<double>(reg->matches.size())))
        << "the movers should produce many outlier matches";
    EXPECT_EQ(wrong_kept, 0) << ToString(method);
    EXPECT_LT(MaxGridError(r.h_1_from_0, truth, kSize), 0.3) << ToString(method);
  }
}

// Frames looking in opposite directions share nothing: a clear verdict per pair, no crash.
TEST(VisionRobustHomographyImages, NoOverlapIsFlagged) {
  auto views = testing::RenderViewPair({180.0, 0.0, 0.0});
  ASSERT_TRUE(views.has_value());
  const Features* f0 = &views->f0;
  const Features* f1 = &views->f1;
  for (RobustMethod method : {RobustMethod::kLmeds, RobustMethod::kMagsac}) {
    auto reg = RegisterPair(*f0, *f1, {}, Options(method));
    ASSERT_TRUE(reg.has_value());
    EXPECT_FALSE(reg->homography.IsUsable()) << ToString(method);
    EXPECT_FALSE(reg->homography.reason.empty());
  }
}

// The same view twice (different sensor noise): the homography is the identity and the pair is
// flagged as carrying no motion.
TEST(VisionRobustHomographyImages, SameViewIsNearIdentity) {
  FrameSpec a = DefaultSpec();
  a.noise_sigma = 2.0;
  FrameSpec b = a;
  b.frame_index = 1;
  auto fa = SharedRenderer().Render(a);
  auto fb = SharedRenderer().Render(b);
  ASSERT_TRUE(fa && fb);
  FeatureOptions fo;
  fo.max_features = 1500;
  auto f0 = DetectFeatures(fa->grey, fo);
  auto f1 = DetectFeatures(fb->grey, fo);
  ASSERT_TRUE(f0 && f1);
  auto reg = RegisterPair(*f0, *f1, {}, Options(RobustMethod::kLmeds));
  ASSERT_TRUE(reg.has_value());
  EXPECT_EQ(reg->homography.status, PairStatus::kNearIdentity) << reg->homography.reason;
}

// The adaptive stop: with few outliers an all-inlier minimal set is drawn almost at once, so
// LMedS stops at lmeds_min_trials with the same answer as the full 500 draws; with half the
// matches wrong it needs more; with lmeds_confidence 0 it draws every one of lmeds_trials.
TEST(VisionLmeds, AdaptiveStopDrawsFewSetsOnlyWhenOutliersAreFew) {
  const Eigen::Matrix3d h = TrueHomography();
  RobustHomographyOptions o = Options(RobustMethod::kLmeds);
  const auto clean = MakeMatches(h, 400, 0.05, 0.0, 3);
  auto few = EstimateRobustHomography(clean.rows, o);
  ASSERT_TRUE(few.has_value());
  ASSERT_TRUE(few->IsUsable());
  EXPECT_EQ(few->trials, o.lmeds_min_trials);
  EXPECT_LT(MaxGridError(few->h_1_from_0, h, kSize), 1e-6);
  for (size_t i = 0; i < clean.rows.size(); ++i) EXPECT_EQ(few->inlier_mask[i], clean.is_inlier[i]) << i;

  const auto dirty = MakeMatches(h, 400, 0.45, 0.0, 4);
  auto many = EstimateRobustHomography(dirty.rows, o);
  ASSERT_TRUE(many.has_value());
  ASSERT_TRUE(many->IsUsable());
  // (1 - 0.55^4)^m < 1e-4 needs m >= 93 (the quadrants' fractions vary around 0.55).
  EXPECT_GT(many->trials, 60);
  EXPECT_LE(many->trials, o.lmeds_trials);
  EXPECT_LT(MaxGridError(many->h_1_from_0, h, kSize), 1e-6);

  o.lmeds_confidence = 0.0;
  auto all = EstimateRobustHomography(clean.rows, o);
  ASSERT_TRUE(all.has_value());
  EXPECT_EQ(all->trials, o.lmeds_trials);
  EXPECT_LT(MaxGridError(all->h_1_from_0, h, kSize), 1e-6);

  o.lmeds_confidence = 1.0;
  EXPECT_FALSE(EstimateRobustHomography(clean.rows, o).has_value());
}

}  // namespace
}  // namespace ptzcal::calib::vision
