#include "daemon/ptzcald/zoom_query.h"

#include <cmath>
#include <string>

namespace ptzcal::daemon {
namespace {

// A line zoom -> raw: raw = raw0 + zoom * span.
struct ZoomLine {
  double raw0 = 0.0;
  double span = 0.0;
};

std::optional<ZoomLine> LineOf(const CalibrationRecord& record, const std::optional<drivers::PtzCapabilities>& head) {
  if (head && head->has_zoom && head->zoom_raw.max != head->zoom_raw.min)
    return ZoomLine{head->zoom_raw.min, head->zoom_raw.max - head->zoom_raw.min};
  if (record.zooms.size() >= 2) {
    const ZoomCalibration& a = record.zooms.front();
    const ZoomCalibration& b = record.zooms.back();
    if (b.zoom != a.zoom && b.zoom_raw != a.zoom_raw) {
      const double span = (b.zoom_raw - a.zoom_raw) / (b.zoom - a.zoom);
      return ZoomLine{a.zoom_raw - a.zoom * span, span};
    }
  }
  return std::nullopt;
}

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

}  // namespace

Result<calib::ZoomModel> ZoomModelOf(const CalibrationRecord& record) {
  std::vector<calib::ZoomSetting> settings;
  for (const ZoomCalibration& z : record.zooms) settings.push_back({z.zoom_raw, z.intrinsics, z.distortion, z.stddev});
  auto model = calib::ZoomModel::Fit(std::move(settings));
  if (!model) return MakeError(Errc::kInternal, "zoom model: " + model.error().ToString());
  return std::move(*model);
}

Result<double> RawFromZoom(double zoom, const CalibrationRecord& record,
                           const std::optional<drivers::PtzCapabilities>& head) {
  if (auto line = LineOf(record, head)) return line->raw0 + zoom * line->span;
  for (const ZoomCalibration& z : record.zooms)
    if (z.zoom == zoom) return z.zoom_raw;
  return MakeError(Errc::kBadArgument, "argument 'zoom': the head has not reported its raw zoom range and the "
                                       "calibration holds no setting at zoom " + Num(zoom) + "; ask by zoom_raw");
}

Result<double> ZoomFromRaw(double zoom_raw, const CalibrationRecord& record,
                           const std::optional<drivers::PtzCapabilities>& head) {
  if (auto line = LineOf(record, head)) return (zoom_raw - line->raw0) / line->span;
  for (const ZoomCalibration& z : record.zooms)
    if (z.zoom_raw == zoom_raw) return z.zoom;
  return MakeError(Errc::kBadArgument, "the normalised zoom of zoom_raw " + Num(zoom_raw) + " is unknown");
}

Result<ZoomAnswer> CalibrationAtRaw(const CalibrationRecord& record, double zoom_raw,
                                    const std::optional<drivers::PtzCapabilities>& head) {
  if (record.zooms.empty()) return MakeError(Errc::kNoCalibration, "the calibration holds no zoom setting");
  auto model = ZoomModelOf(record);
  if (!model) return std::unexpected(model.error());
  const calib::ZoomModelQuery q = model->At(zoom_raw);
  const ZoomCalibration* nearest = &record.zooms.front();
  for (const ZoomCalibration& z : record.zooms)
    if (std::abs(z.zoom_raw - zoom_raw) < std::abs(nearest->zoom_raw - zoom_raw)) nearest = &z;
  ZoomAnswer a;
  a.calibration = *nearest;
  a.calibration.zoom_raw = zoom_raw;
  a.calibration.intrinsics = q.intrinsics;
  a.calibration.distortion = q.distortion;
  a.calibration.stddev = q.stddev;
  a.extrapolated = q.extrapolated;
  if (auto zoom = ZoomFromRaw(zoom_raw, record, head)) {
    a.calibration.zoom = *zoom;
    a.zoom_known = true;
  }
  return a;
}

}  // namespace ptzcal::daemon
