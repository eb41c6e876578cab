// The image pipeline on renders with the difficulties of real sets (calib/imagecal/synthetic_sets.h):
// parallax from a camera centre off the rotation centre in a scene at 3-50 m, and movers, exposure
// steps and a large textureless sky. Cameras unlike the mock's default (640x480, 700 px).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>
#include <cstdio>
#include <string>

#include "calib/imagecal/image_selfcal.h"
#include "calib/imagecal/synthetic_sets.h"

namespace ptzcal::calib {
namespace {

struct Outcome {
  double focal_err = 0.0;  // relative
  double cx_err = 0.0, cy_err = 0.0, cx_sd = 0.0, cy_sd = 0.0;
  size_t frames = 0;
  double mean_sky_fraction = 0.0, mean_mover_fraction = 0.0;
};

Outcome Solve(const SyntheticSetOptions& set_options, const ImageSelfCalOptions& options) {
  Outcome o;
  auto rendered = RenderSyntheticSet(set_options);
  EXPECT_TRUE(rendered.has_value()) << rendered.error().message;
  if (!rendered) return o;
  for (size_t k = 0; k < rendered->truth.size(); ++k) {
    const auto& t = rendered->truth[k];
    o.mean_sky_fraction += t.sky_fraction / static_cast<double>(rendered->truth.size());
    o.mean_mover_fraction += t.mover_fraction / static_cast<double>(rendered->truth.size());
    std::printf("frame %zu: planes %.2f movers %.2f sky %.2f ev %+.1f vignetting %.2f\n", k, t.plane_fraction,
                t.mover_fraction, t.sky_fraction, t.exposure_ev, t.vignetting);
  }
  auto r = SelfCalibrateFromImages(rendered->frames, options);
  EXPECT_TRUE(r.has_value()) << r.error().message;
  if (!r) return o;
  EXPECT_TRUE(r->result.ok && r->result.converged) << r->result.error;
  for (const std::string& w : r->result.warnings) std::printf("warning: %s\n", w.c_str());
  EXPECT_TRUE(r->bundle.has_value());
  if (!r->bundle) return o;
  const Intrinsics& truth = set_options.settings[0].intrinsics;
  const Intrinsics& k = r->bundle->intrinsics[0];
  o.frames = r->bundle_frames.size();
  o.focal_err = k.fx / truth.fx - 1.0;
  o.cx_err = k.cx - truth.cx;
  o.cy_err = k.cy - truth.cy;
  if (!r->bundle->stddev.empty()) {
    o.cx_sd = r->bundle->stddev[0].cx.value_or(0.0);
    o.cy_sd = r->bundle->stddev[0].cy.value_or(0.0);
  }
  std::printf("focal %.2f (truth %.2f, err %+.3f%%), pp err (%+.2f, %+.2f) px, sd (%.2f, %.2f) px, %zu frames, "
              "%d tracks\n",
              k.fx, truth.fx, 100.0 * o.focal_err, o.cx_err, o.cy_err, o.cx_sd, o.cy_sd, o.frames, r->num_tracks);
  return o;
}

// 800x600 at 1100 px, principal point 12 px off centre, k1 -0.15 of model (6); a backdrop at 50 m
// and 14 planes at 3-25 m; the camera centre 5 cm off the rotation centre (mostly forward, as
// a lens in front of the tilt axis).
// A lateral centre offset o seen against surfaces at depth D is, to first order, a principal point
// shifted by -f o / D, and the forward part a focal length scaled by 1 + o_z / D: the bundle's
// parallax terms (docs/bundle.md) are what make this set solvable (measured without them: focal
// -2.5%, principal point (+4.7, +7.4) px against reported sds of (0.39, 0.44) px).
TEST(ImageSelfCalDifficultSets, ParallaxFromAnOffsetCentreInASceneAtThreeToFiftyMetres) {
  SyntheticSetOptions so;
  so.image_size = {800, 600};
  SyntheticZoomSetting s;
  s.intrinsics = Intrinsics::SquarePixels(1100.0, 400.0 + 9.6, 300.0 - 7.2);
  s.distortion = Distortion::Identity(DistortionModel::kPoly);
  s.distortion.coeffs[0] = -0.15;
  s.offsets_fov = GridOffsets(0.45, 0.45);
  so.settings = {s};
  so.noise_sigma = 1.5;
  so.seed = 41;
  so.depth.near_m = 3.0;
  so.depth.far_m = 50.0;
  so.centre_offset_m = Eigen::Vector3d(0.01, -0.02, 0.045);
  ASSERT_NEAR(so.centre_offset_m.norm(), 0.05, 0.001);
  const Outcome o = Solve(so, ImageSelfCalOptions{});
  EXPECT_EQ(o.frames, 9u);
  EXPECT_LT(std::abs(o.focal_err), 0.01);
  ASSERT_GT(o.cx_sd, 0.0);
  ASSERT_GT(o.cy_sd, 0.0);
  EXPECT_LT(std::abs(o.cx_err), 3.0 * o.cx_sd);
  EXPECT_LT(std::abs(o.cy_err), 3.0 * o.cy_sd);
}

// 960x540 at 760 px; one mover on every frame (20% of it, seen elsewhere in other frames), five
// independent movers, exposure steps of +-1 EV and vignetting changing between frames, and a
// flat sky over 40% of the set.
TEST(ImageSelfCalDifficultSets, MoversExposureStepsAndAFortyPercentSky) {
  SyntheticSetOptions so;
  so.image_size = {960, 540};
  SyntheticZoomSetting s;
  s.intrinsics = Intrinsics::SquarePixels(760.0, 480.0 - 6.0, 270.0 + 4.0);
  s.distortion = Distortion::Identity(DistortionModel::kPoly);
  s.distortion.coeffs[0] = -0.05;
  s.offsets_fov = GridOffsets(0.4, 0.4);
  so.settings = {s};
  so.noise_sigma = 1.5;
  so.seed = 43;
  so.independent_movers.count = 8;
  so.independent_movers.radius_fov = {0.05, 0.1};
  // Asked a little above 40%: the movers hide part of the sky.
  so.sky_fraction = 0.44;
  so.exposure_ev = {0.0, 1.0, -1.0};
  so.vignetting = {0.0, 0.35, 0.15, 0.25};
  ImageSelfCalOptions options;
  options.vote_tolerance_deg = 1.0;
  const Outcome o = Solve(so, options);
  EXPECT_GE(o.mean_sky_fraction, 0.40);
  EXPECT_GE(o.mean_mover_fraction, 0.05);
  EXPECT_EQ(o.frames, 9u);
  EXPECT_LT(std::abs(o.focal_err), 0.01);
}

// Hardware angles that disagree with the images get a warning naming the frame, and correct
// ones none: a sign-flipped pan, a tilt in radians, and the angles of two frames swapped.
TEST(ImageSelfCalHardwareAngles, DisagreeingAnglesAreNamedFrameByFrame) {
  SyntheticSetOptions so;
  so.image_size = {560, 420};
  SyntheticZoomSetting s;
  s.intrinsics = Intrinsics::SquarePixels(900.0, 282.0, 206.0);
  s.offsets_fov = GridOffsets(0.4, 0.4);
  so.settings = {s};
  so.noise_sigma = 1.0;
  so.seed = 47;
  auto set = RenderSyntheticSet(so);
  ASSERT_TRUE(set.has_value()) << set.error().message;
  // The head's reference pose is not at pan 0: hardware angles are absolute, the truth relative
  // to the reference. (Pan only: the renders put the reference at tilt 0, and a head at another
  // tilt would not see these views at tilt0 + t, as tilt turns about an axis that pans.)
  const double pan0 = 30.0, tilt0 = 0.0;
  std::vector<ImageFrame> frames = set->frames;
  for (size_t k = 0; k < frames.size(); ++k) {
    frames[k].pan_deg = pan0 + set->truth[k].angles.pan_deg;
    frames[k].tilt_deg = tilt0 + set->truth[k].angles.tilt_deg;
  }
  auto hardware_warnings = [](const ImageSelfCalResult& r) {
    std::vector<std::string> out;
    for (const std::string& w : r.result.warnings)
      if (w.find("hardware") != std::string::npos) out.push_back(w);
    return out;
  };
  {
    auto clean = SelfCalibrateFromImages(frames, ImageSelfCalOptions{});
    ASSERT_TRUE(clean.has_value()) << clean.error().message;
    ASSERT_TRUE(clean->result.ok) << clean->result.error;
    EXPECT_TRUE(hardware_warnings(*clean).empty());
    ASSERT_TRUE(clean->bundle.has_value());
    EXPECT_LT(std::abs(clean->bundle->intrinsics[0].fx / s.intrinsics.fx - 1.0), 0.005);
  }
  // Without priors (the CLI's default) and with the daemon's priors on the angles.
  for (const bool priors : {false, true}) {
    SCOPED_TRACE(priors ? "with angle priors" : "without angle priors");
    ImageSelfCalOptions options;
    if (priors) options.solve.prior_sigma_deg = 0.5;

    std::vector<ImageFrame> bad = frames;
    // Frame 3 has pan offset 0.4 fov (about 17.4 deg): its pan reported with the sign flipped.
    ASSERT_GT(std::abs(set->truth[3].angles.pan_deg), 10.0);
    bad[3].pan_deg = pan0 - set->truth[3].angles.pan_deg;
    // Frame 7 has tilt 0.4 fov (about 11.9 deg), reported in radians.
    ASSERT_GT(std::abs(set->truth[7].angles.tilt_deg), 10.0);
    bad[7].tilt_deg = tilt0 + set->truth[7].angles.tilt_deg * std::numbers::pi / 180.0;
    // Frames 1 and 8 (opposite corners) carry each other's angles.
    std::swap(bad[1].pan_deg, bad[8].pan_deg);
    std::swap(bad[1].tilt_deg, bad[8].tilt_deg);
    auto r = SelfCalibrateFromImages(bad, options);
    ASSERT_TRUE(r.has_value()) << r.error().message;
    ASSERT_TRUE(r->result.ok) << r->result.error;
    const std::vector<std::string> w = hardware_warnings(*r);
    for (const std::string& line : w) std::printf("%s\n", line.c_str());
    auto named = [&](const std::string& id, const std::string& what) {
      return std::any_of(w.begin(), w.end(), [&](const std::string& line) {
        return line.find("frame \"" + id + "\": hardware " + what) != std::string::npos;
      });
    };
    EXPECT_TRUE(named(frames[3].id, "pan_deg"));
    EXPECT_TRUE(named(frames[7].id, "tilt_deg"));
    EXPECT_TRUE(named(frames[1].id, "pan_deg") && named(frames[1].id, "tilt_deg"));
    EXPECT_TRUE(named(frames[8].id, "pan_deg") && named(frames[8].id, "tilt_deg"));
    // No other frame is named.
    for (size_t k : {0u, 2u, 4u, 5u, 6u}) {
      EXPECT_FALSE(named(frames[k].id, "pan_deg")) << frames[k].id;
      EXPECT_FALSE(named(frames[k].id, "tilt_deg")) << frames[k].id;
    }
    // The images, not the wrong angles, decide the solution.
    ASSERT_TRUE(r->bundle.has_value());
    std::printf("focal error with the wrong angles: %.3f%%\n", 100.0 * (r->bundle->intrinsics[0].fx / s.intrinsics.fx - 1.0));
    EXPECT_LT(std::abs(r->bundle->intrinsics[0].fx / s.intrinsics.fx - 1.0), 0.005);
  }
}

}  // namespace
}  // namespace ptzcal::calib
