// The committed calibration at any zoom: the zoom model of a record (calib/zoom/zoom_model.h, a
// monotone function of the raw zoom position) and the relation between the normalised zoom of the
// protocol and the head's raw position. That relation is the head's: raw = min + zoom (max - min)
// over the raw range it reports, which is how a job chose the raw positions it calibrated. Before
// the head has reported its range, the record's own settings stand in for it (two settings fix a
// line; one setting fixes only itself).
#pragma once

#include <optional>

#include "calib/zoom/zoom_model.h"
#include "daemon/core/calibration_record.h"
#include "daemon/core/error.h"
#include "drivers/ptz_driver.h"

namespace ptzcal::daemon {

Result<calib::ZoomModel> ZoomModelOf(const CalibrationRecord& record);

Result<double> RawFromZoom(double zoom, const CalibrationRecord& record,
                           const std::optional<drivers::PtzCapabilities>& head);
Result<double> ZoomFromRaw(double zoom_raw, const CalibrationRecord& record,
                           const std::optional<drivers::PtzCapabilities>& head);

// The record's calibration at a raw zoom: the zoom model's intrinsics, distortion and standard
// deviations; the encoder scales of the nearest calibrated setting (they are the head's, not the
// lens's); `zoom` from ZoomFromRaw when it is known (else the nearest setting's).
struct ZoomAnswer {
  ZoomCalibration calibration;
  bool extrapolated = false;
  bool zoom_known = false;
};
Result<ZoomAnswer> CalibrationAtRaw(const CalibrationRecord& record, double zoom_raw,
                                    const std::optional<drivers::PtzCapabilities>& head);

}  // namespace ptzcal::daemon
