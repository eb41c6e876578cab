// Planar-target calibration as Ma, Chen & Moore use it (their Section I-A and IV, after Zhang,
// "A flexible new technique for camera calibration", MSR-TR-98-71): a closed-form start from the
// plane homographies (Zhang Section 3.1: two constraints per view on B = K^-T K^-1, Cholesky for K;
// Section 3.1 again for the poses), then all parameters refined together with Ceres (5 intrinsics
// with skew, a pose per image, the distortion coefficients), minimising Ma's J (eq 8), the sum of
// squared pixel errors, for the distortion models none, (6), (7) and (12). For the piecewise model
// (12), r2 is the largest undistorted normalised radius of all points under the current estimate
// (Ma Section IV), updated between solves until it no longer changes, so the final J is that of
// the final r2. Standard deviations come from the covariance of the estimate (ceres::Covariance,
// the Gauss-Newton inverse (J^T J)^-1 at the optimum) scaled by the residual variance J / (2N - p).
#pragma once

#include <Eigen/Core>
#include <array>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "calib/core/camera_model.h"
#include "calib/core/distortion.h"
#include "calib/core/error.h"

namespace ptzcal::calib {

struct PlanarTargetObservations {
  std::vector<Eigen::Vector2d> model_points;         // (X, Y) on the target plane Z = 0
  std::vector<std::vector<Eigen::Vector2d>> images;  // per image, the pixel of each model point
};

// The pose of the target in one camera: X_cam = R X_target + t, R as an angle-axis vector.
struct TargetPose {
  Eigen::Vector3d cam_from_target_angle_axis = Eigen::Vector3d::Zero();
  Eigen::Vector3d cam_from_target_translation = Eigen::Vector3d::Zero();
  Eigen::Matrix3d Rotation() const;
};

struct PlanarCalibrationOptions {
  DistortionModel model = DistortionModel::kPoly;
  int max_iterations = 500;       // Levenberg-Marquardt iterations per solve
  int max_r2_updates = 50;        // piecewise: solves with an updated r2 before giving up
  double r2_tolerance = 1e-13;    // piecewise: r2 change (normalised units) that counts as fixed
  bool compute_stddev = true;
};

// Intrinsics in the order of camera_model.h: fx, fy, skew, cx, cy.
struct IntrinsicsStddevs {
  double fx = 0.0, fy = 0.0, skew = 0.0, cx = 0.0, cy = 0.0;
};

struct PlanarCalibrationResult {
  Intrinsics intrinsics;
  Distortion distortion;  // model, coefficients, and r2 (piecewise)
  std::vector<TargetPose> poses;

  double J = 0.0;                  // Ma eq (8): sum of squared pixel errors
  double rms_px = 0.0;             // sqrt(J / number of observations)
  int num_observations = 0;        // points over all images
  int num_parameters = 0;          // 5 + 6 per image + distortion coefficients
  double residual_sigma_px = 0.0;  // sqrt(J / (2 N - p)), the scale of the covariance

  // Standard deviations (same units as the parameters); absent when not asked for or when the
  // Jacobian at the optimum is rank deficient.
  std::optional<IntrinsicsStddevs> intrinsics_stddev;
  std::optional<std::array<double, kMaxDistortionCoeffs>> distortion_stddev;  // unused entries 0

  Intrinsics closed_form_intrinsics;  // Zhang's closed form, before refinement
  std::string termination;            // Ceres' report of the last solve
  int iterations = 0;                 // LM iterations over all solves
  int r2_updates = 0;                 // piecewise: solves after the first
};

// Zhang's closed form for K (with skew) from the homographies image_from_plane of >= 3 views.
// The pixel coordinates are conditioned by `conditioning` (a similarity applied to the images,
// identity if none) before the constraints are formed. Errors: kTooFewPoints (< 3 views),
// kNonFinite, kDegenerateMotion (views that do not constrain B: e.g. parallel planes),
// kNotPositiveDefinite (no real camera has the estimated B).
Result<Intrinsics> ZhangIntrinsicsFromHomographies(
    std::span<const Eigen::Matrix3d> image_from_plane,
    const Eigen::Matrix3d& conditioning = Eigen::Matrix3d::Identity());

// The pose of the plane from its homography and K (Zhang Section 3.1, with R projected to the
// nearest rotation). kDegenerateInput when the homography is singular.
Result<TargetPose> PoseFromHomography(const Intrinsics& intrinsics,
                                      const Eigen::Matrix3d& image_from_plane);

// The whole calibration. Errors before any solve: kInvalidArgument (an image with a different
// number of points than the model, an unknown model), kTooFewPoints (< 3 images, < 4 points),
// kNonFinite, kDegenerateInput (collinear or coincident points), kDegenerateMotion,
// kNotPositiveDefinite; kSolverFailure when Ceres reports failure; kNoConvergence when r2 of the
// piecewise model keeps moving after max_r2_updates solves.
Result<PlanarCalibrationResult> CalibratePlanarTarget(const PlanarTargetObservations& observations,
                                                      const PlanarCalibrationOptions& options = {});

}  // namespace ptzcal::calib
