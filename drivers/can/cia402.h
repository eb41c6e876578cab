// CiA 402 two-axis pan-tilt: two position-controlled servo drives (pan, tilt) on one CAN bus,
// driven over CANopen SDO (hardware-protocols.md sections 4.6-4.9, CiA 402 device profile): the
// state machine from fault or switch-on-disabled to operation enabled, profile position mode with
// the set-point handshake (target written and confirmed before controlword bit 4, set-point
// acknowledge awaited, bit 4 cleared), target reached, fault reset, counts per degree and direction
// per axis from configuration, and quick stop on Stop(). Heartbeats of both drives are watched.
// Soft limits are not applied here: SoftLimitedPtz wraps this driver.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "drivers/can/can_io.h"
#include "drivers/can/can_port.h"
#include "drivers/can/canopen.h"
#include "drivers/common/driver_error.h"
#include "drivers/ptz_driver.h"

namespace ptzcal::drivers {

// CiA 402 power state machine states, decoded from the statusword.
enum class Cia402State {
  kNotReadyToSwitchOn,
  kSwitchOnDisabled,
  kReadyToSwitchOn,
  kSwitchedOn,
  kOperationEnabled,
  kQuickStopActive,
  kFaultReactionActive,
  kFault,
  kUnknown,
};

Cia402State DecodeCia402State(uint16_t statusword);
const char* ToString(Cia402State state);

// Object dictionary indices and controlword / statusword bits used here.
namespace cia402 {
inline constexpr uint16_t kControlword = 0x6040;
inline constexpr uint16_t kStatusword = 0x6041;
inline constexpr uint16_t kModesOfOperation = 0x6060;
inline constexpr uint16_t kModesOfOperationDisplay = 0x6061;
inline constexpr uint16_t kPositionActual = 0x6064;
inline constexpr uint16_t kTargetPosition = 0x607A;
inline constexpr uint16_t kProfileVelocity = 0x6081;
inline constexpr uint16_t kProfileAcceleration = 0x6083;
inline constexpr uint16_t kProfileDeceleration = 0x6084;
inline constexpr uint16_t kErrorCode = 0x603F;
inline constexpr uint16_t kProducerHeartbeatTime = 0x1017;
inline constexpr int8_t kModeProfilePosition = 1;

inline constexpr uint16_t kCwShutdown = 0x0006;
inline constexpr uint16_t kCwSwitchOn = 0x0007;
inline constexpr uint16_t kCwEnableOperation = 0x000F;
inline constexpr uint16_t kCwDisableVoltage = 0x0000;
inline constexpr uint16_t kCwQuickStop = 0x000B;  // bit 2 (quick stop, active low) cleared
inline constexpr uint16_t kCwFaultReset = 0x0080;
inline constexpr uint16_t kCwNewSetPoint = 0x0010;       // bit 4
inline constexpr uint16_t kCwChangeImmediately = 0x0020; // bit 5

inline constexpr uint16_t kSwFault = 0x0008;
inline constexpr uint16_t kSwTargetReached = 0x0400;      // bit 10
inline constexpr uint16_t kSwInternalLimit = 0x0800;      // bit 11
inline constexpr uint16_t kSwSetPointAcknowledge = 0x1000;  // bit 12
inline constexpr uint16_t kSwFollowingError = 0x2000;     // bit 13
}  // namespace cia402

struct Cia402AxisConfig {
  uint8_t node_id = 0;           // 1..127
  double counts_per_deg = 0.0;   // drive position units per degree (> 0)
  int direction = 1;             // +1: counts grow with the project's positive angle; -1: inverted
  int32_t zero_counts = 0;       // drive position at 0 degrees
  double min_deg = -180.0;       // mechanical range (reported in Capabilities; limits are SoftLimitedPtz's)
  double max_deg = 180.0;
  uint32_t max_velocity_cps = 0;    // profile velocity at speed 1.0, counts per second (> 0)
  uint32_t acceleration_cps2 = 0;   // profile acceleration and deceleration, counts/s^2 (> 0)
};

struct Cia402Options {
  std::string can_interface = "can0";
  Cia402AxisConfig pan;
  Cia402AxisConfig tilt;
  int sdo_timeout_ms = 300;        // per SDO request (canopen's default)
  int heartbeat_period_ms = 100;   // written to 0x1017 of both drives
  int heartbeat_lost_periods = 3;  // a drive silent for this many periods is gone
  int enable_timeout_ms = 800;     // the whole state-machine sequence of one axis
  int setpoint_timeout_ms = 400;   // set-point acknowledge
  int poll_interval_ms = 5;        // statusword polling while waiting
};

class Cia402PanTilt final : public PtzDriver {
 public:
  enum class Axis { kPan, kTilt };

  // `io` is borrowed and must outlive this object; nullptr = the real system calls.
  // `clock`: every timeout runs on it (nullptr: the real monotonic clock); borrowed like `io`.
  explicit Cia402PanTilt(Cia402Options options, CanIo* io = nullptr, Clock* clock = nullptr);
  ~Cia402PanTilt() override;
  Cia402PanTilt(const Cia402PanTilt&) = delete;
  Cia402PanTilt& operator=(const Cia402PanTilt&) = delete;

  std::string Name() const override;  // "cia402[can0#5,6]"
  Result<void> Open() override;
  void Close() override;
  bool IsOpen() const override { return open_; }
  PtzCapabilities Capabilities() const override;
  Result<void> MoveAbsolute(const AbsoluteMove& move) override;
  Result<void> MoveRelative(const RelativeMove& move) override;
  Result<void> MoveContinuous(const ContinuousMove& move) override;  // kNotSupported (profile position only)
  Result<void> Stop() override;                                     // quick stop on both axes
  Result<void> Home() override;                                     // absolute move to 0, 0
  Result<PtzPosition> Position() override;
  Result<void> WaitIdle(int timeout_ms) override;

  Result<uint16_t> Statusword(Axis axis);
  Result<Cia402State> State(Axis axis);
  CanOpenMaster& Master() { return master_; }
  const CanPort& Port() const { return port_; }

 private:
  const Cia402AxisConfig& Config(Axis axis) const { return axis == Axis::kPan ? options_.pan : options_.tilt; }
  Result<void> Validate() const;
  Result<void> ConfigureAxis(Axis axis);
  Result<void> EnableAxis(Axis axis);
  Result<void> StartMove(Axis axis, int32_t target_counts, uint32_t velocity_cps);
  // Polls the statusword until (sw & mask) == value; a fault meanwhile is an error unless told.
  Result<uint16_t> WaitStatus(Axis axis, uint16_t mask, uint16_t value, int timeout_ms, const char* what,
                              bool fault_is_error = true);
  Result<void> WriteControlword(Axis axis, uint16_t value);
  Result<void> Alive(Axis axis);
  Error FaultError(Axis axis, const std::string& context);
  std::string AxisName(Axis axis) const;

  Cia402Options options_;
  CanPort port_;
  CanOpenMaster master_;
  bool open_ = false;
  uint32_t velocity_[2] = {0, 0};  // last profile velocity written per axis
};

}  // namespace ptzcal::drivers
