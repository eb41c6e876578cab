// SimPelcoDDome: a simulated Pelco-D dome on a pty (see sim_device.h): standard drive commands
// with latched motion, stop, the extended absolute pan/tilt/zoom set and the 0x51/0x53/0x55
// queries answered with 0x59/0x5B/0x5D, presets, zoom speed, the 18-byte part-number reply, and
// optionally the 4-byte general reply to every other command. Positions are hundredths of a degree
// (one encoder step) with the direction conventions of a PelcoDModel (pan_sign, tilt_sign).
#pragma once

#include <array>
#include <map>
#include <string>

#include "drivers/pelco_d/pelco_d_codec.h"
#include "drivers/sim/motion.h"
#include "drivers/sim/sim_device.h"

namespace ptzcal::drivers::sim {

struct SimPelcoDOptions {
  uint8_t address = 1;
  int pan_sign = +1;  // the dome's word convention, as PelcoDModel
  int tilt_sign = +1;
  AxisParams pan{.max_speed = 120.0, .accel = 600.0, .min = -180.0, .max = 180.0, .settle_s = 0.02};
  AxisParams tilt{.max_speed = 90.0, .accel = 600.0, .min = -90.0, .max = 30.0, .settle_s = 0.02};
  AxisParams zoom{.max_speed = 40000.0, .accel = 200000.0, .min = 0.0, .max = 0x8540, .settle_s = 0.02};
  bool answer_queries = true;
  bool general_replies = false;  // send FF aa alarm cs after every non-query command
  std::string part_number = "SIMDOME-1";
  std::string link_path;
};

class SimPelcoDDome final : public SimDevice {
 public:
  explicit SimPelcoDDome(SimPelcoDOptions options = {});
  ~SimPelcoDDome() override;

  // The true state, in the project's degrees (pan right, tilt up positive).
  double pan_deg() const;
  double tilt_deg() const;
  double zoom_raw() const;
  bool moving() const;
  void SetPose(double pan_deg, double tilt_deg, double zoom_raw = 0.0);
  std::vector<pelco_d::Frame> frames_received() const;  // every valid frame for our address
  int last_speed_pan() const;  // last drive pan speed byte

 protected:
  void OnBytes(std::span<const uint8_t> bytes) override;
  void OnTick(double dt_s) override;
  bool Busy() const override;

 private:
  void Handle(const pelco_d::Frame& f);
  uint16_t Word(double deg, int sign) const;

  SimPelcoDOptions options_;
  pelco_d::StreamDecoder decoder_;
  SimAxis pan_, tilt_, zoom_;
  int zoom_speed_ = 3;
  std::map<int, std::array<double, 3>> presets_;
  std::vector<pelco_d::Frame> received_;
  int last_speed_pan_ = 0;
};

}  // namespace ptzcal::drivers::sim
