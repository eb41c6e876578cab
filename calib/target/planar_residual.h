// The residual of planar-target calibration (Ma, Chen & Moore eq 8, after Zhang's Section 3.2):
// the pixel of a target point (X, Y, 0) under intrinsics (fx, fy, skew, cx, cy), a pose
// (angle-axis, translation: X_cam = R X + t) and a distortion model of calib/core/distortion.h,
// minus the measured pixel. Templated for Ceres autodiff; exposed so the gradient can be checked.
#pragma once

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Core>

#include "calib/core/distortion.h"

namespace ptzcal::calib {

inline constexpr int kPlanarPoseParams = 6;  // angle-axis (3), translation (3)

// One observation of Ma eq (8): the pixel of target point (X, Y, 0) under intrinsics k
// (fx, fy, skew, cx, cy), pose (angle-axis, t) and distortion coefficients c, minus the measured
// pixel. r2 is read through a pointer so that the piecewise model's outer radius can be updated
// between solves without rebuilding the problem.
struct PlanarReprojection {
  PlanarReprojection(const Eigen::Vector2d& model, const Eigen::Vector2d& observed,
                     DistortionModel distortion_model, const double* r2)
      : model_(model), observed_(observed), distortion_model_(distortion_model), r2_(r2) {}

  template <typename T>
  bool Project(const T* k, const T* pose, const T* c, T* pixel) const {
    const T point[3] = {T(model_.x()), T(model_.y()), T(0.0)};
    T cam[3];
    ceres::AngleAxisRotatePoint(pose, point, cam);
    cam[0] += pose[3];
    cam[1] += pose[4];
    cam[2] += pose[5];
    if (!(cam[2] > T(0.0))) return false;  // behind the camera: an invalid step for Ceres
    const T x = cam[0] / cam[2];
    const T y = cam[1] / cam[2];
    T xd = x, yd = y;
    if (distortion_model_ != DistortionModel::kNone)
      DistortNormalized(distortion_model_, c, *r2_, x, y, &xd, &yd);
    pixel[0] = k[0] * xd + k[2] * yd + k[3];
    pixel[1] = k[1] * yd + k[4];
    return true;
  }

  template <typename T>
  bool operator()(const T* k, const T* pose, const T* c, T* residual) const {
    T pixel[2];
    if (!Project(k, pose, c, pixel)) return false;
    residual[0] = pixel[0] - T(observed_.x());
    residual[1] = pixel[1] - T(observed_.y());
    return true;
  }

  template <typename T>
  bool operator()(const T* k, const T* pose, T* residual) const {
    return (*this)(k, pose, static_cast<const T*>(nullptr), residual);
  }

  Eigen::Vector2d model_;
  Eigen::Vector2d observed_;
  DistortionModel distortion_model_;
  const double* r2_;
};

inline ceres::CostFunction* MakePlanarReprojectionCost(const Eigen::Vector2d& model, const Eigen::Vector2d& observed,
                              DistortionModel m, const double* r2) {
  auto* f = new PlanarReprojection(model, observed, m, r2);
  switch (NumDistortionCoeffs(m)) {
    case 2:
      return new ceres::AutoDiffCostFunction<PlanarReprojection, 2, 5, kPlanarPoseParams, 2>(f);
    case 3:
      return new ceres::AutoDiffCostFunction<PlanarReprojection, 2, 5, kPlanarPoseParams, 3>(f);
    default:
      return new ceres::AutoDiffCostFunction<PlanarReprojection, 2, 5, kPlanarPoseParams>(f);
  }
}

}  // namespace ptzcal::calib
