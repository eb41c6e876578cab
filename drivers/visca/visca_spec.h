// The VISCA entries of the driver table (drivers/registry/registry.h): over a serial line
// ("visca") and over IP ("visca-ip").
#pragma once

#include "drivers/common/driver_spec.h"

namespace ptzcal::drivers {

const PtzDriverSpec& ViscaDriverSpec();
const PtzDriverSpec& ViscaIpDriverSpec();

}  // namespace ptzcal::drivers
