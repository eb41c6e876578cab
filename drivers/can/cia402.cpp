#include "drivers/can/cia402.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <utility>
#include <vector>

namespace ptzcal::drivers {
namespace {

using namespace cia402;

std::string Hex(uint32_t v, int digits) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "0x%0*X", digits, v);
  return buf;
}

}  // namespace

Cia402State DecodeCia402State(uint16_t sw) {
  // Mask/value table of CiA 402 (hardware-protocols.md 4.7).
  if ((sw & 0x4F) == 0x00) return Cia402State::kNotReadyToSwitchOn;
  if ((sw & 0x4F) == 0x40) return Cia402State::kSwitchOnDisabled;
  if ((sw & 0x6F) == 0x21) return Cia402State::kReadyToSwitchOn;
  if ((sw & 0x6F) == 0x23) return Cia402State::kSwitchedOn;
  if ((sw & 0x6F) == 0x27) return Cia402State::kOperationEnabled;
  if ((sw & 0x6F) == 0x07) return Cia402State::kQuickStopActive;
  if ((sw & 0x4F) == 0x0F) return Cia402State::kFaultReactionActive;
  if ((sw & 0x4F) == 0x08) return Cia402State::kFault;
  return Cia402State::kUnknown;
}

const char* ToString(Cia402State state) {
  switch (state) {
    case Cia402State::kNotReadyToSwitchOn: return "not ready to switch on";
    case Cia402State::kSwitchOnDisabled: return "switch on disabled";
    case Cia402State::kReadyToSwitchOn: return "ready to switch on";
    case Cia402State::kSwitchedOn: return "switched on";
    case Cia402State::kOperationEnabled: return "operation enabled";
    case Cia402State::kQuickStopActive: return "quick stop active";
    case Cia402State::kFaultReactionActive: return "fault reaction active";
    case Cia402State::kFault: return "fault";
    case Cia402State::kUnknown: return "unknown";
  }
  return "unknown";
}

namespace {

CanPortOptions PortOptions(const Cia402Options& o) {
  CanPortOptions p;
  p.interface = o.can_interface;
  for (uint8_t node : {o.pan.node_id, o.tilt.node_id})
    for (uint32_t base : {0x080u, 0x580u, 0x700u}) p.filters.push_back(can_filter{base + node, CAN_SFF_MASK});
  return p;
}

}  // namespace

Cia402PanTilt::Cia402PanTilt(Cia402Options options, CanIo* io, Clock* clock)
    : options_(std::move(options)), port_(PortOptions(options_), io, clock), master_(&port_) {}

Cia402PanTilt::~Cia402PanTilt() { Close(); }

std::string Cia402PanTilt::Name() const {
  return "cia402[" + options_.can_interface + "#" + std::to_string(options_.pan.node_id) + "," +
         std::to_string(options_.tilt.node_id) + "]";
}

std::string Cia402PanTilt::AxisName(Axis axis) const {
  return std::string(axis == Axis::kPan ? "pan" : "tilt") + " drive (node " + std::to_string(Config(axis).node_id) + ")";
}

