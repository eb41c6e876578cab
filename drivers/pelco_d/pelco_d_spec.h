// The Pelco-D entry of the driver table (drivers/registry/registry.h).
#pragma once

#include "drivers/common/driver_spec.h"

namespace ptzcal::drivers {

const PtzDriverSpec& PelcoDDriverSpec();

}  // namespace ptzcal::drivers
