// Per-model VISCA tables: position nibble width, counts per degree and their sign, hardware
// ranges, speed maxima, zoom full scale and, where the maker publishes it, the zoom
// position-to-magnification curve. Converting through these tables (never constants) is
// docs/hardware-protocols.md §3.7 and §7.5.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "drivers/common/driver_error.h"
#include "drivers/visca/visca_codec.h"

namespace ptzcal::drivers::visca {

struct ViscaModel {
  std::string name;
  Layout layout;
  double pan_counts_per_deg = 1.0;
  double tilt_counts_per_deg = 1.0;
  int pan_sign = +1;   // +1: positive counts pan right (the project's positive pan)
  int tilt_sign = +1;  // +1: positive counts tilt up
  int32_t pan_min = 0, pan_max = 0;    // counts (hardware end stops)
  int32_t tilt_min = 0, tilt_max = 0;
  uint8_t max_pan_speed = 0x18;
  uint8_t max_tilt_speed = 0x14;
  double max_pan_dps = 0.0;   // degrees per second at max_pan_speed (0 when unknown)
  double max_tilt_dps = 0.0;
  uint16_t zoom_tele = 0x4000;  // normalised zoom 1 (optical tele)
  uint16_t zoom_max = 0x4000;   // highest raw position (digital zoom beyond zoom_tele)
  // (raw zoom position, magnification) in increasing order; empty where nothing is published.
  std::vector<std::pair<uint16_t, double>> zoom_magnification;
  std::string notes;  // provenance of the numbers

  double PanDeg(int32_t counts) const { return pan_sign * counts / pan_counts_per_deg; }
  double TiltDeg(int32_t counts) const { return tilt_sign * counts / tilt_counts_per_deg; }
  int32_t PanCounts(double deg) const;
  int32_t TiltCounts(double deg) const;
  double PanMinDeg() const;
  double PanMaxDeg() const;
  double TiltMinDeg() const;
  double TiltMaxDeg() const;
  // Interpolates zoom_magnification linearly; kNotSupported when the table is empty.
  Result<double> Magnification(uint16_t zoom_raw) const;
};

// "evi-d70", "brc-h700", "ptzoptics".
std::optional<ViscaModel> FindViscaModel(const std::string& name);
std::vector<std::string> ViscaModelNames();

}  // namespace ptzcal::drivers::visca
