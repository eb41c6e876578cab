// Image self-calibration targets: zoom sequence, near-degenerate motion, textureless and non-overlapping
// frames.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <cstdio>
#include <utility>
#include <vector>

#include "calib/core/distortion_inverse.h"
#include "calib/imagecal/image_selfcal.h"
#include "calib/imagecal/synthetic_sets.h"

namespace ptzcal::calib {
namespace {

// One zoom setting of a square-pixel lens with radial distortion k1 of the poly model.
SyntheticZoomSetting PolyLens(double f, double cx, double cy, double k1,
                              std::vector<std::pair<double, double>> offsets_fov) {
  SyntheticZoomSetting s;
  s.intrinsics = Intrinsics::SquarePixels(f, cx, cy);
  s.distortion = Distortion::Identity(DistortionModel::kPoly);
  s.distortion.coeffs[0] = k1;
  s.offsets_fov = std::move(offsets_fov);
  return s;
}

TEST(ImageSelfCal, ZoomSequenceGivesEachFocalLengthWithinOnePercent) {
  SyntheticSetOptions so;
  so.noise_sigma = 2.0;
  so.seed = 31;
  const double focals[] = {800.0, 1200.0, 2000.0};
  for (double f : focals) {
    so.settings.push_back(PolyLens(f, 324.0, 236.0, -0.1, {{0.0, 0.0}, {0.4, 0.0}, {-0.4, 0.0}, {0.0, 0.4}, {0.0, -0.4}}));
  }
  auto set = RenderSyntheticSet(so);
  ASSERT_TRUE(set.has_value()) << set.error().message;
  ASSERT_EQ(set->frames.size(), 15u);
  auto r = SelfCalibrateFromImages(set->frames, ImageSelfCalOptions{});
  ASSERT_TRUE(r.has_value()) << r.error().message;
  ASSERT_TRUE(r->result.ok) << r->result.error;
  ASSERT_TRUE(r->bundle.has_value());
  ASSERT_EQ(r->bundle->intrinsics.size(), 3u);
  ASSERT_EQ(r->result.frames.size(), 15u);
  for (size_t k = 0; k < r->result.frames.size(); ++k) {
    const int g = set->frames[r->bundle_frames[k]].zoom_group;
    const double err = std::abs(r->result.frames[k].intrinsics.fx / focals[g] - 1.0);
    if (k % 5 == 0)
      std::printf("zoom group %d: focal %.2f (true %.0f), error %.4f%%\n", g, r->result.frames[k].intrinsics.fx, focals[g], 100 * err);
    EXPECT_LT(err, 0.01) << "group " << g;
  }
}

// Features detected beforehand (as the daemon does while its head moves on) give exactly the
// result of detecting them in the solve; features of another image would not, so they are used.
TEST(ImageSelfCal, FeaturesDetectedBeforehandGiveTheSameResult) {
  SyntheticSetOptions so;
  so.image_size = {480, 360};
  so.noise_sigma = 1.0;
  so.seed = 37;
  so.settings = {PolyLens(620.0, 243.0, 178.0, -0.08, {{0.0, 0.0}, {0.35, 0.0}, {-0.35, 0.0}, {0.0, 0.35}, {0.0, -0.35}})};
  auto set = RenderSyntheticSet(so);
  ASSERT_TRUE(set.has_value()) << set.error().message;
  const ImageSelfCalOptions options;
  auto detected_here = SelfCalibrateFromImages(set->frames, options);
  ASSERT_TRUE(detected_here.has_value()) << detected_here.error().message;
  ASSERT_TRUE(detected_here->result.ok) << detected_here->result.error;

  std::vector<ImageFrame> given = set->frames;
  for (ImageFrame& f : given) {
    auto feats = vision::DetectFeatures(f.grey, options.features);
    ASSERT_TRUE(feats.has_value());
    f.features = std::make_shared<const vision::Features>(std::move(*feats));
  }
  auto r = SelfCalibrateFromImages(given, options);
  ASSERT_TRUE(r.has_value()) << r.error().message;
  ASSERT_TRUE(r->result.ok) << r->result.error;
  ASSERT_EQ(r->result.frames.size(), detected_here->result.frames.size());
  // Equal up to the bundle's summation order across threads.
  const auto same = [](double a, double b) { return std::abs(a - b) <= 1e-9 * std::max(1.0, std::abs(b)); };
  for (size_t k = 0; k < r->result.frames.size(); ++k) {
    EXPECT_PRED2(same, r->result.frames[k].intrinsics.fx, detected_here->result.frames[k].intrinsics.fx) << k;
    EXPECT_PRED2(same, r->result.frames[k].intrinsics.cx, detected_here->result.frames[k].intrinsics.cx) << k;
    EXPECT_PRED2(same, r->result.frames[k].intrinsics.cy, detected_here->result.frames[k].intrinsics.cy) << k;
  }
  EXPECT_LT(std::abs(r->result.frames[0].intrinsics.fx / 620.0 - 1.0), 0.01);

  // The features are taken as given: those of the second frame handed to the first give another
  // (here a failed or different) solve, so the given ones are not silently re-detected.
  std::vector<ImageFrame> swapped = given;
  swapped[0].features = given[1].features;
  auto w = SelfCalibrateFromImages(swapped, options);
  const bool unchanged = w.has_value() && w->result.ok &&
                         same(w->result.frames[0].intrinsics.fx, detected_here->result.frames[0].intrinsics.fx);
  EXPECT_FALSE(unchanged);
}

TEST(ImageSelfCal, NearPureZoomGivesTheRatioAndSaysTheFocalIsPoorlyDetermined) {
  SyntheticSetOptions so;
  so.noise_sigma = 2.0;
  so.seed = 41;
  // Offsets of 0.3 degrees: at f = 1000 the field of view is 35.5 x 27 degrees.
  SyntheticZoomSetting wide, tele;
  wide.intrinsics = Intrinsics::SquarePixels(1000.0, 320.0, 240.0);
  tele.intrinsics = Intrinsics::SquarePixels(2000.0, 320.0, 240.0);
  // Each frame differs from the reference by the zoom factor and a 0.3 degree pan or tilt only.
  wide.offsets_fov = {{0.0, 0.0}};
  tele.offsets_fov = {{0.3 / 18.18, 0.0}, {0.0, -0.3 / 13.69}};
  so.settings = {wide, tele};
  auto set = RenderSyntheticSet(so);
  ASSERT_TRUE(set.has_value()) << set.error().message;
  ImageSelfCalOptions options;
  options.solve.distortion = DistortionModel::kNone;
  auto r = SelfCalibrateFromImages(set->frames, options);
  ASSERT_TRUE(r.has_value()) << r.error().message;
  ASSERT_TRUE(r->result.ok) << r->result.error;
  ASSERT_EQ(r->result.frames.size(), 3u);
  const double ratio = r->result.frames[1].focal_ratio;
  std::printf("ratio %.5f (true 2), f0 %.1f, method %s\n", ratio, r->result.frames[0].intrinsics.fx, r->result.method.c_str());
  EXPECT_LT(std::abs(ratio / 2.0 - 1.0), 0.005);
  EXPECT_NEAR(r->result.frames[2].focal_ratio, 2.0, 0.01);
  // Poorly determined: reported unobservable, or a standard deviation over 1% of it (twice the
  // 0.5% the acceptance asks of a well-posed set, so no user would take it for calibrated).
  bool unobservable = false;
  for (const std::string& u : r->result.unobservable) unobservable |= (u == "focal" || u == "fx");
  const auto& sd = r->result.frames[0].stddev;
  const bool large_sd = sd && sd->fx && *sd->fx > 0.01 * r->result.frames[0].intrinsics.fx;
  std::printf("focal stddev %s\n", (sd && sd->fx) ? std::to_string(*sd->fx).c_str() : "none (unobservable)");
  EXPECT_TRUE(unobservable || large_sd);
}

TEST(ImageSelfCal, TexturelessFramesGiveAClearErrorPerPair) {
  std::vector<ImageFrame> frames(2);
  frames[0] = {"grey0.png", cv::Mat(480, 640, CV_8UC1, cv::Scalar(128)), {}, {}, 0, nullptr};
  frames[1] = {"grey1.png", cv::Mat(480, 640, CV_8UC1, cv::Scalar(128)), {}, {}, 0, nullptr};
  auto r = SelfCalibrateFromImages(frames, ImageSelfCalOptions{});
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, Errc::kDegenerateMotion);
  EXPECT_NE(r.error().message.find("grey0.png-grey1.png"), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find("textureless"), std::string::npos) << r.error().message;
}

TEST(ImageSelfCal, FramesWithoutOverlapGiveAClearErrorPerPair) {
  SyntheticSetOptions so;
  SyntheticZoomSetting s;
  s.intrinsics = Intrinsics::SquarePixels(800.0, 320.0, 240.0);
  s.offsets_fov = {{0.0, 0.0}, {2.5, 0.0}, {-2.5, 0.0}};  // 2.5 fields of view apart
  so.settings = {s};
  so.noise_sigma = 2.0;
  auto set = RenderSyntheticSet(so);
  ASSERT_TRUE(set.has_value()) << set.error().message;
  auto r = SelfCalibrateFromImages(set->frames, ImageSelfCalOptions{});
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, Errc::kDegenerateMotion);
  std::printf("%s\n", r.error().message.c_str());
  EXPECT_NE(r.error().message.find("frame0.png-frame1.png"), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find("frame0.png-frame2.png"), std::string::npos) << r.error().message;
}

