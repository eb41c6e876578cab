#include "drivers/can/cia402_spec.h"

#include <cmath>

#include "drivers/can/cia402.h"

namespace ptzcal::drivers {
namespace {

void AddAxisOptions(const std::string& axis, std::vector<OptionSpec>* out) {
  out->push_back(RequiredInteger(axis + "_node", "CANopen node id of the " + axis + " drive", 1, 127));
  out->push_back(RequiredNumber(axis + "_counts_per_deg", "drive position units per degree of " + axis, 1e-6, 1e9));
  out->push_back(IntegerOption(axis + "_dir", "-1 when the drive counts against the convention (pan right +, tilt up +)",
                               1, -1, 1));
  out->push_back(IntegerOption(axis + "_zero", "drive position at 0 degrees", 0, -2147483648.0, 2147483647.0));
  out->push_back(NumberOption(axis + "_max_dps", "speed at full speed, degrees/s", 10.0, 1e-3, 1e4));
}

// counts/s and counts/s^2 must fit the drive's 32-bit objects.
bool FitsDrive(double per_deg, double rate) {
  const double c = std::round(rate * per_deg);
  return c >= 1.0 && c <= 4e9;
}

OptionIssues CheckCia402(const OptionValues& o) {
  OptionIssues issues;
  for (const std::string axis : {"pan", "tilt"}) {
    if (o.Integer(axis + "_dir") == 0) issues.push_back({axis + "_dir", "must be 1 or -1, got 0"});
    const double per_deg = o.Number(axis + "_counts_per_deg");
    if (!FitsDrive(per_deg, o.Number(axis + "_max_dps")))
      issues.push_back({axis + "_max_dps", "times " + axis + "_counts_per_deg is outside the drive's 1..4e9 counts/s"});
    if (!FitsDrive(per_deg, o.Number("accel_dps2")))
      issues.push_back({"accel_dps2", "times " + axis + "_counts_per_deg is outside the drive's 1..4e9 counts/s^2"});
  }
  if (o.Integer("pan_node") == o.Integer("tilt_node"))
    issues.push_back({"tilt_node", "must differ from pan_node (" + std::to_string(o.Integer("pan_node")) + ")"});
  return issues;
}

Cia402AxisConfig AxisFromOptions(const OptionValues& o, const std::string& axis, double accel_dps2) {
  Cia402AxisConfig c;
  c.node_id = static_cast<uint8_t>(o.Integer(axis + "_node"));
  c.counts_per_deg = o.Number(axis + "_counts_per_deg");
  c.direction = static_cast<int>(o.Integer(axis + "_dir"));
  c.zero_counts = static_cast<int32_t>(o.Integer(axis + "_zero"));
  c.max_velocity_cps = static_cast<uint32_t>(std::round(o.Number(axis + "_max_dps") * c.counts_per_deg));
  c.acceleration_cps2 = static_cast<uint32_t>(std::round(accel_dps2 * c.counts_per_deg));
  return c;
}

Result<std::unique_ptr<PtzDriver>> MakeCia402(const OptionValues& o, const DriverContext& context) {
  Cia402Options c;
  c.can_interface = o.String("can_interface");
  const double accel = o.Number("accel_dps2");
  c.pan = AxisFromOptions(o, "pan", accel);
  c.tilt = AxisFromOptions(o, "tilt", accel);
  c.tilt.min_deg = -90.0;
  c.tilt.max_deg = 90.0;
  c.sdo_timeout_ms = static_cast<int>(o.Integer("sdo_timeout_ms"));
  c.heartbeat_period_ms = static_cast<int>(o.Integer("heartbeat_ms"));
  return std::unique_ptr<PtzDriver>(std::make_unique<Cia402PanTilt>(c, context.can_io, context.clock));
}

}  // namespace

const PtzDriverSpec& Cia402DriverSpec() {
  static const PtzDriverSpec spec = [] {
    PtzDriverSpec s;
    s.name = "cia402";
    s.summary = "two CiA 402 servo drives (pan, tilt) over SocketCAN, profile position mode";
    s.options.push_back(StringOption("can_interface", "SocketCAN interface", "can0"));
    AddAxisOptions("pan", &s.options);
    AddAxisOptions("tilt", &s.options);
    s.options.push_back(NumberOption("accel_dps2", "acceleration and deceleration of both axes, degrees/s^2", 50.0,
                                     1e-3, 1e6));
    s.options.push_back(IntegerOption("sdo_timeout_ms", "bound on one SDO request", 300, 1, 60000));
    s.options.push_back(IntegerOption("heartbeat_ms", "producer heartbeat written to 0x1017; a drive is lost after 3 periods",
                                      100, 1, 65535));
    s.check = CheckCia402;
    s.make = MakeCia402;
    return s;
  }();
  return spec;
}

}  // namespace ptzcal::drivers