Result<void> Cia402PanTilt::Validate() const {
  for (Axis axis : {Axis::kPan, Axis::kTilt}) {
    const Cia402AxisConfig& c = Config(axis);
    const std::string name = axis == Axis::kPan ? "pan" : "tilt";
    if (c.node_id < 1 || c.node_id > 127)
      return MakeError(Errc::kInvalidArgument, name + " node id " + std::to_string(c.node_id) + " is outside 1..127");
    if (!std::isfinite(c.counts_per_deg) || c.counts_per_deg <= 0.0)
      return MakeError(Errc::kInvalidArgument, name + " counts per degree must be positive");
    if (c.direction != 1 && c.direction != -1)
      return MakeError(Errc::kInvalidArgument, name + " direction must be +1 or -1");
    if (c.max_velocity_cps == 0 || c.acceleration_cps2 == 0)
      return MakeError(Errc::kInvalidArgument, name + " velocity and acceleration must be positive");
    if (!std::isfinite(c.min_deg) || !std::isfinite(c.max_deg) || c.min_deg >= c.max_deg)
      return MakeError(Errc::kInvalidArgument, name + " range is empty");
  }
  if (options_.pan.node_id == options_.tilt.node_id)
    return MakeError(Errc::kInvalidArgument, "pan and tilt drives share node id " + std::to_string(options_.pan.node_id));
  if (options_.sdo_timeout_ms <= 0 || options_.enable_timeout_ms <= 0 || options_.setpoint_timeout_ms <= 0 ||
      options_.poll_interval_ms <= 0 || options_.heartbeat_lost_periods <= 0)
    return MakeError(Errc::kInvalidArgument, "timeouts must be positive");
  if (options_.heartbeat_period_ms <= 0 || options_.heartbeat_period_ms > 65535)
    return MakeError(Errc::kInvalidArgument, "heartbeat period must be 1..65535 ms");
  return {};
}

Result<void> Cia402PanTilt::Alive(Axis axis) {
  // Heartbeats queued while nobody read the bus count: dispatch them before judging.
  if (auto r = master_.Pump(0); !r) return r;
  if (auto r = master_.CheckHeartbeat(Config(axis).node_id); !r)
    return MakeError(Errc::kDeviceGone, AxisName(axis) + ": " + r.error().message);
  return {};
}

Result<uint16_t> Cia402PanTilt::Statusword(Axis axis) {
  if (auto r = Alive(axis); !r) return std::unexpected(r.error());
  auto v = master_.SdoUpload(Config(axis).node_id, kStatusword, 0, options_.sdo_timeout_ms);
  if (!v) return std::unexpected(v.error());
  return static_cast<uint16_t>(*v);
}

Result<Cia402State> Cia402PanTilt::State(Axis axis) {
  auto sw = Statusword(axis);
  if (!sw) return std::unexpected(sw.error());
  return DecodeCia402State(*sw);
}

Result<void> Cia402PanTilt::WriteControlword(Axis axis, uint16_t value) {
  return master_.SdoDownload(Config(axis).node_id, kControlword, 0, value, 2, options_.sdo_timeout_ms);
}

Error Cia402PanTilt::FaultError(Axis axis, const std::string& context) {
  const uint8_t node = Config(axis).node_id;
  std::string why = AxisName(axis) + " is in fault";
  (void)master_.Pump(0);  // an EMCY sent with the fault may still be queued
  if (auto code = master_.SdoUpload(node, kErrorCode, 0, options_.sdo_timeout_ms))
    why += ": error code " + Hex(*code & 0xFFFF, 4) + " (" + DescribeEmcyCode(static_cast<uint16_t>(*code)) + ")";
  if (auto emcy = master_.LastEmcy(node))
    why += ", last EMCY " + Hex(emcy->code, 4) + " register " + Hex(emcy->error_register, 2);
  if (!context.empty()) why += " (" + context + ")";
  return Error{Errc::kDeviceError, 0, why};
}

Result<uint16_t> Cia402PanTilt::WaitStatus(Axis axis, uint16_t mask, uint16_t value, int timeout_ms, const char* what,
                                           bool fault_is_error) {
  const auto deadline = port_.clock().After(timeout_ms);
  for (;;) {
    auto sw = Statusword(axis);
    if (!sw) return sw;
    if ((*sw & mask) == value) return sw;
    if (fault_is_error && (*sw & kSwFault) != 0) return std::unexpected(FaultError(axis, std::string("waiting for ") + what));
    const int64_t left = port_.clock().MsUntil(deadline);
    if (left <= 0)
      return MakeError(Errc::kTimeout, AxisName(axis) + ": no " + what + " within " + std::to_string(timeout_ms) +
                                           " ms (statusword " + Hex(*sw, 4) + ", " + ToString(DecodeCia402State(*sw)) + ")");
    // Reading the bus for one poll interval is the wait; heartbeats and EMCY are handled meanwhile.
    if (auto r = master_.Pump(static_cast<int>(std::min<int64_t>(left, options_.poll_interval_ms))); !r)
      return std::unexpected(r.error());
  }
}