// Where the scene point at `pixel` of frame a appears in frame b, from the renderer's truth.
Eigen::Vector2d TrueTransfer(const vision::FrameGroundTruth& a, const vision::FrameGroundTruth& b,
                             const Eigen::Vector2d& pixel) {
  auto undistorted = UndistortPixel(a.intrinsics, a.distortion, pixel);
  EXPECT_TRUE(undistorted.has_value());
  const Eigen::Vector3d ray = a.ref_from_cam * a.intrinsics.K().inverse() * undistorted->point.homogeneous();
  const Eigen::Vector3d x = b.intrinsics.K() * (b.ref_from_cam.transpose() * ray);
  return DistortPixel(b.intrinsics, b.distortion, x.hnormalized());
}

// RMS per coordinate, px, of how far each match row's second point is from the true transfer of
// its first.
double MatchErrorRms(const io::MatchProblem& p, const SyntheticSet& set) {
  double sum = 0.0;
  int n = 0;
  for (const io::MatchPair& pair : p.pairs) {
    const int a = p.FrameIndex(pair.from), b = p.FrameIndex(pair.to);
    for (const Eigen::Vector4d& row : pair.points) {
      sum += (row.tail<2>() - TrueTransfer(set.truth[a], set.truth[b], row.head<2>())).squaredNorm();
      n += 2;
    }
  }
  return n > 0 ? std::sqrt(sum / n) : 0.0;
}

