// Self-calibration from images (issue 4, item 5): frames of a camera rotating about its centre
// (pan-tilt, possibly at several zoom settings) in, intrinsics and distortion per zoom setting and
// an orientation per frame out, with their standard deviations. The pipeline is the one of
// Hartley, "Self-calibration of stationary cameras": point matches between overlapping images
// (Section 9: features, two-way matching, LMedS with quadrant sampling or MAGSAC++), transforms
// chained across the images (Section 5.2), a closed-form start (Kim & Hong eqs 12-15 on each pair
// with the reference, for the focal lengths; the chained homographies for the rotations), and the
// maximum-likelihood bundle over everything (Section 8, calib/bundle), with the hardware's angles
// as priors when they are known.
#pragma once

#include <opencv2/core/mat.hpp>

#include <atomic>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "calib/bundle/rotating_bundle.h"
#include "calib/core/camera_model.h"
#include "calib/core/distortion.h"
#include "calib/core/error.h"
#include "calib/vision/features.h"
#include "calib/vision/robust_homography.h"

namespace ptzcal::calib {

struct ImageFrame {
  std::string id;
  cv::Mat grey;  // CV_8UC1 (CV_8UC3 is converted)
  std::optional<double> pan_deg;   // hardware-reported, rotation.h convention
  std::optional<double> tilt_deg;
  int zoom_group = 0;  // frames at the same zoom setting share a group (0 .. groups-1)
};

struct ImageSelfCalOptions {
  vision::FeatureOptions features{vision::DetectorType::kSift, 2000, 0.0005};
  vision::MatchOptions match;
  vision::RobustHomographyOptions robust;
  // Two-stage matching of every pair: the coarse_features strongest features of the two frames
  // by brute force, a robust homography from them, then all features within guided_radius_px of
  // where it puts them (vision::MatchFeaturesGuided). 0 matches every feature by brute force,
  // as does the orientation vote below (moving objects can dominate the coarse subset).
  int coarse_features = 500;
  double guided_radius_px = 10.0;
  // Threads for detection, pair registration and the bundle; 0: one per core. The result does
  // not depend on it beyond the bundle's rounding (Ceres sums per thread).
  int num_threads = 0;
  // Pairs other than those with the reference are registered when the images are predicted to
  // overlap by at least this fraction (from the first estimates of focal length and rotation).
  double min_predicted_overlap = 0.2;
  // Such a pair, between two frames already placed through the reference, is rejected when its
  // homography misses the one predicted by their orientations by more than this (median over its
  // inliers): a moving object seen in both frames is a second, coherent homography.
  // 0 (default) disables this check; the orientation vote below supersedes it.
  double max_chain_disagreement_px = 0.0;
  // Orientation vote between all registrations against moving objects (see image_selfcal.cpp),
  // degrees; 0 (default) disables it. With the vote on, every pair of frames is registered, not
  // only those predicted to overlap. 1 is what the moving-object acceptance test uses.
  double vote_tolerance_deg = 0.0;

  DistortionModel distortion = DistortionModel::kPoly;
  bool square_pixels = true;
  bool zero_skew = true;
  bool fix_principal_point = false;  // at the image centre
  std::optional<double> prior_sigma_deg;  // hardware angles as priors (frames that carry them)
  bool estimate_encoder_scale = false;    // with priors: pan and tilt scale factors
  BundleLoss loss = BundleLoss::kHuber;
  double loss_scale_px = 2.0;
  int max_iterations = 100;
  // Ceres' stopping rules for the bundle. Image measurements carry noise of a fraction of a
  // pixel, so iterating until the cost changes by less than 1e-10 of itself moves no parameter
  // by a measurable amount; the library's own default (1e-14) is for exact synthetic data.
  double function_tolerance = 1e-10;
  double parameter_tolerance = 1e-10;

  // Called between stages and inside long loops, possibly from the worker threads at once (it
  // must be thread-safe); returning true abandons the work (kSolverFailure, "cancelled").
  std::function<bool()> cancelled;
  // stage, step, total; the stages, each once and in this order: "features", "match" (every
  // frame against the reference), "overlaps" (the other overlapping pairs), "solve". Called from
  // the worker threads, one call at a time.
  std::function<void(const std::string&, int, int)> progress;
};

struct ImagePairReport {
  int from = 0;  // input frame indices
  int to = 0;
  vision::PairStatus status = vision::PairStatus::kOk;
  std::string reason;
  int matches = 0;
  int inliers = 0;
  double quality = 0.0;
  // Usable pairs only: x_to ~ h_to_from_from x_from, and the inlier matches (index0 into the
  // features of `from`, index1 into those of `to`), e.g. to hand the same matches to another solver.
  Eigen::Matrix3d h_to_from_from = Eigen::Matrix3d::Identity();
  std::vector<vision::Match> inlier_matches;
};

struct ImageSelfCalTiming {
  double detect_s = 0.0;
  double match_s = 0.0;
  double homography_s = 0.0;
  double solve_s = 0.0;
  // Process CPU time of the same stages (all threads), seconds.
  double detect_cpu_s = 0.0;
  double match_cpu_s = 0.0;
  double homography_cpu_s = 0.0;
  double solve_cpu_s = 0.0;
};

struct ImageSelfCalResult {
  RotatingBundleResult bundle;       // groups as in the input; frames: the included ones
  std::vector<int> bundle_frames;    // bundle frame -> input frame index
  std::vector<int> excluded_frames;  // input frames with no usable registration
  std::vector<std::string> excluded_reasons;
  std::vector<ImagePairReport> pairs;
  std::vector<vision::Features> features;  // per input frame
  int num_tracks = 0;
  int num_observations = 0;
  ImageSelfCalTiming timing;
};

// Frame 0 is the reference. Errors: kInvalidArgument (fewer than two frames, empty or mismatched
// images, bad groups), kDegenerateMotion (no frame could be registered with the reference, or
// every registration was a pure zoom so no focal length is observable: the report says why per
// pair), kSolverFailure (cancelled, or the bundle failed), and the bundle's own errors.
Result<ImageSelfCalResult> SelfCalibrateFromImages(std::span<const ImageFrame> frames,
                                                   const ImageSelfCalOptions& options);

}  // namespace ptzcal::calib
