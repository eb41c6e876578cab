// Pty: a pseudo-terminal pair for the simulated cameras (drivers/sim) and the driver tests. The
// simulated device owns the master side; the driver opens the slave path with the real termios
// SerialPort, so the code under test is the code that runs on hardware. A stable symlink (as
// /dev/serial/by-id gives for a USB adapter) can be pointed at the current slave, so a test can
// hang the line up and make it "re-enumerate" as a new /dev/pts/N (hardware-protocols.md §1.4).
#pragma once

#include <string>

#include "drivers/common/driver_error.h"
#include "drivers/common/unique_fd.h"

namespace ptzcal::drivers {

class Pty {
 public:
  // openpty(); the slave is put in raw mode at once (the default termios echoes and rewrites CR),
  // the master is non-blocking. The slave fd stays open inside Pty so the master never sees a
  // hang-up while the driver reconnects.
  static Result<Pty> Create();

  int master() const { return master_.get(); }
  const std::string& slave_path() const { return slave_path_; }
  bool valid() const { return master_.valid(); }

  // Closes both sides: a driver holding the slave sees EIO / POLLHUP, and the /dev/pts node goes.
  void HangUp();

 private:
  UniqueFd master_;
  UniqueFd slave_;
  std::string slave_path_;
};

// Atomically makes link_path a symlink to target (symlink to a temporary name, then rename).
Result<void> PointSymlink(const std::string& link_path, const std::string& target);

}  // namespace ptzcal::drivers
