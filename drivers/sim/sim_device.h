// SimDevice: the common part of the simulated serial cameras. It owns the master side of a pty
// (drivers/serial/pty.h) and a thread that reads what the driver sends, advances the motion model,
// and writes the scheduled replies, with the link-level fault injection every protocol shares:
// bytes lost in either direction, garbage before replies, late and missing replies, an RS-485
// echo of every byte received, and a hang-up followed by the device "re-enumerating" on a new
// pty behind the same stable symlink. Everything exchanged can be recorded as a transcript.
//
// Used by the driver tests, the `ptzcal ptz --simulate` CLI and (later) the daemon's fake mode;
// see docs/serial.md. The simulated cameras of the serial drivers.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <mutex>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "drivers/common/driver_error.h"
#include "drivers/common/unique_fd.h"
#include "drivers/serial/pty.h"
#include "drivers/sim/transcript.h"

namespace ptzcal::drivers::sim {

using SimClock = std::chrono::steady_clock;

struct LinkFaults {
  int drop_received_bytes = 0;   // the next N bytes from the controller are lost on the wire
  int drop_sent_bytes = 0;       // the next N bytes the device sends are lost
  int garbage_replies = 0;       // the next N replies are preceded by `garbage`
  std::vector<uint8_t> garbage = {0x13, 0x00, 0xA5, 0x7E, 0x11};
  int mute_replies = 0;          // the next N replies are never sent
  int reply_delay_ms = 0;        // every reply is sent this much later
  bool rs485_echo = false;       // every byte received comes straight back first (2-wire RS-485)
};

class SimDevice {
 public:
  // link_path: when not empty, a symlink kept pointing at the current pty slave (a stand-in for
  // /dev/serial/by-id); it survives HangUp()/Reappear().
  explicit SimDevice(std::string link_path = "");
  virtual ~SimDevice();
  SimDevice(const SimDevice&) = delete;
  SimDevice& operator=(const SimDevice&) = delete;

  Result<void> Start();
  void Shutdown();  // stops the thread (derived destructors call it first)

  // The path a driver should open: link_path if given, else the pty slave.
  std::string device_path() const;
  std::string slave_path() const;

  void HangUp();             // closes the pty (the driver's fd sees EIO / POLLHUP), removes the link
  Result<void> Reappear();   // a new pty, the symlink re-pointed at it

  void SetLinkFaults(const LinkFaults& faults);
  LinkFaults link_faults() const;

  void SetRecording(bool on);
  Transcript TakeTranscript();  // the lines recorded so far, cleared
  uint64_t bytes_received() const;

 protected:
  // Called on the device thread with mutex_ held.
  virtual void OnBytes(std::span<const uint8_t> bytes) = 0;
  virtual void OnTick(double dt_s) = 0;
  virtual bool Busy() const = 0;  // in motion: tick every 2 ms instead of 20 ms (at rest: no tick)

  // Schedules a reply (mutex_ held); link faults are applied here.
  void Reply(std::vector<uint8_t> bytes, int delay_ms = 0);
  void RecordReceived(const std::vector<uint8_t>& frame);  // a '>' line for a frame decoded
  mutable std::mutex mutex_;

 private:
  void Loop();
  void Wake();
  void FlushDue(SimClock::time_point now);

  std::string link_path_;
  Pty pty_;
  UniqueFd wake_fd_;  // eventfd: interrupts poll for Shutdown/HangUp
  std::thread thread_;
  bool quit_ = false;
  LinkFaults faults_;
  std::multimap<SimClock::time_point, std::vector<uint8_t>> outbox_;
  std::vector<uint8_t> write_backlog_;
  bool recording_ = false;
  Transcript transcript_;
  uint64_t bytes_received_ = 0;
  SimClock::time_point last_tick_{};
};

}  // namespace ptzcal::drivers::sim
