// The JSON shapes of ptzcald's replies and events that are built from daemon types: positions,
// capabilities, limits, a zoom-model answer, drift. One function per shape, so that `status`, the
// events and `move` say the same thing the same way (docs/protocol.md names every field).
#pragma once

#include <nlohmann/json.hpp>

#include "daemon/core/calibration_record.h"
#include "daemon/core/config.h"
#include "daemon/ptzcald/vision.h"
#include "drivers/ptz_driver.h"

namespace ptzcal::daemon {

nlohmann::json PositionJson(const drivers::PtzPosition& p);
nlohmann::json CapabilitiesJson(const drivers::PtzCapabilities& k);
nlohmann::json LimitsJson(const LimitsSection& l);
// The `at` object of a `calibration` reply at one zoom: a zoom setting's fields without those that
// belong to a measurement (rms_px, frames), plus `interpolated` and `extrapolated`.
nlohmann::json ZoomAnswerJson(const ZoomCalibration& z, bool extrapolated);
nlohmann::json DriftEventJson(const DriftMeasurement& m, double threshold_px, bool over_threshold, std::string_view action);

}  // namespace ptzcal::daemon
