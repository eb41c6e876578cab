// The driver table: every PTZ driver and frame source this build has, each declared beside its
// code (drivers/*/..._spec.h), listed here once in the manner of gpsd's driver table. The daemon's
// configuration ([ptz], [frames]), `ptzcal ptz` and the documentation read this table as equals:
// what an option is called, its type and range, and how the backend is made.
//
// Checking is separate from making: ValidatePtzOptions/ValidateFrameOptions and CheckPairing touch
// no device and start nothing (ptzcald --check-config runs them); MakePtzBackend/MakeFrameSource
// build the backends from what they validated, and never open a device (an absent head is a
// device error reported later, not a refusal to start).
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "drivers/common/driver_error.h"
#include "drivers/common/driver_options.h"
#include "drivers/common/driver_spec.h"

namespace ptzcal::drivers {

namespace sim {
class SimDevice;
}

// The table, in the order documentation lists it.
const std::vector<const PtzDriverSpec*>& PtzDriverTable();
const std::vector<const FrameSourceSpec*>& FrameSourceTable();
const PtzDriverSpec* FindPtzDriver(std::string_view name);
const FrameSourceSpec* FindFrameSource(std::string_view name);
std::vector<std::string> PtzDriverNames();
std::vector<std::string> FrameSourceNames();

// The options a user may give a driver: its own, and `simulate` (drivers/sim) for a driver whose
// camera can be simulated.
std::vector<OptionSpec> PtzDriverOptions(const PtzDriverSpec& spec);

// Every option on its own (type, range, choices, required), then the driver's rules between
// options and those of `simulate` (it provides the device; it must name the driver's protocol).
// Issues name the option by key.
std::variant<OptionValues, OptionIssues> ValidatePtzOptions(const PtzDriverSpec& spec, const OptionInputs& inputs);
std::variant<OptionValues, OptionIssues> ValidateFrameOptions(const FrameSourceSpec& spec, const OptionInputs& inputs);

// Whether the true pose of the head these options build is known (the mock, a simulated camera).
bool KnowsTruePose(const PtzDriverSpec& spec, const OptionValues& options);

// The rule between a head and a frame source: frames rendered where the head really points need
// a head whose true pose is known. The message, when the pair cannot work.
std::optional<std::string> CheckPairing(const PtzDriverSpec& ptz, const OptionValues& ptz_options,
                                        const FrameSourceSpec& frames);

struct PtzBackend {
  PtzBackend();
  ~PtzBackend();
  PtzBackend(PtzBackend&&) noexcept;
  PtzBackend& operator=(PtzBackend&&) noexcept;

  // The simulated camera the driver talks to, when `simulate` is set. Declared before the driver
  // so that it outlives it; whoever moves the driver out must keep this alive longer.
  std::unique_ptr<sim::SimDevice> simulated;
  std::unique_ptr<PtzDriver> driver;
  TruePoseFn true_pose;  // empty for a real head
};

// Builds the driver from options ValidatePtzOptions returned (starting the simulated camera when
// `simulate` is set). The driver's own typed error comes back unchanged.
Result<PtzBackend> MakePtzBackend(const PtzDriverSpec& spec, const OptionValues& options, const DriverContext& context);
Result<std::unique_ptr<FrameSource>> MakeFrameSource(const FrameSourceSpec& spec, const OptionValues& options,
                                                     const DriverContext& context, TruePoseFn true_pose);

// The options of a table entry as a Markdown table (key, type, default, meaning), as
// docs/config.md shows them; and as `ptzcal ptz --help` lists them (--flag VALUE  doc).
std::string FormatOptionsMarkdown(const std::vector<OptionSpec>& options);
std::string FormatOptionsHelp(const std::vector<OptionSpec>& options);

}  // namespace ptzcal::drivers
