// Plane-to-plane homographies between images of a camera rotating about its centre: the
// normalised DLT from point and from line correspondences (Hartley, "Self-calibration of
// stationary cameras", Section 5.1, with Hartley-Zisserman isotropic normalisation), transfer
// errors, and the chaining of pairwise homographies across many images to a common reference
// with the ordering rule of Section 5.2 (chaining.h).
//
// Conventions: a pair row (u0, v0, u1, v1) is a pixel in image 0 and its match in image 1, and
// x1 ~ H x0 with x = (u, v, 1). Lines are homogeneous (a, b, c) with a u + b v + c = 0; they map
// as l1 ~ H^-T l0. Every returned homography is scaled to det(H) = 1 (the real cube root of the
// determinant, sign included), the normalisation Hartley's eq 4 needs.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <span>

#include "calib/core/error.h"

namespace ptzcal::calib {

// Rows (u0, v0, u1, v1): a point in image 0 and its match in image 1; x1 ~ H x0.
// Errors: kTooFewPoints (< 4 pairs), kNonFinite (NaN/inf anywhere), kDegenerateInput (all points
// coincident, all points collinear in either image, a 4-pair set with three collinear or two
// coincident points, or a rank-deficient system: null space of dimension > 1). The result is
// det-normalised. Duplicated pairs among otherwise sufficient ones are accepted.
Result<Eigen::Matrix3d> HomographyFromPoints(std::span<const Eigen::Vector4d> pairs);

// Homogeneous lines l0, l1 (a u + b v + c = 0); l1 ~ H^-T l0.
struct LinePair {
  Eigen::Vector3d l0, l1;
};

// Same errors as HomographyFromPoints, with the dual degeneracies: a line with a = b = 0 (the
// line at infinity, or zero), repeated lines, all lines concurrent (through one point), or three
// concurrent lines among a minimal set of four.
Result<Eigen::Matrix3d> HomographyFromLines(std::span<const LinePair> pairs);

// Squared distance in image 1 between (u1, v1) and H (u0, v0), in px^2. Returns +infinity when
// H maps the point to infinity (never NaN for finite input).
double TransferErrorSq(const Eigen::Matrix3d& h, const Eigen::Vector4d& pair);

// TransferErrorSq(h, pair) + the squared distance in image 0 between (u0, v0) and H^-1 (u1, v1).
double SymmetricTransferErrorSq(const Eigen::Matrix3d& h, const Eigen::Vector4d& pair);

// Scales h to det = 1 by the real cube root of det(h) (sign included). kDegenerateInput when h is
// singular or non-finite.
Result<Eigen::Matrix3d> NormalizeDeterminant(const Eigen::Matrix3d& h);

// First-order covariance of vec(H) (column-major) of the homography fitted to the pairs, for
// i.i.d. noise of sigma_px on each coordinate of both images: the inverse of the Fisher
// information sum_i J_i^T (I + B_i B_i^T)^-1 J_i of the one-way transfer residual (J_i its
// derivative by the entries of H, B_i by the source point, so noise in image 0 counts too),
// taken in the 8 directions that change the mapping, then carried through the det = 1
// normalisation (the result is the covariance of NormalizeDeterminant(h)). sigma_px nullopt:
// estimated from the residuals, sum_i r_i^T (I + B_i B_i^T)^-1 r_i / (2n - 8). Exact data give
// a zero matrix. Used to weight Hartley's Section 6 equations (hartley_rotating.h). Errors:
// kTooFewPoints (< 4 pairs; < 5 when sigma is estimated), kNonFinite, kDegenerateInput (h
// singular, a point mapped to infinity, or a Fisher information of rank < 8).
Result<Eigen::Matrix<double, 9, 9>> HomographyCovariance(const Eigen::Matrix3d& h,
                                                         std::span<const Eigen::Vector4d> pairs,
                                                         std::optional<double> sigma_px = std::nullopt);

// Root-mean-square of the one-way transfer error over the pairs, in px (0 for no pairs).
double RmsTransferError(const Eigen::Matrix3d& h, std::span<const Eigen::Vector4d> pairs);

}  // namespace ptzcal::calib
