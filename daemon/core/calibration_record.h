// What ptzcald commits after a recalibration and serves afterwards: one record per committed
// calibration (its zoom settings, each with intrinsics, distortion, standard deviations and
// quality), and its JSON form, which is both the state file and the `calibration` reply
// (docs/protocol.md, "Calibration record"). Shared by ptzcald and ptzctl.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <expected>
#include <optional>
#include <string>
#include <vector>

#include "calib/core/camera_model.h"
#include "calib/core/distortion.h"

namespace ptzcal::daemon {

inline constexpr int kCalibrationSchemaVersion = 1;

struct ZoomCalibration {
  double zoom = 0.0;      // normalised zoom the setting was calibrated at
  double zoom_raw = 0.0;  // raw hardware position (what the zoom model is a function of)
  calib::Intrinsics intrinsics;
  calib::Distortion distortion;
  calib::Intrinsics stddev;  // per-parameter standard deviations, 0 where fixed
  double rms_px = 0.0;
  int frames = 0;
  double pan_scale = 1.0;  // the head's encoder scale, as estimated from the angle priors
  double tilt_scale = 1.0;
};

struct CalibrationRecord {
  int64_t sequence = 0;       // increases by one per commit
  int64_t job = 0;            // the job that produced it
  std::string committed_at;   // UTC, ISO 8601
  calib::ImageSize image_size;
  std::vector<ZoomCalibration> zooms;  // sorted by zoom_raw
};

nlohmann::json ToJson(const ZoomCalibration& z);
nlohmann::json ToJson(const CalibrationRecord& r);
std::expected<CalibrationRecord, std::string> CalibrationRecordFromJson(const nlohmann::json& j);

std::string UtcTimestamp();

}  // namespace ptzcal::daemon
