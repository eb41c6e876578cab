// Levenberg-Marquardt refinement of the Kim-Hong pan-tilt parameters directly on the matches
// (H. Kim, K.S. Hong, "Practical self-calibration of pan-tilt cameras", Section 3): eq 18 for
// points, eqs 19-20 for line segments given by their end points, over (f0, fk, alpha_k, beta_k)
// from the closed-form start (pan_tilt_closed_form.h), for one pair or for one reference frame
// with many frames sharing f0. Ceres 2.1, automatic differentiation.
//
// Objectives for points (PanTiltObjective):
//   kOneSided  eq 18 as printed: sum_i || u_k^i - H u_0^i ||^2, noise assumed in image k only.
//   kTwoSided  the maximum-likelihood form of Hartley "Self-calibration of stationary cameras"
//              Section 5.3 for noise in both images: one free reference point x_i per match,
//              sum_i ||u_0^i - x_i||^2 + ||u_k^i - H x_i||^2 (Schur-eliminated point blocks).
// Lines always use eq 19: ((d(l_k, H^-T l_0) + d(l_0, H^T l_k)) / 2)^2 with d of eq 20. Eq 20 as
// converted divides by (l1^2 + l2^2); we divide by its square root, which makes d the RMS-sum of
// the two end-point-to-line distances in pixels and independent of the scale of l (the printed
// form is not scale invariant, so we read it as a conversion slip; docs/pantilt.md).
//
// Coordinates: pixel inputs (origin top-left); the principal point is the image centre, as in the
// closed form. Rotation model (PanTiltComposition): Kim-Hong eq 11, ref_from_cam = R_x(a) R_y(b),
// or the physical head of rotation.h, ref_from_cam = R_y(pan) R_x(tilt).
//
// Uncertainty: the Gauss-Newton covariance of (f0, fk, angles) with the point blocks marginalised,
// scaled by the residual variance (cost / degrees of freedom), as standard deviations; and for f0
// the one-sigma profile-likelihood interval, which unlike the linearisation stays honest at small
// rotations, where the likelihood is far from Gaussian in f0 (docs/pantilt.md).
#pragma once

#include <Eigen/Core>
#include <span>
#include <string>
#include <vector>

#include "calib/core/camera_model.h"
#include "calib/core/error.h"
#include "calib/core/rotation.h"

