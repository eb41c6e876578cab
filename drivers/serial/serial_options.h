// The options every serial PTZ driver shares (device, baud, framing, rs485), declared once for
// the driver table (drivers/common/driver_spec.h), and their translation into a SerialConfig.
#pragma once

#include <vector>

#include "drivers/common/driver_error.h"
#include "drivers/common/driver_options.h"
#include "drivers/serial/serial_port.h"

namespace ptzcal::drivers {

// device (required), baud (default_baud), framing, rs485.
std::vector<OptionSpec> SerialLineOptions(int default_baud);
// The rules a type and a range cannot say: a baud rate termios has, a framing that parses.
OptionIssues CheckSerialLineOptions(const OptionValues& options);
Result<SerialConfig> SerialConfigFromOptions(const OptionValues& options);

}  // namespace ptzcal::drivers
