// UvcPtz: a PtzDriver for UVC cameras whose pan, tilt and zoom are V4L2 controls
// (hardware-protocols.md section 5.5): V4L2_CID_PAN_ABSOLUTE / TILT_ABSOLUTE in arc-seconds and
// V4L2_CID_ZOOM_ABSOLUTE in the driver's raw units, ranges and steps read with VIDIOC_QUERYCTRL,
// and the relative / speed controls used where only those exist. Soft limits are not applied here
// (SoftLimitedPtz wraps this driver); a target outside the device's own range is refused.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "drivers/common/driver_error.h"
#include "drivers/ptz_driver.h"
#include "drivers/v4l2/v4l2_io.h"

namespace ptzcal::drivers {

struct UvcPtzOptions {
  std::string device = "/dev/video0";
  // Signs applied at the boundary (project convention: pan right +, tilt up +, as V4L2 defines
  // them); -1 for a camera mounted upside down or a model that inverts an axis.
  int pan_direction = 1;
  int tilt_direction = 1;
  int poll_interval_ms = 20;  // WaitIdle's read-back period
};

// What VIDIOC_QUERYCTRL said about one control.
struct UvcControlInfo {
  uint32_t id = 0;
  bool present = false;
  int32_t minimum = 0;
  int32_t maximum = 0;
  int32_t step = 1;
  int32_t default_value = 0;
  uint32_t flags = 0;
  bool Readable() const;
  bool Writable() const;
};

class UvcPtz final : public PtzDriver {
 public:
  // `io` is borrowed and must outlive this object; nullptr = the real system calls.
  explicit UvcPtz(UvcPtzOptions options, V4l2Io* io = nullptr);
  ~UvcPtz() override;
  UvcPtz(const UvcPtz&) = delete;
  UvcPtz& operator=(const UvcPtz&) = delete;

  std::string Name() const override;  // "uvc[/dev/video0]"
  Result<void> Open() override;
  void Close() override;
  bool IsOpen() const override { return fd_ >= 0; }
  PtzCapabilities Capabilities() const override;
  Result<void> MoveAbsolute(const AbsoluteMove& move) override;
  Result<void> MoveRelative(const RelativeMove& move) override;
  Result<void> MoveContinuous(const ContinuousMove& move) override;
  Result<void> Stop() override;
  Result<void> Home() override;
  Result<PtzPosition> Position() override;
  Result<void> WaitIdle(int timeout_ms) override;

  const UvcControlInfo& Control(uint32_t id) const;

 private:
  Result<void> Query(UvcControlInfo* info);
  Result<int32_t> Get(const UvcControlInfo& info);
  Result<void> Set(const UvcControlInfo& info, int32_t value);
  Result<int32_t> ToControl(const UvcControlInfo& info, double value, const char* what) const;
  Result<void> CheckOpen() const;

  UvcPtzOptions options_;
  V4l2Io* io_;
  int fd_ = -1;
  UvcControlInfo pan_abs_, tilt_abs_, zoom_abs_;
  UvcControlInfo pan_rel_, tilt_rel_, pan_speed_, tilt_speed_, zoom_cont_;
  std::optional<int32_t> pan_target_, tilt_target_, zoom_target_;  // last absolute commands
  bool continuous_active_ = false;
};

}  // namespace ptzcal::drivers
