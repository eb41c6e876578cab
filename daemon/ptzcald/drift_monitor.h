// Online monitoring: frames grabbed before and after a move are
// compared with what the committed calibration and the head's reported angles predict. For a
// camera rotating about its centre the prediction is the infinite homography
//     x_after ~ K R_after^T R_before K^-1 x_before          (calib/core/rotation.h)
// on undistorted pixels; the disagreement is the RMS distance, in pixels, between where the
// matched features are and where the prediction puts them. A calibration that has drifted (a lens
// knocked, a zoom that no longer returns to its position, an encoder that slips) shows up as a
// disagreement well above the matching noise.
#pragma once

#include <expected>
#include <string>

#include <opencv2/core/mat.hpp>

#include <optional>

#include "daemon/core/calibration_record.h"
#include "drivers/ptz_driver.h"

namespace ptzcal::daemon {

struct DriftInput {
  cv::Mat before, after;  // CV_8UC1
  drivers::PtzPosition position_before, position_after;
  ZoomCalibration calibration;  // at the zoom of both frames (intrinsics, distortion, encoder scales)
  // The record's head, when it has one: the orientations then come from the whole head model
  // (calib/head/head_model.h), not the encoder scales alone.
  std::optional<calib::HeadGeometry> head;
};

struct DriftMeasurement {
  double disagreement_px = 0.0;  // RMS over the inlier matches
  int matches = 0;               // inlier matches it is computed from
};

// Errors (no measurement possible, not a drift): too little overlap or texture, a zoom change
// between the frames, undistortion failure.
std::expected<DriftMeasurement, std::string> MeasureDrift(const DriftInput& input);

}  // namespace ptzcal::daemon
