// The CiA 402 entry of the driver table (drivers/registry/registry.h).
#pragma once

#include "drivers/common/driver_spec.h"

namespace ptzcal::drivers {

const PtzDriverSpec& Cia402DriverSpec();

}  // namespace ptzcal::drivers
