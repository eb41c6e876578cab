// Synthetic recalibration jobs for the head model (calib/head/head_model.h): a head with a given
// geometry takes a ring of poses at each of several zoom settings, the scene's rays are observed
// wherever they land inside an image, and the head reports its quantised encoder readings. Shared
// by the tests and the Monte Carlo bench (bench/calib_head) so that both run the same experiment.
#pragma once

#include <cstdint>
#include <vector>

#include "calib/bundle/rotating_bundle.h"
#include "calib/head/head_model.h"

namespace ptzcal::calib {

struct HeadSceneSetting {
  BundleZoomGroup lens;  // true intrinsics and distortion
  // The poses: every (pan, tilt) of the grid, in reported degrees, offset by the centre.
  std::vector<double> pans_deg{-1.0, 0.0, 1.0};
  std::vector<double> tilts_deg{-1.0, 0.0, 1.0};
  double centre_pan_deg = 0.0;
  double centre_tilt_deg = 0.0;
};

struct HeadSceneOptions {
  ImageSize image_size{640, 480};
  HeadGeometry head;                       // the truth
  std::vector<HeadSceneSetting> settings;  // one zoom group each
  int points_per_view = 60;                // pixels drawn per view and back-projected
  double pixel_sigma = 0.3;                // noise on every observed coordinate
  double step_deg = 0.01;                  // encoder quantisation (0: exact readings)
  // Each frame's true reading is its grid pose plus U(-jitter, jitter) on each axis, so that the
  // quantisation errors of frames sharing a grid angle (and of repeated runs) are independent.
  double reading_jitter_deg = 0.05;
  uint64_t seed = 1;
};

struct HeadScene {
  RotatingBundleProblem problem;           // noisy observations, quantised reported angles,
                                           // initial values = the truth (callers perturb them)
  HeadGeometry head;                       // the truth
  std::vector<Intrinsics> intrinsics;      // the truth per setting
  std::vector<Eigen::Vector2d> readings_deg;  // the true (unquantised) readings per frame
};

// Rays are the same for all settings, so the settings are linked through shared points as well as
// through the head. Errors: kInvalidArgument (no setting, an empty grid), kDegenerateInput (a frame
// that sees fewer than 8 points).
Result<HeadScene> MakeHeadScene(const HeadSceneOptions& options);

}  // namespace ptzcal::calib
