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
#include "calib/head/head_model.h"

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
  // The head's encoder scales (true = scale x reported, docs/bundle.md); when the record has a
  // head, equal to the head's.
  double pan_scale = 1.0;
  double tilt_scale = 1.0;
};

// The head's own geometry (calib/head/head_model.h, docs/head.md), estimated jointly over a job's
// zoom settings. A term the job's poses could not pin has no value: its JSON value and stddev are
// null and "unpinned" says why; for pointing it is taken at its ideal value (1 or 0).
struct HeadRecord {
  calib::HeadGeometry geometry;
  calib::HeadUncertainty uncertainty;  // per term, in kHeadTermNames order
  bool Pinned(int term) const { return uncertainty[term].stddev.has_value(); }
};

struct CalibrationRecord {
  int64_t sequence = 0;       // increases by one per commit
  int64_t job = 0;            // the job that produced it
  std::string committed_at;   // UTC, ISO 8601
  calib::ImageSize image_size;
  std::vector<ZoomCalibration> zooms;  // sorted by zoom_raw
  std::optional<HeadRecord> head;      // from the latest job whose frames carried reported angles
};

nlohmann::json ToJson(const HeadRecord& h);
std::expected<HeadRecord, std::string> HeadRecordFromJson(const nlohmann::json& j);

nlohmann::json ToJson(const ZoomCalibration& z);
nlohmann::json ToJson(const CalibrationRecord& r);
std::expected<CalibrationRecord, std::string> CalibrationRecordFromJson(const nlohmann::json& j);

std::string UtcTimestamp();

}  // namespace ptzcal::daemon