Result<void> Cia402PanTilt::ConfigureAxis(Axis axis) {
  const Cia402AxisConfig& c = Config(axis);
  const uint8_t node = c.node_id;
  const int t = options_.sdo_timeout_ms;
  auto ctx = [&](Result<void> r, const char* step) -> Result<void> {
    if (r) return r;
    return MakeError(r.error().code, AxisName(axis) + ": " + step + ": " + r.error().message, r.error().sys_errno);
  };
  // SDO works in pre-operational and operational; PDOs stay off until NMT start.
  if (auto r = ctx(master_.SendNmt(NmtCommand::kEnterPreOperational, node), "NMT pre-operational"); !r) return r;
  if (auto r = ctx(master_.SdoDownload(node, kProducerHeartbeatTime, 0, static_cast<uint32_t>(options_.heartbeat_period_ms), 2, t),
                   "heartbeat producer time");
      !r)
    return r;
  master_.WatchHeartbeat(node, options_.heartbeat_period_ms * options_.heartbeat_lost_periods);
  if (auto r = ctx(master_.SdoDownload(node, kModesOfOperation, 0, static_cast<uint8_t>(kModeProfilePosition), 1, t),
                   "mode of operation");
      !r)
    return r;
  // Mode switches can silently fail on some drives: verify 0x6061.
  const auto deadline = port_.clock().After(options_.enable_timeout_ms);
  for (;;) {
    auto mode = master_.SdoUpload(node, kModesOfOperationDisplay, 0, t);
    if (!mode) return ctx(std::unexpected(mode.error()), "mode of operation display");
    if (static_cast<int8_t>(*mode & 0xFF) == kModeProfilePosition) break;
    if (port_.clock().MsUntil(deadline) <= 0)
      return MakeError(Errc::kDeviceError, AxisName(axis) + " stays in mode " + std::to_string(static_cast<int8_t>(*mode & 0xFF)) +
                                               " instead of profile position (1)");
    if (auto r = master_.Pump(options_.poll_interval_ms); !r) return r;
  }
  if (auto r = ctx(master_.SdoDownload(node, kProfileAcceleration, 0, c.acceleration_cps2, 4, t), "profile acceleration"); !r)
    return r;
  if (auto r = ctx(master_.SdoDownload(node, kProfileDeceleration, 0, c.acceleration_cps2, 4, t), "profile deceleration"); !r)
    return r;
  if (auto r = ctx(master_.SdoDownload(node, kProfileVelocity, 0, c.max_velocity_cps, 4, t), "profile velocity"); !r) return r;
  velocity_[axis == Axis::kPan ? 0 : 1] = c.max_velocity_cps;
  return {};
}