namespace ptzcal::calib {

enum class PanTiltObjective { kOneSided, kTwoSided };
enum class PanTiltComposition { kKimHong, kPhysicalHead };

// A line segment seen in both images, each by its two end points (u1, v1, u2, v2), in pixels.
// The end points need not correspond: only the lines through them do.
struct SegmentPair {
  Eigen::Vector4d segment_0;
  Eigen::Vector4d segment_k;
};

// The matches of one frame k with the reference frame.
struct PanTiltFrameMatches {
  std::vector<Eigen::Vector4d> points;  // (u0, v0, uk, vk) pixels
  std::vector<SegmentPair> segments;
};

// Parameters of frame k. angle_1/angle_2 are (alpha, beta) for kKimHong and (pan, tilt) for
// kPhysicalHead, radians.
struct PanTiltFrameParams {
  double fk_px = 0.0;
  double angle_1_rad = 0.0;
  double angle_2_rad = 0.0;
};

struct PanTiltRefineOptions {
  ImageSize image_size;
  // kOneSided (eq 18, the default) never ends above the closed form's eq 18 matching error, since
  // LM only accepts steps that lower it; kTwoSided is the maximum-likelihood form.
  PanTiltObjective objective = PanTiltObjective::kOneSided;
  PanTiltComposition composition = PanTiltComposition::kKimHong;
  int max_iterations = 100;
  bool compute_covariance = true;
  // The profile-likelihood interval of f0 (a few more solves with f0 held fixed).
  bool profile_f0_interval = true;
  // f0 is reported as poorly determined when its one-sigma profile interval reaches further than
  // this fraction of f0 on either side (without the profile: when its linearised stddev does).
  double poorly_determined_rel_stddev = 0.2;
  // CalibratePanTilt only: the start f0 when no frame's closed form observes the focal (px).
  double nominal_f0_px = 1000.0;
};

struct PanTiltRefinedFrame {
  PanTiltFrameParams params;
  double focal_ratio = 1.0;                  // fk / f0
  Eigen::Matrix3d ref_from_cam = Eigen::Matrix3d::Identity();  // rotation.h convention
  PanTiltRoll angles;                        // PanTiltRollFromOrientation(ref_from_cam)
  // Standard deviations (NaN never: +infinity when the covariance could not be computed,
  // 0 when compute_covariance is false).
  double fk_stddev_px = 0.0;
  double angle_1_stddev_rad = 0.0;
  double angle_2_stddev_rad = 0.0;
  double focal_ratio_stddev = 0.0;
  // Kim-Hong matching errors: eq 18 (mean squared one-way point transfer error, px^2) and eq 19
  // (lines, px^2), at the start and at the result; 0 when the frame has no points / segments.
  double point_error_initial = 0.0;
  double point_error_final = 0.0;
  double line_error_initial = 0.0;
  double line_error_final = 0.0;
};

struct PanTiltRefineResult {
  double f0_px = 0.0;
  double f0_stddev_px = 0.0;  // linearised (delta method from log f0)
  // One-sigma profile-likelihood interval: delta chi^2 = 2 (cost - cost_min) / sigma^2 <= 1 with
  // the other parameters re-minimised, sigma^2 the residual variance. The high end is +infinity
  // when even the affine limit f0 -> infinity stays inside; the low end 0 when nothing bounds it.
  // Both 0 when profile_f0_interval is false.
  double f0_interval_low_px = 0.0;
  double f0_interval_high_px = 0.0;
  // The interval reaches beyond poorly_determined_rel_stddev * f0 on either side (or, without the
  // profile, the linearised stddev exceeds it), or there is no covariance.
  bool f0_poorly_determined = false;
  std::vector<PanTiltRefinedFrame> frames;
  double residual_sigma_px = 0.0;  // sqrt(2 cost / dof), the scale of the covariance
  double rms_initial_px = 0.0;     // RMS of all residuals at the start and at the end
  double rms_final_px = 0.0;
  int iterations = 0;
  bool converged = false;
  std::string termination;  // Ceres' message
};

// Refines one reference frame with frames.size() other frames (shared f0). initial_f0_px and
// initial (one per frame, in the options' composition) are the start, usually the closed form.
// Errors (checked before any Ceres call): kInvalidArgument (no frames, sizes differ, f <= 0,
// image size <= 0, max_iterations < 1), kNonFinite, kTooFewPoints (a frame with fewer than 4
// matches: points plus segments), kDegenerateInput (all reference points of a frame identical or
// collinear, a segment of zero length), kSolverFailure (Ceres reported failure or produced
// non-finite or non-positive focal lengths).
Result<PanTiltRefineResult> RefinePanTilt(std::span<const PanTiltFrameMatches> frames,
                                          double initial_f0_px,
                                          std::span<const PanTiltFrameParams> initial,
                                          const PanTiltRefineOptions& options);

// Closed form (PanTiltFromPoints) on each frame's points, then RefinePanTilt. The start f0 is the
// median of the frames' closed-form f0 over those with an observable focal (options nominal f0
// when none is). Frames need at least 5 points for the closed form.
Result<PanTiltRefineResult> CalibratePanTilt(std::span<const PanTiltFrameMatches> frames,
                                             const PanTiltRefineOptions& options);

// Eq 18's matching error of given parameters: the mean squared one-way transfer error in px^2.
double PanTiltPointMatchingError(std::span<const Eigen::Vector4d> pixel_pairs,
                                 const ImageSize& image_size, double f0_px,
                                 const PanTiltFrameParams& frame, PanTiltComposition composition);

// The homography k_from_0 in centred coordinates for the given composition.
Eigen::Matrix3d PanTiltHomography(double f0_px, const PanTiltFrameParams& frame,
                                  PanTiltComposition composition);

}  // namespace ptzcal::calib
