// The `simulate` option of the serial drivers, declared once here for every driver the simulated
// cameras can stand in for: `simulate = "visca"` (or `ptzcal ptz --simulate visca`) puts the
// simulated camera of that protocol on a pty and points the real driver at it, over the real
// termios path. The simulated camera knows where it really points, so the synthetic frames can
// follow it.
#pragma once

#include <memory>
#include <string>
#include <string_view>

#include "drivers/common/driver_spec.h"
#include "drivers/sim/sim_device.h"

namespace ptzcal::drivers::sim {

inline constexpr const char* kSimulateKey = "simulate";

// The declaration of `simulate` for a driver of `protocol` (its one choice: "pelco-d" or "visca").
OptionSpec SimulateOption(const std::string& protocol);

// Option values a simulated camera of `protocol` implies when the user gave none (the Pelco-D
// dome's model table is "sim-dome").
OptionInputs SimulationDefaults(std::string_view protocol);

struct Simulation {
  std::unique_ptr<SimDevice> device;
  std::string device_path;  // the pty slave the driver opens
  TruePoseFn true_pose;
};

// Starts the simulated camera of `protocol`, configured like the driver (address, model).
Result<Simulation> StartSimulation(std::string_view protocol, const OptionValues& driver_options);

}  // namespace ptzcal::drivers::sim
