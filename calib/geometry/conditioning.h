// Internal helpers of the closed-form solvers (Hartley Sections 6 and 11): the pixel
// conditioning of the math notes and the projection of a near-rotation onto SO(3).
#pragma once

#include <Eigen/Core>

#include "calib/core/camera_model.h"

namespace ptzcal::calib::internal {

// x' = T x: the image centre to the origin, divided by (width + height) / 2.
Eigen::Matrix3d ConditioningTransform(const ImageSize& size);

// The rotation nearest to m in the Frobenius norm (SVD, det forced to +1).
Eigen::Matrix3d NearestRotation(const Eigen::Matrix3d& m);

}  // namespace ptzcal::calib::internal
