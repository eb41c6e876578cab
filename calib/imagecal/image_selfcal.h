// Self-calibration from images: frames of a camera rotating about its centre (pan-tilt, possibly
// at several zoom settings) in, intrinsics and distortion per zoom setting and an orientation per
// frame out, with their standard deviations. This module is the image front end of Hartley,
// "Self-calibration of stationary cameras" (Section 9: features, two-way matching, LMedS with
// quadrant sampling or MAGSAC++, registration of the pairs predicted to overlap, an orientation
// vote against moving objects). It hands its inlier matches, as the matches structure of
// calib/io/matches_file.h, to the one solver pipeline, calib/selfcal (Section 5.2 chaining, every
// closed form the data allows scored on the data, the Section 8 bundle with a robust loss, the
// hardware angles as priors and the inconsistent tracks removed), so that images and a matches
// file are solved by the same code.
#pragma once

#include <opencv2/core/mat.hpp>

#include <atomic>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "calib/bundle/rotating_bundle.h"
#include "calib/core/camera_model.h"
#include "calib/core/distortion.h"
#include "calib/core/error.h"
#include "calib/io/matches_file.h"
#include "calib/io/results_file.h"
#include "calib/selfcal/selfcal.h"
#include "calib/vision/features.h"
#include "calib/vision/patch_alignment.h"
#include "calib/vision/robust_homography.h"

namespace ptzcal::calib {

struct ImageFrame {
  std::string id;
  cv::Mat grey;  // CV_8UC1 (CV_8UC3 is converted)
  std::optional<double> pan_deg;   // hardware-reported, rotation.h convention
  std::optional<double> tilt_deg;
  int zoom_group = 0;  // frames at the same zoom setting share a group (0 .. groups-1)
  // The frame's features when they were already detected on `grey` with the options' `features`
  // (a daemon detects each frame while its head moves on to the next pose): used as they are.
  // Detection is deterministic, so the result is the one detecting them here would give.
  std::shared_ptr<const vision::Features> features;
};

// The solver options the image path starts from (see ImageSelfCalOptions::solve).
selfcal::Options ImageSolveOptions();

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
  // Frames are detected concurrently only as far as their detectors' scratch memory fits in this
  // budget (at least one at a time): cv::SIFT builds a float pyramid of its doubled input, about
  // 235 bytes per detection pixel (72 MB for 640x480), which is most of the pipeline's peak
  // memory. One detection at a time still uses every core inside OpenCV. 0: no limit.
  double detection_memory_mb = 100.0;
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

  // The solver pipeline's options (calib/selfcal/selfcal.h). The image path's defaults: the poly
  // distortion model, square pixels, a Huber loss of 2 px, the physical head's rotation model when
  // every frame has hardware angles, and the inconsistent tracks removed after the first solve.
  selfcal::Options solve = ImageSolveOptions();

  // After the first solve, every observation of every track is measured again photometrically
  // (vision::AlignPatch): the patch of the track's first observation (lowest frame index), warped
  // into each other frame by the local affine map of the solved model, aligned there in position,
  // gain and bias, starting from the detection. Then the refined matches are solved again.
  // Detected positions carry the detector's own localisation error on each resampled view, which
  // is smooth over the image and not independent between observations: it biased the focal length
  // by several of its reported standard deviations. A match with an observation whose alignment
  // was refused is dropped (ImageSelfCalResult::unrefined_observations counts them); across a
  // change of scale over 1.25x (zoom groups) observations keep their detections.
  bool refine_matches = true;
  // The alignment's options; the pipeline uses positions only (the bundle weighs every
  // observation alike and measures the noise from its residuals), so no covariance by default,
  // and a step tolerance of 1e-4 px, two orders below the measured alignment errors.
  vision::PatchAlignOptions refinement{.half_width = 7, .max_iterations = 20, .step_tolerance_px = 1e-4,
                                       .max_shift_px = 2.0, .compute_covariance = false};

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
  // The result in the schema of the matches path (docs/output-formats.md): frame ids are the
  // inputs', every input frame is in `frames` or in `left_out`.
  io::ProblemResult result;
  // The matches the front end handed to the solver.
  io::MatchProblem problem;
  // The bundle behind the result, when the pipeline ended in it (its frames are result.frames).
  std::optional<RotatingBundleResult> bundle;
  std::vector<int> bundle_frames;    // result frame -> input frame index
  // The tracks the bundle solved, with `frame` an input frame index (point: into bundle->rays).
  std::vector<BundleObservation> observations;
  std::vector<ImagePairReport> pairs;
  std::vector<vision::Features> features;  // per input frame
  int num_tracks = 0;
  int num_observations = 0;
  // With refine_matches, observations of the first solve's tracks (the anchors not counted):
  // re-measured by patch alignment; refused (their matches dropped); kept at their detection
  // because their view's scale differs from the anchor's by more than 1.25x.
  int refined_observations = 0;
  int unrefined_observations = 0;
  int detected_observations = 0;
  ImageSelfCalTiming timing;
};

// Frame 0 is the reference. Errors: kInvalidArgument (fewer than two frames, empty or mismatched
// images, bad groups), kDegenerateMotion (no frame could be registered with the reference: the
// message names every pair and why), kSolverFailure (cancelled), and the front end's own. A
// solve that fails or does not converge is not an error here: `result` says so (status
// "error" or "not-converged"), as the matches path does.
Result<ImageSelfCalResult> SelfCalibrateFromImages(std::span<const ImageFrame> frames,
                                                   const ImageSelfCalOptions& options);

}  // namespace ptzcal::calib
