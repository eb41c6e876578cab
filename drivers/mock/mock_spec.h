// The mock's entries of the driver table (drivers/registry/registry.h): the mock head and the
// synthetic frames that render what it points at. Their settings are the [mock] section of
// ptzcald.toml, passed in DriverContext; neither takes options of its own.
#pragma once

#include "drivers/common/driver_spec.h"

namespace ptzcal::drivers {

const PtzDriverSpec& MockDriverSpec();
const FrameSourceSpec& MockFrameSourceSpec();

}  // namespace ptzcal::drivers
