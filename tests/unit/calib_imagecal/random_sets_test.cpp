// Image self-calibration targets: 10 random 640x480 sets of 9 frames, with and without moving objects.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "calib/core/rotation.h"
#include "calib/imagecal/image_selfcal.h"
#include "tests/unit/calib_imagecal/acceptance_util.h"

namespace ptzcal::calib {
namespace {

using testing_imagecal::DistortionCurveErrorPx;
using testing_imagecal::DrawRandomSet;

double AngleDiffDeg(double a, double b) { return std::remainder(a - b, 360.0); }

void RunRandomSets(double mover_fraction, double focal_tol, bool check_all, bool check_sigma, uint64_t rng_seed) {
  std::mt19937_64 rng(rng_seed);
  for (int set = 0; set < 10; ++set) {
    SCOPED_TRACE("set " + std::to_string(set));
    auto draw = DrawRandomSet(rng, 100 + set);
    draw.options.mover_fraction = mover_fraction;
    auto rendered = RenderSyntheticSet(draw.options);
    ASSERT_TRUE(rendered.has_value()) << rendered.error().message;
    if (mover_fraction > 0) {
      for (const auto& t : rendered->truth) ASSERT_GE(t.mover_fraction, mover_fraction);
    }
    ImageSelfCalOptions options;
    options.solve.distortion = DistortionModel::kPoly;
    // With moving objects, the orientation vote (documented in docs/imagecal.md) is switched on.
    if (mover_fraction > 0) options.vote_tolerance_deg = 1.0;
    auto r = SelfCalibrateFromImages(rendered->frames, options);
    ASSERT_TRUE(r.has_value()) << r.error().message;
    ASSERT_TRUE(r->result.ok && r->result.converged) << r->result.error;
    ASSERT_TRUE(r->bundle.has_value());
    std::string left_out;
    for (const auto& l : r->result.left_out) left_out += l.id + ": " + l.reason + "\n";
    ASSERT_EQ(r->bundle_frames.size(), 9u) << left_out;
    const RotatingBundleResult& bundle = *r->bundle;
    const SyntheticZoomSetting& s = draw.options.settings[0];
    const Intrinsics& k = bundle.intrinsics[0];
    const double focal_err = std::abs(k.fx / s.intrinsics.fx - 1.0);
    const double pp_err = std::hypot(k.cx - s.intrinsics.cx, k.cy - s.intrinsics.cy);
    const double curve_err = DistortionCurveErrorPx(s.intrinsics, s.distortion, k, bundle.distortion[0], {640, 480});
    double angle_err = 0.0;
    // Orientations relative to the reference (the gauge), compared as pan and tilt of
    // ref_from_cam; truth is relative to its own reference, which is frame 0 at (0, 0).
    for (size_t b = 0; b < r->bundle_frames.size(); ++b) {
      const auto& truth = rendered->truth[r->bundle_frames[b]].angles;
      const auto& est = bundle.frames[b].angles;
      angle_err = std::max({angle_err, std::abs(AngleDiffDeg(est.pan_deg, truth.pan_deg)),
                            std::abs(AngleDiffDeg(est.tilt_deg, truth.tilt_deg))});
    }
    const auto& sd = bundle.stddev.empty() ? IntrinsicsStddev{} : bundle.stddev[0];
    std::printf("set %d f=%.1f k1=%.3f: focal err %.4f%%, pp err (%.2f, %.2f) px (sd %.2f, %.2f), curve err %.3f px, "
                "angle err %.4f deg\n",
                set, s.intrinsics.fx, s.distortion.coeffs[0], 100 * focal_err, k.cx - s.intrinsics.cx,
                k.cy - s.intrinsics.cy, sd.cx.value_or(-1), sd.cy.value_or(-1), curve_err, angle_err);
    EXPECT_LT(focal_err, focal_tol);
    if (!check_all) continue;
    EXPECT_LT(pp_err, 5.0);
    ASSERT_FALSE(bundle.stddev.empty());
    ASSERT_TRUE(bundle.stddev[0].cx.has_value() && bundle.stddev[0].cy.has_value());
    if (check_sigma) {
      EXPECT_LT(std::abs(k.cx - s.intrinsics.cx), 3.0 * *bundle.stddev[0].cx);
      EXPECT_LT(std::abs(k.cy - s.intrinsics.cy), 3.0 * *bundle.stddev[0].cy);
    }
    EXPECT_LT(curve_err, 0.5);
    EXPECT_LT(angle_err, 0.05);
  }
}

// The principal point within three of its reported standard deviations holds only because
// DetectFeatures removes OpenCV's +0.25 px SIFT keypoint offset (features.h): left in, it shifts
// the principal point by 0.25 px against standard deviations of 0.03-0.1 px.
TEST(ImageSelfCalRandomSets, TenSetsMeetFocalPrincipalPointDistortionAndAngleTargets) {
  RunRandomSets(0.0, 0.005, true, true, 20261212);
}

TEST(ImageSelfCalRandomSets, TenSetsWithTwentyPercentMoversMeetFocalTarget) {
  RunRandomSets(0.2, 0.01, false, false, 20261213);
}

}  // namespace
}  // namespace ptzcal::calib
