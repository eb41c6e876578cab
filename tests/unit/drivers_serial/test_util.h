// Helpers shared by the serial driver tests: a temporary directory for stable symlinks, bounded
// polling for a condition, and reading whatever a pty master receives within a time.
#pragma once

#include <poll.h>
#include <stdlib.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <functional>
#include <string>
#include <thread>
#include <optional>
#include <vector>

#include "drivers/ptz_driver.h"

namespace ptzcal::drivers::testing {

class TempDir {
 public:
  TempDir() {
    char tmpl[] = "/tmp/ptzcal-serial-XXXXXX";
    path_ = ::mkdtemp(tmpl);
  }
  ~TempDir() { std::filesystem::remove_all(path_); }
  std::string path(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

// Polls cond every millisecond until it holds or timeout_ms pass; returns whether it held.
inline bool WaitFor(const std::function<bool()>& cond, int timeout_ms) {
  auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  while (std::chrono::steady_clock::now() < deadline) {
    if (cond()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return cond();
}

// Everything the master side receives within window_ms.
inline std::vector<uint8_t> DrainMaster(int fd, int window_ms) {
  std::vector<uint8_t> out;
  auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(window_ms);
  for (;;) {
    auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now()).count();
    if (left <= 0) break;
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(left)) <= 0) break;
    uint8_t buf[256];
    ssize_t n = ::read(fd, buf, sizeof buf);
    if (n > 0) out.insert(out.end(), buf, buf + n);
  }
  return out;
}

// Move builders (designated initialisers of partial structs trip -Wmissing-field-initializers).
inline AbsoluteMove Abs(std::optional<double> pan, std::optional<double> tilt = std::nullopt,
                        std::optional<double> zoom = std::nullopt, std::optional<double> zoom_raw = std::nullopt,
                        double speed = 1.0) {
  AbsoluteMove m;
  m.pan_deg = pan;
  m.tilt_deg = tilt;
  m.zoom = zoom;
  m.zoom_raw = zoom_raw;
  m.speed = speed;
  return m;
}
inline RelativeMove Rel(double pan, double tilt = 0.0, double zoom = 0.0) {
  RelativeMove m;
  m.pan_deg = pan;
  m.tilt_deg = tilt;
  m.zoom = zoom;
  return m;
}
inline ContinuousMove Cont(double pan, double tilt = 0.0, double zoom = 0.0) {
  ContinuousMove m;
  m.pan_speed = pan;
  m.tilt_speed = tilt;
  m.zoom_speed = zoom;
  return m;
}

}  // namespace ptzcal::drivers::testing
