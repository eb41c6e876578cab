// Hartley's calibration from only two views ("Self-calibration of stationary cameras",
// Section 11) with one extra constraint, and the exceptional motions of Section 12.
//
// From P = K R K^-1 (det 1) the rotation angle comes from the eigenvalues (trace), then
// P H = H R_x(theta) is solved for H = (h1 h2 h3) (eqs 5, 6). Every K consistent with P belongs to
// a one-parameter family (Proposition 11.4), K(alpha) = the upper-triangular factor of
// H diag(alpha, 1, 1). In terms of the DIAC this is the pencil
//     C(beta) = h2 h2^T + h3 h3^T + beta h1 h1^T,   beta = alpha^2 > 0,
// in which every 2x2 minor of C is affine in beta. Zero skew (eq 8) is then one linear equation
// in beta; square pixels (k_u = k_v) one quadratic, of whose positive roots the one with the
// smaller |skew| is kept (Hartley's rule).
//
// Exceptional motions (Section 12), detected from the estimated rotation axis:
//   about x: K diag(alpha,1,1) also fits -> with zero skew, fx is unobservable;
//   about y: K diag(1,alpha,1) also fits -> with zero skew, fy is unobservable;
//   about the principal axis: K diag(alpha,alpha,1) fits -> focal, fx, fy and skew unobservable
//   (only the principal point and fx/fy remain) whatever the constraint.
// These give an ok result whose `unobservable` lists the names; the value reported for an
// unobservable parameter is a representative of the family, not an estimate (see docs/geometry.md).
// Identical frames (no rotation) are an error: nothing is observable.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "calib/core/camera_model.h"
#include "calib/core/error.h"

namespace ptzcal::calib {

enum class TwoViewConstraint { kZeroSkew, kSquarePixels };

struct TwoViewOptions {
  TwoViewConstraint constraint = TwoViewConstraint::kSquarePixels;
  ImageSize image_size;  // required (> 0): conditioning and placeholder scale
  // Below this rotation angle the frames count as identical: kDegenerateMotion.
  double min_rotation_deg = 0.01;
  // A rotation axis (in camera coordinates) within this angle of x, y or the principal axis is
  // treated as the exceptional motion of Section 12.
  double exceptional_axis_tol_deg = 0.5;
};

struct TwoViewCalibration {
  Intrinsics intrinsics;
  // ref_from_cam of view 0 (identity) and view 1, rotation.h convention:
  // ref_from_cam[1] = (K^-1 P K)^T, projected to the nearest rotation.
  std::vector<Eigen::Matrix3d> ref_from_cam;
  double rotation_angle_deg = 0.0;  // from the eigenvalues of P (Table 8's "angle" column)
  Eigen::Vector3d axis_in_cam = Eigen::Vector3d::UnitZ();  // unit rotation axis, camera coords
  std::vector<std::string> unobservable;  // names from calib/geometry/unobservable.h
  // |d constraint / d beta| relative to the constraint's size at the solution (conditioned
  // units): near 0 means the constraint barely fixes the family (an exceptional motion).
  double conditioning = 0.0;
};

// h_1_from_0: x_1 ~ H x_0 in pixels, any scale. Errors: kInvalidArgument (image size),
// kNonFinite, kDegenerateInput (singular H), kDegenerateMotion (identical frames, a rotation
// through ~180 deg, no admissible root of the constraint), kNotPositiveDefinite (no positive
// beta: P is too far from a conjugate rotation).
Result<TwoViewCalibration> CalibrateTwoView(const Eigen::Matrix3d& h_1_from_0,
                                            const TwoViewOptions& options);

}  // namespace ptzcal::calib
