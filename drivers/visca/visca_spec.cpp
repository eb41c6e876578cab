#include "drivers/visca/visca_spec.h"

#include "drivers/serial/serial_options.h"
#include "drivers/visca/visca_driver.h"
#include "drivers/visca/visca_models.h"

namespace ptzcal::drivers {
namespace {

std::vector<OptionSpec> CameraOptions() {
  return {
      IntegerOption("address", "the camera's address on the daisy chain", 1, 1, 7),
      StringOption("model", "per-model table: angle units, speeds, zoom range", "evi-d70", visca::ViscaModelNames()),
  };
}

Result<ViscaOptions> CameraFromOptions(const OptionValues& o) {
  ViscaOptions v;
  v.address = static_cast<int>(o.Integer("address"));
  auto model = visca::FindViscaModel(o.String("model"));
  if (!model) return MakeError(Errc::kInvalidArgument, "unknown VISCA model '" + o.String("model") + "'");
  v.model = *model;
  return v;
}

Result<std::unique_ptr<PtzDriver>> MakeVisca(const OptionValues& o, const DriverContext& context) {
  auto serial = SerialConfigFromOptions(o);
  if (!serial) return std::unexpected(serial.error());
  auto v = CameraFromOptions(o);
  if (!v) return std::unexpected(v.error());
  SerialIo& io = context.serial_io ? *context.serial_io : SystemSerialIo();
  return std::unique_ptr<PtzDriver>(std::make_unique<ViscaDriver>(
      std::make_unique<visca::SerialViscaTransport>(*serial, io, context.clock), *v));
}

Result<std::unique_ptr<PtzDriver>> MakeViscaIp(const OptionValues& o, const DriverContext& context) {
  visca::UdpOptions u;
  u.host = o.String("host");
  u.port = static_cast<uint16_t>(o.Integer("port"));
  auto v = CameraFromOptions(o);
  if (!v) return std::unexpected(v.error());
  return std::unique_ptr<PtzDriver>(std::make_unique<ViscaDriver>(
      std::make_unique<visca::UdpViscaTransport>(u, context.clock), *v));
}

}  // namespace

const PtzDriverSpec& ViscaDriverSpec() {
  static const PtzDriverSpec spec = [] {
    PtzDriverSpec s;
    s.name = "visca";
    s.summary = "Sony VISCA over a serial line (9600 8N1 by default)";
    s.options = SerialLineOptions(9600);
    for (auto& c : CameraOptions()) s.options.push_back(c);
    s.simulation = "visca";
    s.check = CheckSerialLineOptions;
    s.make = MakeVisca;
    return s;
  }();
  return spec;
}

const PtzDriverSpec& ViscaIpDriverSpec() {
  static const PtzDriverSpec spec = [] {
    PtzDriverSpec s;
    s.name = "visca-ip";
    s.summary = "Sony VISCA over IP (UDP, port 52381 by default)";
    s.options = {
        RequiredString("host", "the camera's address (numeric or a name)"),
        IntegerOption("port", "UDP port", visca::kDefaultIpPort, 1, 65535),
    };
    for (auto& c : CameraOptions()) s.options.push_back(c);
    s.make = MakeViscaIp;
    return s;
  }();
  return spec;
}

}  // namespace ptzcal::drivers
