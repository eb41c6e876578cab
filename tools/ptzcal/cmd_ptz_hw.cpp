// Registers the hardware drivers of the V4L2/CAN area with `ptzcal ptz` (ptz_driver_makers.h):
//   uvc     a UVC camera's pan/tilt/zoom V4L2 controls (drivers/uvc/uvc_ptz.h)
//   cia402  two CiA 402 servo drives over SocketCAN (drivers/can/cia402.h)
// docs/hardware.md documents every option and the bring-up sequence.
#include <cmath>
#include <memory>
#include <string>

#include "drivers/can/cia402.h"
#include "drivers/uvc/uvc_ptz.h"
#include "tools/ptzcal/ptz_driver_makers.h"

namespace ptzcal::tools {
namespace {

using drivers::Errc;
using drivers::MakeError;
using drivers::PtzDriver;
using drivers::Result;

Result<long> IntArg(const ArgParser& a, const std::string& name, long fallback, long lo, long hi) {
  long v = fallback;
  if (auto e = a.GetInt(name, &v)) return MakeError(Errc::kInvalidArgument, *e);
  if (v < lo || v > hi)
    return MakeError(Errc::kInvalidArgument, "--" + name + " must be " + std::to_string(lo) + ".." + std::to_string(hi));
  return v;
}

Result<int> DirectionArg(const ArgParser& a, const std::string& name) {
  auto v = IntArg(a, name, 1, -1, 1);
  if (!v) return std::unexpected(v.error());
  if (*v == 0) return MakeError(Errc::kInvalidArgument, "--" + name + " must be 1 or -1");
  return static_cast<int>(*v);
}

Result<std::unique_ptr<PtzDriver>> MakeUvc(const ArgParser& a) {
  drivers::UvcPtzOptions o;
  auto dev = a.Get("device");
  if (!dev) return MakeError(Errc::kInvalidArgument, "--device /dev/videoN is required for uvc");
  o.device = *dev;
  auto pan_dir = DirectionArg(a, "pan-dir");
  if (!pan_dir) return std::unexpected(pan_dir.error());
  auto tilt_dir = DirectionArg(a, "tilt-dir");
  if (!tilt_dir) return std::unexpected(tilt_dir.error());
  o.pan_direction = *pan_dir;
  o.tilt_direction = *tilt_dir;
  return std::unique_ptr<PtzDriver>(std::make_unique<drivers::UvcPtz>(o));
}

Result<drivers::Cia402AxisConfig> AxisArgs(const ArgParser& a, const std::string& axis) {
  drivers::Cia402AxisConfig c;
  auto node = a.Get(axis + "-node");
  if (!node) return MakeError(Errc::kInvalidArgument, "--" + axis + "-node N (1..127) is required for cia402");
  auto id = IntArg(a, axis + "-node", 0, 1, 127);
  if (!id) return std::unexpected(id.error());
  c.node_id = static_cast<uint8_t>(*id);
  if (!a.Has(axis + "-counts-per-deg"))
    return MakeError(Errc::kInvalidArgument, "--" + axis + "-counts-per-deg C (drive position units per degree) is required");
  if (auto e = a.GetDouble(axis + "-counts-per-deg", &c.counts_per_deg)) return MakeError(Errc::kInvalidArgument, *e);
  if (c.counts_per_deg <= 0.0) return MakeError(Errc::kInvalidArgument, "--" + axis + "-counts-per-deg must be positive");
  auto dir = DirectionArg(a, axis + "-dir");
  if (!dir) return std::unexpected(dir.error());
  c.direction = *dir;
  auto zero = IntArg(a, axis + "-zero", 0, -2147483647L - 1, 2147483647L);
  if (!zero) return std::unexpected(zero.error());
  c.zero_counts = static_cast<int32_t>(*zero);
  // Defaults for a first bring-up: 10 deg/s, 50 deg/s^2.
  double max_dps = 10.0, accel_dps2 = 50.0;
  if (auto e = a.GetDouble(axis + "-max-dps", &max_dps)) return MakeError(Errc::kInvalidArgument, *e);
  if (auto e = a.GetDouble("accel-dps2", &accel_dps2)) return MakeError(Errc::kInvalidArgument, *e);
  if (max_dps <= 0.0 || accel_dps2 <= 0.0) return MakeError(Errc::kInvalidArgument, "speeds must be positive");
  const double cps = std::round(max_dps * c.counts_per_deg), cps2 = std::round(accel_dps2 * c.counts_per_deg);
  if (cps < 1.0 || cps > 4e9 || cps2 < 1.0 || cps2 > 4e9)
    return MakeError(Errc::kInvalidArgument, "--" + axis + "-max-dps or --accel-dps2 out of the drive's 32-bit range");
  c.max_velocity_cps = static_cast<uint32_t>(cps);
  c.acceleration_cps2 = static_cast<uint32_t>(cps2);
  return c;
}

Result<std::unique_ptr<PtzDriver>> MakeCia402(const ArgParser& a) {
  drivers::Cia402Options o;
  o.can_interface = a.Get("can-if").value_or("can0");
  auto pan = AxisArgs(a, "pan");
  if (!pan) return std::unexpected(pan.error());
  auto tilt = AxisArgs(a, "tilt");
  if (!tilt) return std::unexpected(tilt.error());
  o.pan = *pan;
  o.tilt = *tilt;
  o.tilt.min_deg = -90.0;
  o.tilt.max_deg = 90.0;
  auto sdo = IntArg(a, "sdo-timeout-ms", 300, 1, 60000);
  if (!sdo) return std::unexpected(sdo.error());
  o.sdo_timeout_ms = static_cast<int>(*sdo);
  auto hb = IntArg(a, "heartbeat-ms", 100, 1, 65535);
  if (!hb) return std::unexpected(hb.error());
  o.heartbeat_period_ms = static_cast<int>(*hb);
  return std::unique_ptr<PtzDriver>(std::make_unique<drivers::Cia402PanTilt>(o));
}

RegisterPtzDriverMaker register_uvc(PtzDriverMaker{
    "uvc", "UVC camera pan/tilt/zoom through V4L2 controls (arc-seconds)", {"device", "pan-dir", "tilt-dir"}, {}, MakeUvc});

RegisterPtzDriverMaker register_cia402(PtzDriverMaker{
    "cia402", "two CiA 402 servo drives (pan, tilt) over SocketCAN, profile position mode",
    {"can-if", "pan-node", "tilt-node", "pan-counts-per-deg", "tilt-counts-per-deg", "pan-dir", "tilt-dir", "pan-zero",
     "tilt-zero", "pan-max-dps", "tilt-max-dps", "accel-dps2", "sdo-timeout-ms", "heartbeat-ms"},
    {},
    MakeCia402});

}  // namespace
}  // namespace ptzcal::tools
