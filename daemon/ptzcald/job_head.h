// The head's own geometry, estimated once per recalibration job jointly over all its zoom
// settings (calib/bundle/head_estimation.h): every frame of every setting, with the head's
// reported angles, the tracks each setting's solve used, and each setting's calibration as the
// start. The result is the record's "head" and, with the head in the model, the settings'
// intrinsics and distortion.
#pragma once

#include <expected>
#include <optional>
#include <string>
#include <vector>

#include "calib/bundle/rotating_bundle.h"
#include "daemon/core/calibration_record.h"
#include "daemon/core/config.h"

namespace ptzcal::daemon {

struct JobSetting {
  ZoomCalibration calibration;                        // as solved on its own
  std::vector<std::pair<double, double>> reported;    // per frame: pan_deg, tilt_deg
  std::vector<calib::BundleObservation> tracks;       // frame: index into `reported`
  // The zoom chain from the setting before this one (its groups are set by EstimateJobHead).
  std::optional<calib::PrincipalPointLink> link_from_previous;
};

struct JobHead {
  HeadRecord head;
  std::vector<ZoomCalibration> zooms;  // the settings re-solved with the head in the model
  double pixel_noise_px = 0.0;
};

std::expected<JobHead, std::string> EstimateJobHead(const std::vector<JobSetting>& settings, calib::ImageSize size,
                                                    const RecalibrationSection& plan, double pan_sigma_deg,
                                                    double tilt_sigma_deg);

}  // namespace ptzcal::daemon
