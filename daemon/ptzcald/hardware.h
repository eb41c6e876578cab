// Builds the hardware ptzcald owns from its validated configuration, through the driver table
// (drivers/registry/registry.h): the PTZ driver (wrapped in the soft limits decorator, so the
// daemon never commands a move outside them) and the frame source. Nothing here interprets a
// driver's options: the table does. The mock head and the synthetic camera are the default.
#pragma once

#include <memory>
#include <optional>

#include "daemon/core/config.h"
#include "daemon/ptzcald/device_worker.h"
#include "drivers/common/clock.h"
#include "drivers/common/driver_error.h"
#include "drivers/common/driver_options.h"
#include "drivers/common/soft_limits.h"
#include "drivers/mock/mock_ptz.h"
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
drivers::MockPtzOptions MockHeadFromConfig(const MockSection& m);
drivers::SoftLimits SoftLimitsFromConfig(const LimitsSection& l);

// What the drivers may use besides their options (drivers/common/driver_options.h): the clock,
// and system-call fakes for tests. Its mock settings are filled from the configuration.
struct HardwareContext {
  drivers::Clock* clock = &drivers::MonotonicClock();
  drivers::SerialIo* serial_io = nullptr;
  drivers::CanIo* can_io = nullptr;
  drivers::V4l2Io* v4l2_io = nullptr;
};

// Builds (never opens) the devices of a configuration ParseConfig accepted. A failure here is the
// driver's typed error (a simulated camera that cannot get a pty, say), never a configuration
// problem: those are ParseConfig's.
drivers::Result<Hardware> MakeHardware(const Config& config, const HardwareContext& context = {});

}  // namespace ptzcal::daemon