Result<void> Cia402PanTilt::EnableAxis(Axis axis) {
  const auto deadline = port_.clock().After(options_.enable_timeout_ms);
  int fault_resets = 0;
  for (;;) {
    const int64_t left = port_.clock().MsUntil(deadline);
    auto sw = Statusword(axis);
    if (!sw) return std::unexpected(sw.error());
    const Cia402State state = DecodeCia402State(*sw);
    if (state == Cia402State::kOperationEnabled) return {};
    if (left <= 0) {
      if (state == Cia402State::kFault) return std::unexpected(FaultError(axis, "fault reset did not clear it"));
      return MakeError(Errc::kTimeout, AxisName(axis) + " did not reach operation enabled within " +
                                           std::to_string(options_.enable_timeout_ms) + " ms (" + ToString(state) + ")");
    }
    const int step_ms = static_cast<int>(std::max<int64_t>(1, left));
    Result<uint16_t> waited = *sw;
    switch (state) {
      case Cia402State::kFault:
        if (fault_resets++ >= 2) return std::unexpected(FaultError(axis, "fault reset did not clear it"));
        // Fault reset acts on the rising edge of bit 7: make sure it was low first.
        if (auto r = WriteControlword(axis, kCwDisableVoltage); !r) return r;
        if (auto r = WriteControlword(axis, kCwFaultReset); !r) return r;
        waited = WaitStatus(axis, 0x4F, 0x40, step_ms, "switch on disabled after fault reset", false);
        break;
      case Cia402State::kSwitchOnDisabled:
        if (auto r = WriteControlword(axis, kCwShutdown); !r) return r;
        waited = WaitStatus(axis, 0x6F, 0x21, step_ms, "ready to switch on");
        break;
      case Cia402State::kReadyToSwitchOn:
        if (auto r = WriteControlword(axis, kCwSwitchOn); !r) return r;
        waited = WaitStatus(axis, 0x6F, 0x23, step_ms, "switched on");
        break;
      case Cia402State::kSwitchedOn:
        if (auto r = WriteControlword(axis, kCwEnableOperation); !r) return r;
        waited = WaitStatus(axis, 0x6F, 0x27, step_ms, "operation enabled");
        break;
      case Cia402State::kQuickStopActive:
        if (auto r = WriteControlword(axis, kCwDisableVoltage); !r) return r;
        waited = WaitStatus(axis, 0x4F, 0x40, step_ms, "switch on disabled after quick stop");
        break;
      default:  // not ready, fault reaction active: the drive moves on by itself
        if (auto r = master_.Pump(options_.poll_interval_ms); !r) return r;
        break;
    }
    if (!waited && waited.error().code != Errc::kTimeout && waited.error().code != Errc::kDeviceError)
      return std::unexpected(waited.error());
  }
}

Result<void> Cia402PanTilt::Open() {
  if (open_) return {};
  if (auto r = Validate(); !r) return r;
  if (auto r = port_.Open(); !r) return r;
  for (Axis axis : {Axis::kPan, Axis::kTilt}) {
    Result<void> r = ConfigureAxis(axis);
    if (r) r = EnableAxis(axis);
    if (r) r = master_.SendNmt(NmtCommand::kStart, Config(axis).node_id);
    if (!r) {
      port_.Close();
      return r;
    }
  }
  open_ = true;
  return {};
}

void Cia402PanTilt::Close() {
  if (open_) (void)Stop();  // motion latches; never leave an axis running
  open_ = false;
  port_.Close();
}

PtzCapabilities Cia402PanTilt::Capabilities() const {
  PtzCapabilities caps;
  caps.has_zoom = false;
  caps.absolute_move = true;
  caps.relative_move = true;
  caps.continuous_move = false;
  caps.reports_position = true;
  caps.pan_deg = AxisRange{options_.pan.min_deg, options_.pan.max_deg};
  caps.tilt_deg = AxisRange{options_.tilt.min_deg, options_.tilt.max_deg};
  if (options_.pan.counts_per_deg > 0) {
    caps.max_pan_speed_dps = options_.pan.max_velocity_cps / options_.pan.counts_per_deg;
    caps.pan_step_deg = 1.0 / options_.pan.counts_per_deg;
  }
  if (options_.tilt.counts_per_deg > 0) {
    caps.max_tilt_speed_dps = options_.tilt.max_velocity_cps / options_.tilt.counts_per_deg;
    caps.tilt_step_deg = 1.0 / options_.tilt.counts_per_deg;
  }
  return caps;
}

