// The UVC entry of the driver table (drivers/registry/registry.h), and the V4L2 frame source's.
#pragma once

#include "drivers/common/driver_spec.h"

namespace ptzcal::drivers {

const PtzDriverSpec& UvcDriverSpec();
const FrameSourceSpec& V4l2FrameSourceSpec();

// A -1/+1 direction option; the rule that it is not 0 is checked by the spec's check.
OptionSpec DirectionOption(std::string key, std::string doc);
void CheckDirection(const OptionValues& options, const std::string& key, OptionIssues* issues);

}  // namespace ptzcal::drivers
