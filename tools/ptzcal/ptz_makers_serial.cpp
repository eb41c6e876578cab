// The serial PTZ driver makers (pelco-d, visca) and VISCA over IP (visca-ip) of the
// PtzDriverMaker registry (ptz_driver_makers.h), shared by `ptzcal ptz` and ptzcald (whose [ptz]
// table holds the same options). docs/serial.md documents every option.
#include <memory>
#include <string>
#include <vector>

#include "drivers/pelco_d/pelco_d_driver.h"
#include "drivers/visca/visca_driver.h"
#include "tools/ptzcal/command.h"
#include "tools/ptzcal/ptz_driver_makers.h"

namespace ptzcal::tools {
namespace {

using drivers::Errc;
using drivers::MakeError;
using drivers::PtzDriver;
using drivers::Result;

Result<long> IntOption(const ArgParser& a, const char* name, long fallback, long lo, long hi) {
  long v = fallback;
  if (auto e = a.GetInt(name, &v)) return MakeError(Errc::kInvalidArgument, *e);
  if (v < lo || v > hi)
    return MakeError(Errc::kInvalidArgument, "--" + std::string(name) + " must be " + std::to_string(lo) + ".." + std::to_string(hi));
  return v;
}

Result<drivers::SerialConfig> SerialFromArgs(const ArgParser& a, int default_baud) {
  drivers::SerialConfig c;
  auto dev = a.Get("device");
  if (!dev) return MakeError(Errc::kInvalidArgument, "--device PATH is required (or --simulate)");
  c.path = *dev;
  auto baud = IntOption(a, "baud", default_baud, 1, 4000000);
  if (!baud) return std::unexpected(baud.error());
  c.baud = static_cast<int>(*baud);
  if (auto f = a.Get("framing")) {
    auto fr = drivers::ParseFraming(*f);
    if (!fr) return std::unexpected(fr.error());
    c.framing = *fr;
  }
  std::string rs = a.Get("rs485").value_or("off");
  if (rs == "off") c.rs485 = drivers::Rs485Mode::kOff;
  else if (rs == "kernel") c.rs485 = drivers::Rs485Mode::kKernel;
  else if (rs == "echo") c.rs485 = drivers::Rs485Mode::kDiscardEcho;
  else if (rs == "auto") c.rs485 = drivers::Rs485Mode::kKernelElseEcho;
  else return MakeError(Errc::kInvalidArgument, "--rs485 must be off, kernel, echo or auto");
  if (auto v = drivers::ValidateSerialConfig(c); !v) return std::unexpected(v.error());
  return c;
}

Result<std::unique_ptr<PtzDriver>> MakePelcoD(const ArgParser& a) {
  drivers::PelcoDOptions o;
  auto serial = SerialFromArgs(a, 2400);
  if (!serial) return std::unexpected(serial.error());
  o.serial = *serial;
  auto addr = IntOption(a, "address", 1, 1, 255);
  if (!addr) return std::unexpected(addr.error());
  o.address = static_cast<uint8_t>(*addr);
  std::string model = a.Get("model").value_or("generic");
  auto m = drivers::FindPelcoDModel(model);
  if (!m) return MakeError(Errc::kInvalidArgument, "unknown Pelco-D model '" + model + "'");
  o.model = *m;
  o.expect_replies = !a.Has("one-way");
  auto deadman = IntOption(a, "deadman-ms", 0, 0, 600000);
  if (!deadman) return std::unexpected(deadman.error());
  o.deadman_ms = static_cast<int>(*deadman);
  return std::unique_ptr<PtzDriver>(std::make_unique<drivers::PelcoDDriver>(o));
}

Result<drivers::ViscaOptions> ViscaOptionsFromArgs(const ArgParser& a) {
  drivers::ViscaOptions o;
  auto addr = IntOption(a, "address", 1, 1, 7);
  if (!addr) return std::unexpected(addr.error());
  o.address = static_cast<int>(*addr);
  std::string model = a.Get("model").value_or("evi-d70");
  auto m = drivers::visca::FindViscaModel(model);
  if (!m) return MakeError(Errc::kInvalidArgument, "unknown VISCA model '" + model + "'");
  o.model = *m;
  return o;
}

Result<std::unique_ptr<PtzDriver>> MakeVisca(const ArgParser& a) {
  auto serial = SerialFromArgs(a, 9600);
  if (!serial) return std::unexpected(serial.error());
  auto o = ViscaOptionsFromArgs(a);
  if (!o) return std::unexpected(o.error());
  return std::unique_ptr<PtzDriver>(drivers::MakeSerialViscaDriver(*serial, *o));
}

Result<std::unique_ptr<PtzDriver>> MakeViscaIp(const ArgParser& a) {
  drivers::visca::UdpOptions u;
  auto host = a.Get("host");
  if (!host) return MakeError(Errc::kInvalidArgument, "--host H is required for visca-ip");
  u.host = *host;
  auto port = IntOption(a, "port", drivers::visca::kDefaultIpPort, 1, 65535);
  if (!port) return std::unexpected(port.error());
  u.port = static_cast<uint16_t>(*port);
  auto o = ViscaOptionsFromArgs(a);
  if (!o) return std::unexpected(o.error());
  return std::unique_ptr<PtzDriver>(drivers::MakeUdpViscaDriver(u, *o));
}

const std::vector<std::string> kSerialOptions = {"device", "baud", "framing", "address", "model", "rs485"};

RegisterPtzDriverMaker register_pelco_d(PtzDriverMaker{
    "pelco-d", "Pelco-D over a serial line (2400 8N1 by default)",
    [] {
      auto v = kSerialOptions;
      v.push_back("deadman-ms");
      return v;
    }(),
    {"one-way"}, MakePelcoD});
RegisterPtzDriverMaker register_visca(PtzDriverMaker{"visca", "Sony VISCA over a serial line (9600 8N1 by default)",
                                                     kSerialOptions, {}, MakeVisca});
RegisterPtzDriverMaker register_visca_ip(PtzDriverMaker{
    "visca-ip", "Sony VISCA over IP (UDP, port 52381 by default)", {"host", "port", "address", "model"}, {}, MakeViscaIp});

}  // namespace
}  // namespace ptzcal::tools
