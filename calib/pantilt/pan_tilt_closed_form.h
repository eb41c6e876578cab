// Closed-form self-calibration of a pan-tilt camera with varying focal length from one
// inter-image homography: H. Kim, K.S. Hong, "Practical self-calibration of pan-tilt cameras",
// Section 2.3, eqs 11-15 (angles first, by eqs 12-13; then f0 by eq 14 and fk by eq 15).
//
// Camera model assumed (Kim-Hong eq 4): square pixels, zero skew, principal point at the image
// centre, no roll, K_k = diag(f_k, f_k, 1) in CENTRED coordinates. The homography maps reference
// image points to image k, u_k ~ H u_0 (math notes, "Homography direction"), both in coordinates
// centred on the principal point, i.e. pixel - image centre. H is eq 11:
//     H = K_k * R_y(-beta) * R_x(-alpha) * K_0^-1,
// so the orientation of camera k in the project convention is ref_from_cam = R_x(alpha) R_y(beta)
// (calib/core/rotation.h, KimHongToOrientation), reported also as pan/tilt/roll through
// PanTiltRollFromOrientation (a small roll appears at second order in the angles).
//
// Known property of the method, kept as specified: the eq 14 rule (h13/h31 formula if
// |alpha| <= |beta|, else the h23 formula) correlates the choice with the noise, so with
// alpha = beta the selected f0 is biased low by a few percent near 1 deg; fk/f0 is unbiased.
// The refinement (pan_tilt_refine.h) removes the bias. See docs/pantilt.md.
#pragma once

#include <Eigen/Core>
#include <limits>
#include <span>

#include "calib/core/camera_model.h"
#include "calib/core/error.h"
#include "calib/core/rotation.h"

namespace ptzcal::calib {

// Which of the two eq 14 formulas gave f0.
enum class KimHongF0Formula {
  kH13H31,  // f0^2 = |h13 h33 / (h11 h31 + h12 h32)|, used when |alpha| <= |beta|
  kH23H32,  // f0^2 = |h23 h33 / (h21 h31 + h22 h32)|, otherwise
  kNone,    // pure zoom: f0 unobservable
};

struct PanTiltCalibration {
  // Focal lengths in px. When focal_observable is false (pure zoom) only focal_ratio is
  // meaningful: f0_px and fk_px are then NOT estimates. They are set to the options' nominal
  // f0 (Kim-Hong: "let f0 be an arbitrary nonzero constant") and nominal * ratio, so that a
  // caller that ignores the flag gets an obviously unrefined number, never NaN.
  double f0_px = 0.0;
  double fk_px = 0.0;
  double focal_ratio = 1.0;  // fk / f0, observable in every case
  bool focal_observable = false;

  // Kim-Hong angles (radians): alpha about the reference x axis, beta about the (tilted) y axis.
  double alpha_rad = 0.0;
  double beta_rad = 0.0;

  // Same rotation in the project convention: ref_from_cam = KimHongToOrientation(alpha, beta),
  // and its pan/tilt/roll (degrees) from PanTiltRollFromOrientation.
  Eigen::Matrix3d ref_from_cam = Eigen::Matrix3d::Identity();
  PanTiltRoll angles;

  KimHongF0Formula f0_formula = KimHongF0Formula::kNone;

  // Dimensionless distance of the input from the eq 11 family: the Frobenius norm of
  // diag(1/fk,1/fk,1) H diag(f0,f0,1) / det^(1/3) minus the eq 11 rotation rebuilt from
  // (alpha, beta). 0 for an exact pan-tilt homography; of the order of the angles squared for
  // H^-1 or a homography with roll. 0 when focal_observable is false (no f0 to condition with).
  double structure_error = 0.0;
};

struct PanTiltClosedFormOptions {
  // Both recovered angles below this (radians) means pure zoom: focal_observable = false.
  double min_rotation_rad = 1e-9;
  // Reject (kDegenerateInput) when structure_error exceeds this. The default suits exact
  // homographies and catches H^-1 or H^T fed in by mistake; for a homography estimated from
  // noisy points use PanTiltFromPoints (whose direction is fixed by the pair layout) or raise it
  // (infinity disables the check).
  double max_structure_error = 1e-6;
  // The arbitrary f0 reported in the pure-zoom case (px).
  double nominal_f0_px = 1000.0;
};

// The closed form on a homography k_from_0 in centred coordinates (u_k ~ H u_0).
// Errors: kNonFinite (NaN/inf in H), kDegenerateInput (singular H, h33 = 0, a result that
// is not in the eq 11 family beyond max_structure_error, which is what H^-1, H^T or a roll give),
// kNotPositiveDefinite (f0 or fk not positive and finite, e.g. from H^T).
Result<PanTiltCalibration> PanTiltFromHomography(const Eigen::Matrix3d& k_from_0_centred,
                                                 const PanTiltClosedFormOptions& options = {});

struct PanTiltPointsOptions {
  PanTiltClosedFormOptions closed_form{.max_structure_error =
                                           std::numeric_limits<double>::infinity()};
  // Pure-zoom test on the points: the homography must explain the matches significantly better
  // than a pure zoom about the principal point (u_k = s u_0): (RSS_zoom - RSS_H) / sigma^2 with
  // sigma^2 = RSS_H / (2N - 8) must exceed this (chi-square with 7 dof; 40 is p ~ 1e-6).
  double pure_zoom_chi2_threshold = 40.0;
};

struct PanTiltPointsResult {
  PanTiltCalibration calibration;
  Eigen::Matrix3d k_from_0_centred = Eigen::Matrix3d::Identity();  // the DLT homography, det 1
  double rms_px = 0.0;  // one-way transfer RMS of the DLT homography, in image k
  double pure_zoom_chi2 = 0.0;  // the statistic compared with pure_zoom_chi2_threshold
};

// Pixel pairs (u0, v0, uk, vk) with the origin at the top-left, image centre = principal point.
// Runs the DLT (calib/geometry/homography.h) on centred coordinates, the pure-zoom test, then the
// closed form. Errors: those of HomographyFromPoints (kTooFewPoints for < 5 pairs here, since the
// pure-zoom test needs residual degrees of freedom), kInvalidArgument for a non-positive image
// size, and those of PanTiltFromHomography.
Result<PanTiltPointsResult> PanTiltFromPoints(std::span<const Eigen::Vector4d> pixel_pairs,
                                              const ImageSize& image_size,
                                              const PanTiltPointsOptions& options = {});

// Eq 11: the homography k_from_0 in centred coordinates for given parameters.
Eigen::Matrix3d KimHongHomography(double f0_px, double fk_px, double alpha_rad, double beta_rad);

}  // namespace ptzcal::calib
