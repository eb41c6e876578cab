#include "drivers/visca/visca_models.h"

#include <algorithm>
#include <cmath>

namespace ptzcal::drivers::visca {

int32_t ViscaModel::PanCounts(double deg) const { return static_cast<int32_t>(std::lround(pan_sign * deg * pan_counts_per_deg)); }
int32_t ViscaModel::TiltCounts(double deg) const { return static_cast<int32_t>(std::lround(tilt_sign * deg * tilt_counts_per_deg)); }
double ViscaModel::PanMinDeg() const { return std::min(PanDeg(pan_min), PanDeg(pan_max)); }
double ViscaModel::PanMaxDeg() const { return std::max(PanDeg(pan_min), PanDeg(pan_max)); }
double ViscaModel::TiltMinDeg() const { return std::min(TiltDeg(tilt_min), TiltDeg(tilt_max)); }
double ViscaModel::TiltMaxDeg() const { return std::max(TiltDeg(tilt_min), TiltDeg(tilt_max)); }

Result<double> ViscaModel::Magnification(uint16_t zoom_raw) const {
  if (zoom_magnification.empty())
    return MakeError(Errc::kNotSupported, "no published zoom magnification curve for " + name);
  const auto& t = zoom_magnification;
  if (zoom_raw <= t.front().first) return t.front().second;
  if (zoom_raw >= t.back().first) return t.back().second;
  for (size_t i = 1; i < t.size(); ++i) {
    if (zoom_raw <= t[i].first) {
      double a = (zoom_raw - t[i - 1].first) / static_cast<double>(t[i].first - t[i - 1].first);
      return t[i - 1].second + a * (t[i].second - t[i - 1].second);
    }
  }
  return t.back().second;
}

std::optional<ViscaModel> FindViscaModel(const std::string& name) {
  ViscaModel m;
  m.name = name;
  if (name == "evi-d70") {
    // EVI-D70 technical manual p.51 [11]: +0.075 deg = 0001, +90 deg = 04B0 (1200 counts),
    // pan F725..08DB (-170..+170 deg), tilt FE70..04B0 (-30..+90 deg, image flip off), zoom
    // 0000 wide .. 4000 optical tele .. 7AC0 digital tele; speeds 01..18 / 01..14 [18].
    m.layout = {4, 4, false};
    m.pan_counts_per_deg = 1200.0 / 90.0;
    m.tilt_counts_per_deg = 1200.0 / 90.0;
    m.pan_min = -2267;
    m.pan_max = 2267;
    m.tilt_min = -400;
    m.tilt_max = 1200;
    m.max_pan_speed = 0x18;
    m.max_tilt_speed = 0x14;
    m.max_pan_dps = 100.0;  // maker's spec sheet figure, not in our protocol sources
    m.max_tilt_dps = 90.0;
    m.zoom_tele = 0x4000;
    m.zoom_max = 0x7AC0;
    m.notes = "hardware-protocols.md §3.7 [11][18]; the zoom ratio table of the manual is not in our sources";
    return m;
  }
  if (name == "brc-h700") {
    // BRC-H700 command list [15]: 5-nibble pan, one speed for both axes in absolute moves, the
    // limit table puts 0x08A58 at the LEFT end (positive = left) and 0xF75A8 at the right end;
    // tilt up end 0x493D, down end 0xE796; speeds up to 18 for both axes. 0x08A58 = 35416
    // counts for 170 deg.
    m.layout = {5, 4, true};
    m.pan_counts_per_deg = 35416.0 / 170.0;
    m.tilt_counts_per_deg = 35416.0 / 170.0;
    m.pan_sign = -1;
    m.pan_min = -35416;
    m.pan_max = 35416;
    m.tilt_min = -6250;
    m.tilt_max = 0x493D;
    m.max_pan_speed = 0x18;
    m.max_tilt_speed = 0x18;
    m.zoom_tele = 0x4000;
    m.zoom_max = 0x4000;
    m.notes = "hardware-protocols.md §3.7 [15]; degrees per second not published in our sources";
    return m;
  }
  if (name == "ptzoptics") {
    // visca_over_ip docs [6]: pan DE00..2200, tilt FC00..1200 (flip on), zoom 0..4000; the
    // ranges give 51.2 counts per degree for +-170 deg pan / +90 deg tilt.
    m.layout = {4, 4, false};
    m.pan_counts_per_deg = 51.2;
    m.tilt_counts_per_deg = 51.2;
    m.pan_min = -0x2200;
    m.pan_max = 0x2200;
    m.tilt_min = -0x0400;
    m.tilt_max = 0x1200;
    m.max_pan_speed = 0x18;
    m.max_tilt_speed = 0x14;
    m.zoom_tele = 0x4000;
    m.zoom_max = 0x4000;
    m.notes = "hardware-protocols.md §3.7 [6]; replies may come from A0 (firmware quirk [5 #57])";
    return m;
  }
  return std::nullopt;
}

std::vector<std::string> ViscaModelNames() { return {"evi-d70", "brc-h700", "ptzoptics"}; }

}  // namespace ptzcal::drivers::visca
