// Online monitoring: frames grabbed before and after a move are
// compared with what the committed calibration and the head's reported angles predict. For a
// camera rotating about its centre the prediction is the infinite homography
//     x_after ~ K R_after^T R_before K^-1 x_before          (calib/core/rotation.h)
// on undistorted pixels; the disagreement is the RMS distance, in pixels, between where the
// matched features are and where the prediction puts them. A calibration that has drifted (a lens
// knocked, a zoom that no longer returns to its position, an encoder that slips) shows up as a
// disagreement well above the matching noise.
// Inside the vision module (vision.h): the daemon reaches MeasureDrift through VisionModule.
#pragma once

#include <expected>
#include <string>

#include <optional>

#include "daemon/core/calibration_record.h"
#include "daemon/ptzcald/vision.h"
#include "drivers/ptz_driver.h"

namespace ptzcal::daemon {

// Errors (no measurement possible, not a drift): too little overlap or texture, a zoom change
// between the frames, undistortion failure.
std::expected<DriftMeasurement, std::string> MeasureDrift(const DriftInput& input);

}  // namespace ptzcal::daemon
