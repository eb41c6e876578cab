// Least-squares homographies for the robust estimators of the front end: the normalised DLT of
// Hartley, "Self-calibration of stationary cameras", Section 5.1, from point pairs (minimal
// samples of four and the final fit over the inliers) and from line pairs (Kim-Hong, eq 19's
// lines): calib/geometry/homography.h's, with its conventions: rows (u0, v0, u1, v1), x1 ~ H x0,
// lines l1 ~ H^-T l0, det(H) = 1; and the one-way transfer error the estimators score with.
#pragma once

#include <Eigen/Core>
#include <span>

#include "calib/core/error.h"

namespace ptzcal::calib::vision {

struct LineCorrespondence {
  Eigen::Vector3d l0, l1;  // a u + b v + c = 0 in image 0 and image 1
};

// Errors: kTooFewPoints (< 4), kNonFinite, kDegenerateInput (rank-deficient system: coincident
// or collinear points, concurrent lines).
Result<Eigen::Matrix3d> FitHomography(std::span<const Eigen::Vector4d> pairs);
Result<Eigen::Matrix3d> FitHomographyFromLines(std::span<const LineCorrespondence> lines);

// |x1 - H x0| in px; +infinity when H sends x0 to infinity.
double TransferError(const Eigen::Matrix3d& h, const Eigen::Vector4d& pair);

}  // namespace ptzcal::calib::vision
