// The onvif entry of the driver table (drivers/registry/registry.h): IP cameras through ONVIF's
// PTZ service (onvif_driver.h).
#pragma once

#include "drivers/common/driver_spec.h"

namespace ptzcal::drivers {

const PtzDriverSpec& OnvifDriverSpec();

}  // namespace ptzcal::drivers
