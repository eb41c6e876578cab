// The entry a backend contributes to the driver table (drivers/registry/registry.h), declared
// beside the backend's code: gpsd's gps_type_t for C++, reduced to what configuring a backend
// needs. A name, a one-line summary, the options (drivers/common/driver_options.h), the rules
// between options, and a maker that takes validated options. Makers never open a device (Open()
// does, later): a head that is absent at start is a device error to report, not a refusal.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "drivers/common/driver_error.h"
#include "drivers/common/driver_options.h"
#include "drivers/frame_source.h"
#include "drivers/ptz_driver.h"

namespace ptzcal::drivers {

// Where a head really points (the output side of its axes), when that is known: the mock head and
// the simulated cameras know it, a real head does not. The synthetic frame source renders it.
struct TruePose {
  double pan_deg = 0.0;
  double tilt_deg = 0.0;
  double zoom = 0.0;  // normalised
};
using TruePoseFn = std::function<TruePose()>;

struct PtzDriverSpec {
  std::string name;     // [ptz] driver, `ptzcal ptz --driver`
  std::string summary;  // one line
  std::vector<OptionSpec> options;
  // The protocol of the camera drivers/sim can simulate for this driver on a pty ("pelco-d",
  // "visca"), which adds its `simulate` option; empty when there is none.
  std::string simulation;
  // Rules between options (checked after each option is valid on its own); may be null.
  OptionIssues (*check)(const OptionValues& options) = nullptr;
  // Builds the driver from validated options; does not open it.
  Result<std::unique_ptr<PtzDriver>> (*make)(const OptionValues& options, const DriverContext& context) = nullptr;
  // For a head whose true pose is known (the mock): reads it from the driver `make` built.
  TruePoseFn (*true_pose)(PtzDriver& made) = nullptr;
};

struct FrameSourceSpec {
  std::string name;     // [frames] source
  std::string summary;  // one line
  std::vector<OptionSpec> options;
  OptionIssues (*check)(const OptionValues& options) = nullptr;
  // True when the source renders where the head really points, so it needs a head whose true pose
  // is known (the mock head, or a simulated camera).
  bool needs_true_pose = false;
  Result<std::unique_ptr<FrameSource>> (*make)(const OptionValues& options, const DriverContext& context,
                                               TruePoseFn true_pose) = nullptr;
};

}  // namespace ptzcal::drivers