TEST(ImageSelfCal, RefinedMatchesAreCloserToTheTruthAndSoIsTheFocalLength) {
  // A 720x540 render unlike the mock's default lens (f 1150 px, barrel distortion, principal
  // point off centre, sensor noise 1.5): the refined matches miss the true transfer by much less
  // than the detected ones, nearly every observation is re-measured, and the focal length is
  // closer to the truth.
  SyntheticSetOptions so;
  so.image_size = {720, 540};
  so.noise_sigma = 1.5;
  so.seed = 77;
  const SyntheticZoomSetting s = PolyLens(1150.0, 371.0, 256.0, -0.12, GridOffsets(0.45, 0.4));
  so.settings = {s};
  auto set = RenderSyntheticSet(so);
  ASSERT_TRUE(set.has_value()) << set.error().message;
  ImageSelfCalOptions detected;
  detected.refine_matches = false;
  auto d = SelfCalibrateFromImages(set->frames, detected);
  auto r = SelfCalibrateFromImages(set->frames, ImageSelfCalOptions{});
  ASSERT_TRUE(d.has_value() && r.has_value());
  ASSERT_TRUE(d->result.ok && r->result.ok);
  ASSERT_TRUE(d->bundle && r->bundle);
  EXPECT_EQ(d->refined_observations, 0);
  EXPECT_GT(r->refined_observations, 9 * r->unrefined_observations);
  const double rms_detected = MatchErrorRms(d->problem, *set), rms_refined = MatchErrorRms(r->problem, *set);
  const double err_detected = d->bundle->intrinsics[0].fx - s.intrinsics.fx;
  const double err_refined = r->bundle->intrinsics[0].fx - s.intrinsics.fx;
  std::printf("match rows vs the true transfer: %.4f px RMS detected, %.4f refined (%d refined, %d refused); "
              "focal error %+.4f px detected, %+.4f refined\n",
              rms_detected, rms_refined, r->refined_observations, r->unrefined_observations, err_detected, err_refined);
  EXPECT_LT(rms_refined, 0.5 * rms_detected);
  EXPECT_LT(std::abs(err_refined), std::abs(err_detected));
  // The refined solve is the same pipeline on the refined matches: every frame kept.
  EXPECT_EQ(r->result.frames.size(), set->frames.size());
}

TEST(ImageSelfCal, RejectsMismatchedInput) {
  std::vector<ImageFrame> one(1);
  one[0].grey = cv::Mat(48, 64, CV_8UC1, cv::Scalar(0));
  EXPECT_EQ(SelfCalibrateFromImages(one, {}).error().code, Errc::kInvalidArgument);
  std::vector<ImageFrame> two(2);
  two[0].grey = cv::Mat(48, 64, CV_8UC1, cv::Scalar(0));
  two[1].grey = cv::Mat(40, 64, CV_8UC1, cv::Scalar(0));
  EXPECT_EQ(SelfCalibrateFromImages(two, {}).error().code, Errc::kInvalidArgument);
}

}  // namespace
}  // namespace ptzcal::calib
