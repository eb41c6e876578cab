#include "daemon/ptzcald/json_shapes.h"

namespace ptzcal::daemon {

nlohmann::json PositionJson(const drivers::PtzPosition& p) {
  return {{"pan_deg", p.pan_deg}, {"tilt_deg", p.tilt_deg}, {"zoom", p.zoom}, {"zoom_raw", p.zoom_raw}, {"moving", p.moving}};
}

nlohmann::json CapabilitiesJson(const drivers::PtzCapabilities& k) {
  return {{"pan_min_deg", k.pan_deg.min},   {"pan_max_deg", k.pan_deg.max},     {"tilt_min_deg", k.tilt_deg.min},
          {"tilt_max_deg", k.tilt_deg.max}, {"pan_step_deg", k.pan_step_deg},   {"tilt_step_deg", k.tilt_step_deg},
          {"has_zoom", k.has_zoom},         {"reports_position", k.reports_position},
          {"zoom_raw_min", k.zoom_raw.min}, {"zoom_raw_max", k.zoom_raw.max}};
}

nlohmann::json LimitsJson(const LimitsSection& l) {
  return {{"pan_min_deg", l.pan_min_deg},   {"pan_max_deg", l.pan_max_deg}, {"tilt_min_deg", l.tilt_min_deg},
          {"tilt_max_deg", l.tilt_max_deg}, {"zoom_min", l.zoom_min},       {"zoom_max", l.zoom_max}};
}

nlohmann::json ZoomAnswerJson(const ZoomCalibration& z, bool extrapolated) {
  nlohmann::json j = ToJson(z);
  j.erase("rms_px");
  j.erase("frames");
  j["interpolated"] = true;
  j["extrapolated"] = extrapolated;
  return j;
}

nlohmann::json DriftEventJson(const DriftMeasurement& m, double threshold_px, bool over_threshold, std::string_view action) {
  return {{"disagreement_px", m.disagreement_px},
          {"matches", m.matches},
          {"threshold_px", threshold_px},
          {"over_threshold", over_threshold},
          {"action", action}};
}

}  // namespace ptzcal::daemon
