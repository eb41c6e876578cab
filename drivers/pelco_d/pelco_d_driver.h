// PelcoDDriver: the PtzDriver for Pelco-D heads and domes on a SerialPort. Per-model tables
// convert degrees to the device's 0.01-degree words with its direction and tilt conventions,
// presets are checked against a per-device whitelist, replies are matched by their response
// opcode (an RS-485 echo of a query is itself a checksum-valid frame), partial frames are dropped
// after an idle gap, queries are retried, a lost device is reopened, and a dead-man timer stops a
// continuous move when no new command arrives in time (Pelco motion latches for > 30 s).
//
// Implements docs/hardware-protocols.md §2 (and §1 through SerialPort), §7.1-7.5.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "drivers/pelco_d/pelco_d_codec.h"
#include "drivers/ptz_driver.h"
#include "drivers/serial/serial_port.h"

namespace ptzcal::drivers {

// How a model maps angles to the 16-bit words of 0x4B/0x4D and their 0x59/0x5B replies. Pan and
// tilt words are hundredths of a degree wrapped to [0, 36000); value = wrap(sign * 100 * angle).
// BIT-CCTV-style domes send an upward tilt a as 36000 - 100 a, i.e. tilt_sign = -1 (§2.6).
struct PelcoDModel {
  std::string name = "generic";
  int pan_sign = +1;   // +1: a growing pan word turns right (the project's positive pan)
  int tilt_sign = +1;  // +1: a small positive tilt word is above the horizon
  AxisRange pan_deg{-180.0, 180.0};
  AxisRange tilt_deg{-90.0, 90.0};
  uint16_t zoom_tele_raw = 0xFFFF;  // 0x4F/0x5D word at full tele (a Bosch MIC-550 tops out ~0x8540)
  double max_pan_dps = 100.0;       // at speed 0x3F
  double max_tilt_dps = 60.0;
  std::optional<uint8_t> turbo_code;  // 0x40 or 0xFF on devices that have turbo; never by default
  std::vector<int> preset_whitelist;  // presets this device may set/recall/clear (others refused)
  bool reports_position = true;       // answers 0x51/0x53/0x55
};

// Models known to the driver: "generic", "bit-cctv" (tilt up = 36000 - 100 a), "sim-dome" (the
// simulated dome of drivers/sim, presets 1..32).
std::optional<PelcoDModel> FindPelcoDModel(const std::string& name);
std::vector<std::string> PelcoDModelNames();

struct PelcoDOptions {
  SerialConfig serial = DefaultSerial();  // 2400 baud 8N1
  static SerialConfig DefaultSerial() {
    SerialConfig c;
    c.baud = 2400;
    return c;
  }
  uint8_t address = 1;
  PelcoDModel model;
  bool expect_replies = true;   // false on one-way links: Position() dead-reckons
  int reply_timeout_ms = 100;   // per query attempt
  int query_retries = 2;        // queries are idempotent: retried after a timeout or garbage
  int reconnect_wait_ms = 1000; // how long a call waits for a vanished device to come back
  int deadman_ms = 0;           // > 0: a continuous move is stopped after this long without a command
  int idle_poll_ms = 30;        // WaitIdle: time between position polls
  int idle_gap_ms = 0;          // partial frame dropped after this silence; 0: 4 byte-times, >= 2 ms
};

class PelcoDDriver final : public PtzDriver {
 public:
  // The timeouts run on `clock` (which must outlive the driver), but for the dead-man stop, a
  // thread of its own on the real monotonic clock.
  explicit PelcoDDriver(PelcoDOptions options, SerialIo& io = SystemSerialIo(), Clock* clock = &MonotonicClock());
  ~PelcoDDriver() override;

  std::string Name() const override;
  Result<void> Open() override;
  void Close() override;
  bool IsOpen() const override;
  PtzCapabilities Capabilities() const override;
  Result<void> MoveAbsolute(const AbsoluteMove& move) override;
  Result<void> MoveRelative(const RelativeMove& move) override;
  Result<void> MoveContinuous(const ContinuousMove& move) override;
  Result<void> Stop() override;
  Result<void> Home() override;
  Result<PtzPosition> Position() override;
  Result<void> WaitIdle(int timeout_ms) override;

  // Presets (checked against the model's whitelist; nothing is sent for another number).
  Result<void> SetPreset(int preset);
  Result<void> GoToPreset(int preset);
  Result<void> ClearPreset(int preset);
  // Sends any frame (for bring-up); the address is replaced by the configured one.
  Result<void> SendRaw(pelco_d::Frame frame);

  int reconnect_count() const { return port_.reconnect_count(); }
  int deadman_stops() const;

  // Conversions of the model's tables (public for tests and the simulator).
  static uint16_t PanWord(const PelcoDModel& m, double pan_deg);
  static uint16_t TiltWord(const PelcoDModel& m, double tilt_deg);
  static double PanDeg(const PelcoDModel& m, uint16_t word);
  static double TiltDeg(const PelcoDModel& m, uint16_t word);

 private:
  Result<void> Ready();  // open, or reopened within reconnect_wait_ms
  Result<void> Send(const pelco_d::Frame& frame);
  Result<uint16_t> Query(pelco_d::Op query, pelco_d::Op response);
  Result<uint16_t> QueryOnce(pelco_d::Op query, pelco_d::Op response);
  Result<void> CheckPreset(int preset) const;
  void ArmDeadman(bool moving);
  void DeadmanLoop();

  PelcoDOptions options_;
  Clock* clock_;
  SerialPort port_;
  pelco_d::StreamDecoder decoder_;
  mutable std::mutex mutex_;  // the port and state: the dead-man thread sends Stop through it
  std::condition_variable deadman_cv_;
  std::thread deadman_thread_;
  bool deadman_quit_ = false;
  std::optional<std::chrono::steady_clock::time_point> deadman_deadline_;
  int deadman_stops_ = 0;
  bool opened_ = false;
  // Dead reckoning for one-way links.
  PtzPosition commanded_;
};

}  // namespace ptzcal::drivers
