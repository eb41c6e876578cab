// Hartley's linear self-calibration of a rotating camera with constant intrinsics ("Self-
// calibration of stationary cameras", Section 6, eq 4): from N >= 2 homographies P_j from a
// reference image (x_j ~ P_j x_0, P_j = K R_j K^-1) solve (K K^T) P_j^-T = P_j (K K^T) linearly
// for the dual image of the absolute conic C = K K^T, then K is the upper-triangular Cholesky
// factor of C with positive diagonal (K K^T = C, not K^T K).
//
// Conditioning (math notes): the equations are formed in coordinates x' = T x with T translating
// the image centre to 0 and dividing by (width + height) / 2, and K = T^-1 K' is undone after.
// Every input homography is re-scaled to det = +1 first, so callers may pass any scale.
//
// Near-exceptional motion (Section 12: rotations about the principal axis leave the focal length
// free): the result carries a first-order standard deviation of the focal length, from the
// sensitivity of the null vector of the system to perturbations (1 / s_i along each right
// singular vector) and a noise level estimated from the residual s_6. When the focal length is
// not significantly determined, "focal" (and fx, fy, skew) are listed as unobservable.
//
// CalibrateRotatingWeighted is the same linear method in generalised-least-squares form: eq 4
// holds for the homography between ANY two views (H_ba = K R_ab K^-1), so it takes every pairwise
// homography the matches give, and weights each one's equations by the inverse covariance they
// inherit from that homography's first-order covariance (Mahalanobis weights, re-computed from
// the current C a few times, as in renormalisation / FNS). Unweighted, the perspective entries of a
// DLT homography, the noisiest and the ones that carry the focal length, count like the others.
#pragma once

#include <Eigen/Core>
#include <span>
#include <string>
#include <vector>

#include "calib/core/camera_model.h"
#include "calib/core/error.h"
#include "calib/geometry/chaining.h"

