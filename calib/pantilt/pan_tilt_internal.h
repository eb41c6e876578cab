// Implementation details shared by the pan-tilt closed-form sources (not a public interface).
#pragma once

#include <Eigen/Core>

#include "calib/core/error.h"
#include "calib/pantilt/pan_tilt_closed_form.h"

namespace ptzcal::calib::internal {

// The closed form of eqs 12-15; force_zoom skips eq 14 and reports the ratio only.
Result<PanTiltCalibration> PanTiltClosedFormImpl(const Eigen::Matrix3d& h,
                                                 const PanTiltClosedFormOptions& options,
                                                 bool force_zoom);

}  // namespace ptzcal::calib::internal
