// The "previous" linear self-calibration of a rotating camera with varying focal length that
// Kim & Hong compare against ("Practical self-calibration of pan-tilt cameras", Section 2.1,
// eqs 5-10, after Seo & Hong): f0 first from eqs 5-7, fk from eqs 8-9, then the rotation from
// eq 10 and its angles. It is the baseline of the Section 4.1 simulation (Fig. 1a/b).
//
// Same camera model and input as pan_tilt_closed_form.h: K_k = diag(f_k, f_k, 1) in centred
// coordinates, u_k ~ H u_0. Two implementation choices, both documented in docs/pantilt.md:
//  - Conditioning (math notes): the equations are formed on H expressed in coordinates divided by
//    `conditioning_scale_px` (the caller passes (w + h) / 2), and f is scaled back afterwards.
//    In raw pixels eq 5, of second order in the angles, dominates the least-squares combination.
//  - f0^2 is the least-squares solution of eqs 5-7 together (one unknown, three equations);
//    fk^2 the mean of eqs 8 and 9. The rotation of eq 10 is NOT projected onto SO(3) before the
//    angles are read: alpha = asin(R(1,2)), beta = asin(R(2,0)) of R = R_y(-beta) R_x(-alpha),
//    and an argument outside [-1, 1] is a failure, as in Kim-Hong Section 4.1.
// Failures of the method (f0^2 <= 0, trig argument out of range) are kDegenerateMotion errors:
// the Section 4.1 "failure" cases.
#pragma once

#include <Eigen/Core>

#include "calib/core/error.h"
#include "calib/core/rotation.h"

namespace ptzcal::calib {

struct VaryingFocalCalibration {
  double f0_px = 0.0;
  double fk_px = 0.0;
  double focal_ratio = 1.0;  // fk / f0
  // Kim-Hong angles (radians), the same meaning as in PanTiltCalibration.
  double alpha_rad = 0.0;
  double beta_rad = 0.0;
  Eigen::Matrix3d ref_from_cam = Eigen::Matrix3d::Identity();  // KimHongToOrientation(alpha, beta)
  PanTiltRoll angles;                                          // PanTiltRollFromOrientation
  // Eq 10's matrix R (camera k from reference), not orthogonalised.
  Eigen::Matrix3d k_from_ref = Eigen::Matrix3d::Identity();
};

struct VaryingFocalOptions {
  // Coordinates are divided by this before forming eqs 5-9 (e.g. (width + height) / 2). Must be
  // positive; 1 reproduces the unconditioned method.
  double conditioning_scale_px = 1.0;
};

// Errors: kNonFinite, kInvalidArgument (conditioning scale <= 0), kDegenerateInput (singular H),
// kDegenerateMotion ("f0^2 <= 0 from eqs 5-7", "fk^2 <= 0 from eqs 8-9", "asin argument outside
// [-1, 1]"; a pure zoom ends here since eqs 5-7 read 0 = 0).
Result<VaryingFocalCalibration> VaryingFocalFromHomography(const Eigen::Matrix3d& k_from_0_centred,
                                                           const VaryingFocalOptions& options = {});

}  // namespace ptzcal::calib