Result<void> Cia402PanTilt::StartMove(Axis axis, int32_t target_counts, uint32_t velocity_cps) {
  const uint8_t node = Config(axis).node_id;
  const int t = options_.sdo_timeout_ms;
  if (auto r = Alive(axis); !r) return r;
  auto state = State(axis);
  if (!state) return std::unexpected(state.error());
  if (*state != Cia402State::kOperationEnabled)
    if (auto r = EnableAxis(axis); !r) return r;
  uint32_t& velocity = velocity_[axis == Axis::kPan ? 0 : 1];
  if (velocity != velocity_cps) {
    if (auto r = master_.SdoDownload(node, kProfileVelocity, 0, velocity_cps, 4, t); !r) return r;
    velocity = velocity_cps;
  }
  // Some drives show set-point acknowledge high already: clear bit 4 and wait for it to drop.
  auto sw = Statusword(axis);
  if (!sw) return std::unexpected(sw.error());
  if ((*sw & kSwSetPointAcknowledge) != 0) {
    if (auto r = WriteControlword(axis, kCwEnableOperation | kCwChangeImmediately); !r) return r;
    if (auto w = WaitStatus(axis, kSwSetPointAcknowledge, 0, options_.setpoint_timeout_ms, "set-point acknowledge low"); !w)
      return std::unexpected(w.error());
  }
  // The target first, confirmed by the drive, so that the edge of bit 4 cannot latch an old one.
  if (auto r = master_.SdoDownload(node, kTargetPosition, 0, static_cast<uint32_t>(target_counts), 4, t); !r) return r;
  if (auto r = WriteControlword(axis, kCwEnableOperation | kCwNewSetPoint | kCwChangeImmediately); !r) return r;
  if (auto w = WaitStatus(axis, kSwSetPointAcknowledge, kSwSetPointAcknowledge, options_.setpoint_timeout_ms,
                          "set-point acknowledge");
      !w)
    return std::unexpected(w.error());
  return WriteControlword(axis, kCwEnableOperation | kCwChangeImmediately);
}

Result<void> Cia402PanTilt::MoveAbsolute(const AbsoluteMove& move) {
  if (!open_) return MakeError(Errc::kNotOpen, Name() + " is not open");
  if (move.zoom || move.zoom_raw) return MakeError(Errc::kNotSupported, Name() + " has no zoom");
  if (!std::isfinite(move.speed) || move.speed <= 0.0 || move.speed > 1.0)
    return MakeError(Errc::kInvalidArgument, "speed must be in (0, 1]");
  struct Planned {
    Axis axis;
    int32_t counts;
    uint32_t velocity;
  };
  std::vector<Planned> plan;
  for (auto [axis, deg] : {std::pair{Axis::kPan, move.pan_deg}, std::pair{Axis::kTilt, move.tilt_deg}}) {
    if (!deg) continue;
    const Cia402AxisConfig& c = Config(axis);
    if (!std::isfinite(*deg)) return MakeError(Errc::kInvalidArgument, "target angle is not finite");
    const double counts = std::round(c.zero_counts + *deg * c.counts_per_deg * c.direction);
    if (counts < std::numeric_limits<int32_t>::min() || counts > std::numeric_limits<int32_t>::max())
      return MakeError(Errc::kInvalidArgument, AxisName(axis) + ": target outside the 32-bit position range");
    const uint32_t v = static_cast<uint32_t>(std::max(1.0, std::round(c.max_velocity_cps * move.speed)));
    plan.push_back({axis, static_cast<int32_t>(counts), v});
  }
  // Validated before anything is sent; then both axes start one after the other.
  for (const auto& p : plan)
    if (auto r = StartMove(p.axis, p.counts, p.velocity); !r) return r;
  return {};
}

Result<void> Cia402PanTilt::MoveRelative(const RelativeMove& move) {
  if (!open_) return MakeError(Errc::kNotOpen, Name() + " is not open");
  if (move.zoom != 0.0) return MakeError(Errc::kNotSupported, Name() + " has no zoom");
  if (!std::isfinite(move.pan_deg) || !std::isfinite(move.tilt_deg))
    return MakeError(Errc::kInvalidArgument, "relative move is not finite");
  auto p = Position();
  if (!p) return std::unexpected(p.error());
  AbsoluteMove m;
  if (move.pan_deg != 0.0) m.pan_deg = p->pan_deg + move.pan_deg;
  if (move.tilt_deg != 0.0) m.tilt_deg = p->tilt_deg + move.tilt_deg;
  m.speed = move.speed;
  return MoveAbsolute(m);
}

