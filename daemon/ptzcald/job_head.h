// The head's own geometry, estimated once per recalibration job jointly over all its zoom
// settings (calib/bundle/head_estimation.h): every frame of every setting, with the head's
// reported angles, the tracks each setting's solve used, and each setting's calibration as the
// start. The result is the record's "head" and, with the head in the model, the settings'
// intrinsics and distortion.
// Inside the vision module (vision.h): the daemon reaches EstimateJobHead through VisionModule.
#pragma once

#include <expected>
#include <optional>
#include <string>
#include <vector>

#include "calib/bundle/rotating_bundle.h"
#include "daemon/core/calibration_record.h"
#include "daemon/core/config.h"
#include "daemon/ptzcald/vision.h"

namespace ptzcal::daemon {

std::expected<JobHead, std::string> EstimateJobHead(const std::vector<JobSetting>& settings, calib::ImageSize size,
                                                    const RecalibrationSection& plan, double pan_sigma_deg,
                                                    double tilt_sigma_deg);

}  // namespace ptzcal::daemon