namespace ptzcal::calib {

struct RotatingLinearOptions {
  ImageSize image_size;  // required (> 0): conditioning, and the scale of the threshold below
  // A view whose rotation angle (from the trace of its det-normalised homography) is below this
  // contributes nothing; if every view is below it, the motion is degenerate (identical frames).
  double min_rotation_deg = 0.01;
  // sigma_5 / sigma_1 of the 9N x 6 system below this: the solution space is two-dimensional
  // (all rotations about one axis, Section 11), kDegenerateMotion.
  double min_rank_ratio = 1e-9;
  // The focal length is reported unobservable when its first-order relative standard deviation
  // (RotatingCalibration::focal_rel_sigma) reaches this. 1/6 is a 3-sigma test of k^2 > 0: the
  // system determines k^2 (an entry of C), sigma(k^2)/k^2 = 2 sigma(k)/k, and at 1/6 the data
  // cannot exclude k^2 = 0 (equivalently an infinite focal length, the limit of the Section 12
  // family K diag(alpha, alpha, 1)) at three standard deviations. It is a significance test, not
  // an accuracy requirement; callers wanting a given accuracy should read focal_rel_sigma.
  double max_focal_rel_sigma = 1.0 / 6.0;
  // CalibrateRotatingWeighted: re-weighting rounds after the unweighted start (each re-computes
  // the weights from the current C); it stops early once C changes by less than 1e-12.
  int gls_iterations = 5;
};

struct RotatingCalibration {
  Intrinsics intrinsics;
  // ref_from_cam for every view in the rotation.h convention: [0] is the reference (identity),
  // [j] belongs to h_from_ref[j - 1]. ref_from_cam_j = (K^-1 P_j K)^T, projected to the nearest
  // rotation when noise makes it slightly non-orthogonal.
  std::vector<Eigen::Matrix3d> ref_from_cam;
  std::vector<std::string> unobservable;  // names from calib/geometry/unobservable.h
  // Singular values s_1 >= ... >= s_6 of the conditioned 9N x 6 system:
  double singular_value_ratio = 0.0;  // s_6 / s_5: near 0 = a well-defined null vector
  double condition_number = 0.0;      // s_1 / s_5: how strongly noise is amplified
  // RMS over views of ||K^-1 P_j K - R_j||_F, the departure from an exact conjugate rotation.
  double rotation_residual = 0.0;
  // First-order relative standard deviation of the focal length, max over k_u and k_v:
  // sigma_a^2 = sum_{i<6} (g . v_i)^2 / s_i^2 * s_6^2 / (5 M - 5), g the gradient of k with
  // respect to the unit null vector a, M the number of rotating views. 5 M - 5 is the residual's
  // degrees of freedom: per view the noise enters eq 4 through the symmetric trace-free part of
  // K^-1 dP K (5 dimensions) and the fit absorbs 5. It assumes that noise is isotropic in those
  // dimensions, which a DLT homography is not (its perspective entries are the noisiest), so it
  // underestimates: over the Table 3 protocol the actual error is about twice this (measured in
  // docs/geometry.md). 0 on exact data.
  // CalibrateRotatingWeighted: sqrt(g^T cov(a) g) / k with cov(a) the pseudo-inverse of the
  // weighted normal matrix in the tangent of |a| = 1 (the homography covariances carry the
  // noise level), so no isotropy is assumed.
  double focal_rel_sigma = 0.0;
  // CalibrateRotatingWeighted: the number of view pairs whose equations were used.
  int num_equation_sets = 0;
};

// h_from_ref[j]: x_{j+1} ~ H x_0 in pixels. Errors: kTooFewPoints (fewer than 2 homographies),
// kInvalidArgument (image size), kNonFinite, kDegenerateInput (a singular homography),
// kDegenerateMotion (no rotation, or all rotations about one axis), kNotPositiveDefinite (the
// estimated C has no real Cholesky factor: gross noise or outliers). A near-exceptional motion is
// an ok result with `unobservable` = {focal, fx, fy, skew} (focal_rel_sigma >= the option).
Result<RotatingCalibration> CalibrateRotatingLinear(std::span<const Eigen::Matrix3d> h_from_ref,
                                                    const RotatingLinearOptions& options);

// The weighted form over a graph of pairwise homographies between num_images views (every edge's
// to_from_from maps view `from` to view `to`; either direction). When every edge carries a
// covariance, the equations are weighted by it (see the top of this file); when none does, all
// edges count alike (some but not all: kInvalidArgument). View 0 is the reference of
// ref_from_cam, reached through ChainHomographies (chaining.h). Errors as
// CalibrateRotatingLinear, plus kInvalidArgument (an index out of range, an edge from a view to
// itself, num_images < 3) and kTooFewPoints (a view not connected to view 0).
Result<RotatingCalibration> CalibrateRotatingWeighted(int num_images,
                                                      std::span<const PairwiseHomography> edges,
                                                      const RotatingLinearOptions& options);

// One edge for CalibrateRotatingWeighted: the DLT of the matches between views `from` and `to`
// (rows (u_from, v_from, u_to, v_to)) with its residual-scaled covariance (HomographyCovariance).
// Errors: kTooFewPoints (fewer than kMinWeightedPairMatches: with 2n - 8 degrees of freedom the
// residual variance is too rough to weight by), and those of HomographyFromPoints and
// HomographyCovariance.
inline constexpr size_t kMinWeightedPairMatches = 8;
Result<PairwiseHomography> FitPairwiseHomography(int from, int to,
                                                 std::span<const Eigen::Vector4d> pairs);

// Upper-triangular K with positive diagonal and K K^T = c (c symmetric); K normalised to
// K(2,2) = 1 is what Intrinsics::FromK reads. kNotPositiveDefinite unless c is positive definite
// (c may be given with either sign: it is flipped to a positive trace first).
Result<Eigen::Matrix3d> UpperCholesky(const Eigen::Matrix3d& c);

// The rotation angle of a homography conjugate to a rotation, from the trace of its
// det-normalised form: tr = 1 + 2 cos(theta). In degrees, clamped to [0, 180].
double ConjugateRotationAngleDeg(const Eigen::Matrix3d& h);

}  // namespace ptzcal::calib