Result<void> Cia402PanTilt::MoveContinuous(const ContinuousMove&) {
  return MakeError(Errc::kNotSupported, Name() + " runs in profile position mode only (no continuous motion)");
}

Result<void> Cia402PanTilt::Stop() {
  if (!port_.IsOpen()) return MakeError(Errc::kNotOpen, Name() + " is not open");
  // Both axes, whatever the first answers: stop is sacred.
  Result<void> first;
  for (Axis axis : {Axis::kPan, Axis::kTilt}) {
    auto r = WriteControlword(axis, kCwQuickStop);
    if (!r && first) first = r;
  }
  return first;
}

Result<void> Cia402PanTilt::Home() {
  AbsoluteMove m;
  m.pan_deg = 0.0;
  m.tilt_deg = 0.0;
  return MoveAbsolute(m);
}

Result<PtzPosition> Cia402PanTilt::Position() {
  if (!open_) return MakeError(Errc::kNotOpen, Name() + " is not open");
  PtzPosition p;
  for (Axis axis : {Axis::kPan, Axis::kTilt}) {
    const Cia402AxisConfig& c = Config(axis);
    if (auto r = Alive(axis); !r) return std::unexpected(r.error());
    auto counts = master_.SdoUpload(c.node_id, kPositionActual, 0, options_.sdo_timeout_ms);
    if (!counts) return std::unexpected(counts.error());
    const double deg = (static_cast<int32_t>(*counts) - static_cast<double>(c.zero_counts)) / c.counts_per_deg * c.direction;
    (axis == Axis::kPan ? p.pan_deg : p.tilt_deg) = deg;
    auto sw = Statusword(axis);
    if (!sw) return std::unexpected(sw.error());
    const Cia402State s = DecodeCia402State(*sw);
    if ((s == Cia402State::kOperationEnabled || s == Cia402State::kQuickStopActive) && (*sw & kSwTargetReached) == 0)
      p.moving = true;
  }
  return p;
}

Result<void> Cia402PanTilt::WaitIdle(int timeout_ms) {
  if (!open_) return MakeError(Errc::kNotOpen, Name() + " is not open");
  if (timeout_ms < 0) return MakeError(Errc::kInvalidArgument, "negative timeout");
  const auto deadline = port_.clock().After(timeout_ms);
  for (;;) {
    bool idle = true;
    for (Axis axis : {Axis::kPan, Axis::kTilt}) {
      auto sw = Statusword(axis);
      if (!sw) return std::unexpected(sw.error());
      const Cia402State s = DecodeCia402State(*sw);
      if (s == Cia402State::kFault || s == Cia402State::kFaultReactionActive)
        return std::unexpected(FaultError(axis, "while moving"));
      if ((s == Cia402State::kOperationEnabled || s == Cia402State::kQuickStopActive) && (*sw & kSwTargetReached) == 0)
        idle = false;
      if ((*sw & kSwFollowingError) != 0 && s == Cia402State::kOperationEnabled)
        return MakeError(Errc::kDeviceError, AxisName(axis) + " reports a following error");
    }
    if (idle) return {};
    const int64_t left = port_.clock().MsUntil(deadline);
    if (left <= 0) return MakeError(Errc::kTimeout, Name() + ": still moving after " + std::to_string(timeout_ms) + " ms");
    if (auto r = master_.Pump(static_cast<int>(std::min<int64_t>(left, options_.poll_interval_ms))); !r) return r;
  }
}

}  // namespace ptzcal::drivers
