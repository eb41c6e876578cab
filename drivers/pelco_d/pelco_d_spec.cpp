#include "drivers/pelco_d/pelco_d_spec.h"

#include "drivers/pelco_d/pelco_d_driver.h"
#include "drivers/serial/serial_options.h"

namespace ptzcal::drivers {
namespace {

std::vector<std::string> ModelChoices() { return PelcoDModelNames(); }

Result<std::unique_ptr<PtzDriver>> MakePelcoD(const OptionValues& o, const DriverContext& context) {
  PelcoDOptions p;
  auto serial = SerialConfigFromOptions(o);
  if (!serial) return std::unexpected(serial.error());
  p.serial = *serial;
  p.address = static_cast<uint8_t>(o.Integer("address"));
  auto model = FindPelcoDModel(o.String("model"));
  if (!model) return MakeError(Errc::kInvalidArgument, "unknown Pelco-D model '" + o.String("model") + "'");
  p.model = *model;
  p.expect_replies = !o.Boolean("one_way");
  p.deadman_ms = static_cast<int>(o.Integer("deadman_ms"));
  SerialIo& io = context.serial_io ? *context.serial_io : SystemSerialIo();
  return std::unique_ptr<PtzDriver>(std::make_unique<PelcoDDriver>(p, io, context.clock));
}

}  // namespace

const PtzDriverSpec& PelcoDDriverSpec() {
  static const PtzDriverSpec spec = [] {
    PtzDriverSpec s;
    s.name = "pelco-d";
    s.summary = "Pelco-D over a serial line (2400 8N1 by default)";
    s.options = SerialLineOptions(2400);
    s.options.push_back(IntegerOption("address", "the dome's address", 1, 1, 255));
    s.options.push_back(StringOption("model", "per-model table: angle words, speeds, zoom range", "generic", ModelChoices()));
    s.options.push_back(BooleanOption("one_way", "a link without replies: positions are dead-reckoned", false));
    s.options.push_back(IntegerOption("deadman_ms", "stop a continuous move after this long without a command (0: off)",
                                      0, 0, 600000));
    s.simulation = "pelco-d";
    s.check = CheckSerialLineOptions;
    s.make = MakePelcoD;
    return s;
  }();
  return spec;
}

}  // namespace ptzcal::drivers
