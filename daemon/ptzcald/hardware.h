// Builds the hardware ptzcald owns from its configuration: the PTZ driver (wrapped in the soft
// limits decorator, so the daemon never commands a move outside them) and the frame source. The
// mock head and the synthetic camera are the default; real drivers are picked by [ptz] driver and
// [frames] source. Everything else in the daemon is the same code for mock and real hardware.
#pragma once

#include <expected>
#include <memory>
#include <string>

#include "daemon/core/config.h"
#include "daemon/ptzcald/device_worker.h"
#include "drivers/common/clock.h"
#include "drivers/common/soft_limits.h"
#include "drivers/mock/synthetic_frame_source.h"

namespace ptzcal::drivers::sim {
class SimDevice;
}

namespace ptzcal::daemon {

struct Hardware {
  Hardware();
  ~Hardware();
  Hardware(Hardware&&) noexcept;
  Hardware& operator=(Hardware&&) noexcept;

  std::unique_ptr<DeviceWorker> worker;
  // [ptz] simulate: the simulated camera on a pty that the real serial driver talks to. It must
  // outlive the worker (whose driver and frame source use it): whoever takes the worker out of
  // this struct destroys it before the Hardware.
  std::unique_ptr<drivers::sim::SimDevice> simulated;
  // The mock's hidden truth, when the mock camera is in use (for the demo and the tests).
  std::optional<drivers::SyntheticCamera> mock_truth;
  drivers::MockPtzOptions mock_head;
};

drivers::SyntheticCamera MockCameraFromConfig(const MockSection& m);
drivers::SoftLimits SoftLimitsFromConfig(const LimitsSection& l);

std::expected<Hardware, std::string> MakeHardware(const Config& config, drivers::Clock* clock = &drivers::SteadyClock());

}  // namespace ptzcal::daemon
