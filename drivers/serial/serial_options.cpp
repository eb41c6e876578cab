#include "drivers/serial/serial_options.h"

namespace ptzcal::drivers {

std::vector<OptionSpec> SerialLineOptions(int default_baud) {
  return {
      RequiredString("device", "serial device; prefer /dev/serial/by-id/..."),
      IntegerOption("baud", "line speed, bits/s", default_baud, 2400, 115200),
      StringOption("framing", "data bits, parity N/E/O, stop bits", "8N1"),
      StringOption("rs485", "RS-485: kernel TIOCSRS485, discard our own echo, or kernel else echo", "off",
                   {"off", "kernel", "echo", "auto"}),
  };
}

OptionIssues CheckSerialLineOptions(const OptionValues& options) {
  OptionIssues issues;
  if (auto s = BaudToSpeed(static_cast<int>(options.Integer("baud"))); !s)
    issues.push_back({"baud", "must be one of 2400, 4800, 9600, 19200, 38400, 57600, 115200, got " +
                                  std::to_string(options.Integer("baud"))});
  if (auto f = ParseFraming(options.String("framing")); !f) issues.push_back({"framing", f.error().message});
  return issues;
}

Result<SerialConfig> SerialConfigFromOptions(const OptionValues& options) {
  SerialConfig c;
  c.path = options.String("device");
  c.baud = static_cast<int>(options.Integer("baud"));
  auto framing = ParseFraming(options.String("framing", "8N1"));
  if (!framing) return std::unexpected(framing.error());
  c.framing = *framing;
  const std::string rs = options.String("rs485", "off");
  if (rs == "kernel") c.rs485 = Rs485Mode::kKernel;
  else if (rs == "echo") c.rs485 = Rs485Mode::kDiscardEcho;
  else if (rs == "auto") c.rs485 = Rs485Mode::kKernelElseEcho;
  else c.rs485 = Rs485Mode::kOff;
  if (auto v = ValidateSerialConfig(c); !v) return std::unexpected(v.error());
  return c;
}

}  // namespace ptzcal::drivers
