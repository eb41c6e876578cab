#include "calib/geometry/chaining.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "calib/geometry/homography.h"
#include "calib/synthetic/synthetic_scene.h"
#include "tests/support/eigen_matchers.h"
#include "tests/unit/calib_geometry/test_util.h"

namespace ptzcal::calib {
namespace {

using ::testing::ElementsAre;
using ptzcal::testing::EigenNear;
using test::RotationHomography;

Eigen::Matrix3d DetOne(const Eigen::Matrix3d& h) { return h / std::cbrt(h.determinant()); }

// A panning strip: each view overlaps only its neighbours (30 deg steps, ~40 deg field of view).
struct Strip {
  Intrinsics k{800.0, 790.0, 1.0, 330.0, 250.0};
  std::vector<SyntheticView> views;
  SyntheticScene scene;
  explicit Strip(int n) {
    for (int i = 0; i < n; ++i)
      views.push_back({std::to_string(i), k,
                       OrientationFromPanTiltRollDeg({30.0 * i, 4.0 * (i % 2), 0.0}), {}});
    SyntheticSceneOptions o;
    o.points_per_view = 120;
    scene = MakeRotatingScene(views, o);
  }
  Eigen::Matrix3d TrueFrom(int ref, int j) const {
    return DetOne(k.K() * views[j].ref_from_cam.transpose() * views[ref].ref_from_cam *
                  k.K().inverse());
  }
};

TEST(ChainTransforms, NominalStripReachesImagesNotOverlappingTheReference) {
  const Strip strip(5);
  std::vector<ImagePairMatches> matches;
  for (int a = 0; a < 5; ++a)
    for (int b = a + 1; b < 5; ++b) {
      auto c = strip.scene.Correspondences(a, b);
      if (!c.empty()) matches.push_back({a, b, c});
    }
  // Views two steps apart (60 deg) must not overlap, or the test would not exercise chaining.
  ASSERT_TRUE(strip.scene.Correspondences(0, 2).empty());
  ChainOptions o;
  o.reference = 0;
  auto chain = ChainTransforms(5, matches, o);
  ASSERT_TRUE(chain.has_value()) << chain.error().ToString();
  EXPECT_EQ(chain->reference, 0);
  EXPECT_THAT(chain->order, ElementsAre(0, 1, 2, 3, 4));
  EXPECT_TRUE(chain->unreachable.empty());
  for (int j = 0; j < 5; ++j) {
    ASSERT_TRUE(chain->transforms[j].has_value());
    const Eigen::Matrix3d want = strip.TrueFrom(0, j);
    EXPECT_THAT(chain->transforms[j]->h_from_ref, EigenNear(want, 1e-9 * want.norm())) << j;
  }
  EXPECT_THAT(chain->transforms[4]->path, ElementsAre(0, 1, 2, 3, 4));
  EXPECT_THAT(chain->transforms[3]->linked_images, ElementsAre(2));
}

TEST(ChainTransforms, HartleyOrderingPicksTheMostMatchedReference) {
  // The middle view of a 3-view strip shares points with both others, so it has the most
  // matches and becomes J_0 when no reference is forced.
  const Strip strip(3);
  std::vector<ImagePairMatches> matches{{0, 1, strip.scene.Correspondences(0, 1)},
                                        {1, 2, strip.scene.Correspondences(1, 2)}};
  auto chain = ChainTransforms(3, matches);
  ASSERT_TRUE(chain.has_value());
  EXPECT_EQ(chain->reference, 1);
  EXPECT_EQ(chain->order.front(), 1);
  for (int j = 0; j < 3; ++j) {
    const Eigen::Matrix3d want = strip.TrueFrom(1, j);
    EXPECT_THAT(chain->transforms[j]->h_from_ref, EigenNear(want, 1e-9 * want.norm()));
  }
}

TEST(ChainTransforms, UsesMatchesWithEveryPlacedImage) {
  // View 2 shares only 3 points with view 0 and 3 with view 1: neither link alone fixes a
  // homography, together (carried back to the reference, Section 5.2) they do.
  const Intrinsics k{800.0, 800.0, 0.0, 320.0, 240.0};
  const std::vector<SyntheticView> views{
      {"a", k, Eigen::Matrix3d::Identity(), {}},
      {"b", k, OrientationFromPanTiltRollDeg({8.0, 0.0, 0.0}), {}},
      {"c", k, OrientationFromPanTiltRollDeg({4.0, 6.0, 0.0}), {}}};
  const SyntheticScene scene = MakeRotatingScene(views, {});
  auto c01 = scene.Correspondences(0, 1);
  auto c02 = scene.Correspondences(0, 2);
  auto c12 = scene.Correspondences(1, 2);
  ASSERT_GE(c02.size(), 40u);
  // Keep 3 well-spread matches per link: the first three of c02 and three far-off ones of c12.
  std::vector<Eigen::Vector4d> c02_few{c02[0], c02[c02.size() / 3], c02[2 * c02.size() / 3]};
  std::vector<Eigen::Vector4d> c12_few{c12[5], c12[c12.size() / 2 + 3], c12[c12.size() - 2]};
  std::vector<ImagePairMatches> matches{{0, 1, c01}, {2, 0, {}}, {1, 2, c12_few}};
  for (const auto& p : c02_few) matches[1].points.emplace_back(p(2), p(3), p(0), p(1));
  ChainOptions o;
  o.reference = 0;
  auto chain = ChainTransforms(3, matches, o);
  ASSERT_TRUE(chain.has_value());
  ASSERT_TRUE(chain->transforms[2].has_value()) << chain->unreachable_reasons.front();
  EXPECT_EQ(chain->transforms[2]->num_matches, 6);
  EXPECT_THAT(chain->transforms[2]->linked_images, ElementsAre(0, 1));
  const Eigen::Matrix3d want = DetOne(RotationHomography(k, views[2].ref_from_cam));
  EXPECT_THAT(chain->transforms[2]->h_from_ref, EigenNear(want, 1e-9 * want.norm()));
}

TEST(ChainTransforms, UnreachableImagesAreListed) {
  const Strip strip(3);
  std::vector<ImagePairMatches> matches{{0, 1, strip.scene.Correspondences(0, 1)}};
  ChainOptions o;
  o.reference = 0;
  auto chain = ChainTransforms(4, matches, o);
  ASSERT_TRUE(chain.has_value());
  EXPECT_THAT(chain->order, ElementsAre(0, 1));
  EXPECT_THAT(chain->unreachable, ::testing::UnorderedElementsAre(2, 3));
  EXPECT_FALSE(chain->transforms[2].has_value());
  EXPECT_EQ(chain->unreachable_reasons.size(), 2u);
}

TEST(ChainTransforms, Degenerate) {
  std::vector<ImagePairMatches> bad_index{{0, 5, {}}};
  EXPECT_EQ(ChainTransforms(3, bad_index).error().code, Errc::kInvalidArgument);
  std::vector<ImagePairMatches> self{{1, 1, {}}};
  EXPECT_EQ(ChainTransforms(3, self).error().code, Errc::kInvalidArgument);
  EXPECT_EQ(ChainTransforms(0, {}).error().code, Errc::kInvalidArgument);
  std::vector<ImagePairMatches> nan{{0, 1, {Eigen::Vector4d(1, 2, 3, std::nan(""))}}};
  EXPECT_EQ(ChainTransforms(2, nan).error().code, Errc::kNonFinite);
  ChainOptions o;
  o.reference = 7;
  EXPECT_EQ(ChainTransforms(2, {}, o).error().code, Errc::kInvalidArgument);
}

TEST(ChainHomographies, OrderingRuleAndComposition) {
  // Match counts 0-1: 10, 1-2: 50, 2-3: 40, 0-3: 5. Totals 15, 60, 90, 45: J_0 = 2; then the
  // image with most matches with {2} is 1 (50 > 40); with {2, 1}: 3 (40) before 0 (10); then 0,
  // reached through 1 (10 matches) rather than 3 (5).
  const Intrinsics k{700.0, 700.0, 0.0, 320.0, 240.0};
  std::vector<Eigen::Matrix3d> orient{OrientationFromPanTiltRollDeg({0, 0, 0}),
                                      OrientationFromPanTiltRollDeg({10, 2, 0}),
                                      OrientationFromPanTiltRollDeg({20, -3, 1}),
                                      OrientationFromPanTiltRollDeg({5, 12, 0})};
  auto h = [&](int to, int from) {
    return Eigen::Matrix3d(k.K() * orient[to].transpose() * orient[from] * k.K().inverse());
  };
  // Edges in both directions and with arbitrary scale, as callers may give them.
  std::vector<PairwiseHomography> edges{{0, 1, 3.0 * h(1, 0), 10, std::nullopt},
                                        {2, 1, h(1, 2), 50, std::nullopt},
                                        {2, 3, -2.0 * h(3, 2), 40, std::nullopt},
                                        {3, 0, h(0, 3), 5, std::nullopt}};
  auto chain = ChainHomographies(4, edges);
  ASSERT_TRUE(chain.has_value()) << chain.error().ToString();
  EXPECT_EQ(chain->reference, 2);
  EXPECT_THAT(chain->order, ElementsAre(2, 1, 3, 0));
  EXPECT_THAT(chain->transforms[0]->path, ElementsAre(2, 1, 0));
  EXPECT_THAT(chain->transforms[3]->path, ElementsAre(2, 3));
  for (int j = 0; j < 4; ++j) {
    const Eigen::Matrix3d want = DetOne(h(j, 2));
    EXPECT_THAT(chain->transforms[j]->h_from_ref, EigenNear(want, 1e-12 * want.norm())) << j;
    EXPECT_NEAR(chain->transforms[j]->h_from_ref.determinant(), 1.0, 1e-12);
  }
}

TEST(ChainHomographies, Degenerate) {
  std::vector<PairwiseHomography> singular{{0, 1, Eigen::Matrix3d::Zero(), 10, std::nullopt}};
  EXPECT_EQ(ChainHomographies(2, singular).error().code, Errc::kDegenerateInput);
  std::vector<PairwiseHomography> out_of_range{{0, 2, Eigen::Matrix3d::Identity(), 10, std::nullopt}};
  EXPECT_EQ(ChainHomographies(2, out_of_range).error().code, Errc::kInvalidArgument);
  auto chain = ChainHomographies(3, std::vector<PairwiseHomography>{
                                        {0, 1, Eigen::Matrix3d::Identity(), 10, std::nullopt}});
  ASSERT_TRUE(chain.has_value());
  EXPECT_THAT(chain->unreachable, ElementsAre(2));
}

}  // namespace
}  // namespace ptzcal::calib
