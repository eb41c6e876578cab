#include "drivers/uvc/uvc_ptz.h"

#include <fcntl.h>
#include <linux/videodev2.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <thread>

namespace ptzcal::drivers {
namespace {

constexpr double kArcsecPerDeg = 3600.0;

Errc CodeFor(int err) {
  if (err == ENODEV || err == ENXIO || err == EIO) return Errc::kDeviceGone;
  if (err == EACCES || err == EINVAL) return Errc::kNotSupported;
  if (err == EBUSY) return Errc::kBusy;
  return Errc::kIo;
}

std::string Hex(uint32_t v) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "0x%08X", v);
  return buf;
}


}  // namespace

bool UvcControlInfo::Readable() const {
  return present && (flags & (V4L2_CTRL_FLAG_WRITE_ONLY | V4L2_CTRL_FLAG_DISABLED)) == 0;
}
bool UvcControlInfo::Writable() const {
  return present && (flags & (V4L2_CTRL_FLAG_READ_ONLY | V4L2_CTRL_FLAG_DISABLED)) == 0;
}

UvcPtz::UvcPtz(UvcPtzOptions options, V4l2Io* io)
    : options_(std::move(options)), io_(io != nullptr ? io : &SystemV4l2Io()) {
  pan_abs_.id = V4L2_CID_PAN_ABSOLUTE;
  tilt_abs_.id = V4L2_CID_TILT_ABSOLUTE;
  zoom_abs_.id = V4L2_CID_ZOOM_ABSOLUTE;
  pan_rel_.id = V4L2_CID_PAN_RELATIVE;
  tilt_rel_.id = V4L2_CID_TILT_RELATIVE;
  pan_speed_.id = V4L2_CID_PAN_SPEED;
  tilt_speed_.id = V4L2_CID_TILT_SPEED;
  zoom_cont_.id = V4L2_CID_ZOOM_CONTINUOUS;
}

UvcPtz::~UvcPtz() { Close(); }

std::string UvcPtz::Name() const { return "uvc[" + options_.device + "]"; }

Result<void> UvcPtz::CheckOpen() const {
  if (fd_ < 0) return MakeError(Errc::kNotOpen, Name() + " is not open");
  return {};
}

const UvcControlInfo& UvcPtz::Control(uint32_t id) const {
  for (const UvcControlInfo* c : {&pan_abs_, &tilt_abs_, &zoom_abs_, &pan_rel_, &tilt_rel_, &pan_speed_,
                                  &tilt_speed_, &zoom_cont_})
    if (c->id == id) return *c;
  static const UvcControlInfo kNone;
  return kNone;
}

Result<void> UvcPtz::Query(UvcControlInfo* info) {
  v4l2_queryctrl q{};
  q.id = info->id;
  info->present = false;
  const int r = io_->Ioctl(fd_, VIDIOC_QUERYCTRL, &q);
  if (r == -EINVAL) return {};  // the camera lacks this control
  if (r < 0) return MakeError(CodeFor(-r), Name() + ": VIDIOC_QUERYCTRL " + Hex(info->id) + " failed", -r);
  if ((q.flags & V4L2_CTRL_FLAG_DISABLED) != 0) return {};
  info->present = true;
  info->minimum = q.minimum;
  info->maximum = q.maximum;
  info->step = q.step > 0 ? q.step : 1;
  info->default_value = q.default_value;
  info->flags = q.flags;
  return {};
}

Result<void> UvcPtz::Open() {
  if (fd_ >= 0) return {};
  const int fd = io_->Open(options_.device, O_RDWR | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    const Errc code = (-fd == ENOENT || -fd == ENODEV || -fd == ENXIO) ? Errc::kDeviceGone : Errc::kIo;
    return MakeError(code, "cannot open " + options_.device, -fd);
  }
  fd_ = fd;
  for (UvcControlInfo* c : {&pan_abs_, &tilt_abs_, &zoom_abs_, &pan_rel_, &tilt_rel_, &pan_speed_, &tilt_speed_,
                            &zoom_cont_}) {
    if (auto r = Query(c); !r) {
      Close();
      return r;
    }
  }
  if (!pan_abs_.present && !tilt_abs_.present && !zoom_abs_.present && !pan_rel_.present && !tilt_rel_.present &&
      !pan_speed_.present && !tilt_speed_.present && !zoom_cont_.present) {
    Close();
    return MakeError(Errc::kNotSupported, options_.device + " has no pan, tilt or zoom control");
  }
  return {};
}

void UvcPtz::Close() {
  if (fd_ >= 0) {
    if (continuous_active_) (void)Stop();
    (void)io_->Close(fd_);
  }
  fd_ = -1;
  pan_target_.reset();
  tilt_target_.reset();
  zoom_target_.reset();
  continuous_active_ = false;
}

PtzCapabilities UvcPtz::Capabilities() const {
  PtzCapabilities caps;
  caps.has_pan = pan_abs_.present || pan_rel_.present || pan_speed_.present;
  caps.has_tilt = tilt_abs_.present || tilt_rel_.present || tilt_speed_.present;
  caps.has_zoom = zoom_abs_.present || zoom_cont_.present;
  caps.absolute_move = pan_abs_.Writable() || tilt_abs_.Writable() || zoom_abs_.Writable();
  caps.relative_move = caps.absolute_move || pan_rel_.Writable() || tilt_rel_.Writable();
  caps.continuous_move = pan_speed_.Writable() || tilt_speed_.Writable() || pan_rel_.Writable() ||
                         tilt_rel_.Writable() || zoom_cont_.Writable();
  caps.reports_position = pan_abs_.Readable() || tilt_abs_.Readable();
  auto range = [](const UvcControlInfo& c, int dir) {
    double a = c.minimum / kArcsecPerDeg * dir, b = c.maximum / kArcsecPerDeg * dir;
    return AxisRange{std::min(a, b), std::max(a, b)};
  };
  if (pan_abs_.present) {
    caps.pan_deg = range(pan_abs_, options_.pan_direction);
    caps.pan_step_deg = pan_abs_.step / kArcsecPerDeg;
  }
  if (tilt_abs_.present) {
    caps.tilt_deg = range(tilt_abs_, options_.tilt_direction);
    caps.tilt_step_deg = tilt_abs_.step / kArcsecPerDeg;
  }
  if (zoom_abs_.present) caps.zoom_raw = AxisRange{double(zoom_abs_.minimum), double(zoom_abs_.maximum)};
  return caps;
}

Result<int32_t> UvcPtz::Get(const UvcControlInfo& info) {
  if (!info.Readable()) return MakeError(Errc::kNotSupported, Name() + ": control " + Hex(info.id) + " cannot be read");
  v4l2_control c{};
  c.id = info.id;
  if (int r = io_->Ioctl(fd_, VIDIOC_G_CTRL, &c); r < 0)
    return MakeError(CodeFor(-r), Name() + ": VIDIOC_G_CTRL " + Hex(info.id) + " failed", -r);
  return c.value;
}

Result<void> UvcPtz::Set(const UvcControlInfo& info, int32_t value) {
  if (!info.Writable()) return MakeError(Errc::kNotSupported, Name() + ": control " + Hex(info.id) + " cannot be written");
  v4l2_control c{};
  c.id = info.id;
  c.value = value;
  if (int r = io_->Ioctl(fd_, VIDIOC_S_CTRL, &c); r < 0)
    return MakeError(CodeFor(-r), Name() + ": VIDIOC_S_CTRL " + Hex(info.id) + " = " + std::to_string(value) + " failed", -r);
  return {};
}

Result<int32_t> UvcPtz::ToControl(const UvcControlInfo& info, double value, const char* what) const {
  if (!std::isfinite(value)) return MakeError(Errc::kInvalidArgument, std::string(what) + " is not finite");
  // Round to the control's step, counted from its minimum, as uvcvideo does.
  const double steps = std::round((value - info.minimum) / info.step);
  const double v = info.minimum + steps * info.step;
  if (v < info.minimum || v > info.maximum)
    return MakeError(Errc::kInvalidArgument, std::string(what) + " " + std::to_string(value) + " is outside the device range [" +
                                                 std::to_string(info.minimum) + ", " + std::to_string(info.maximum) + "]");
  return static_cast<int32_t>(v);
}

Result<void> UvcPtz::MoveAbsolute(const AbsoluteMove& move) {
  if (auto r = CheckOpen(); !r) return r;
  std::optional<int32_t> pan, tilt, zoom;
  if (move.pan_deg) {
    if (!pan_abs_.Writable()) return MakeError(Errc::kNotSupported, Name() + " has no absolute pan control");
    auto v = ToControl(pan_abs_, *move.pan_deg * kArcsecPerDeg * options_.pan_direction, "pan (arc-seconds)");
    if (!v) return std::unexpected(v.error());
    pan = *v;
  }
  if (move.tilt_deg) {
    if (!tilt_abs_.Writable()) return MakeError(Errc::kNotSupported, Name() + " has no absolute tilt control");
    auto v = ToControl(tilt_abs_, *move.tilt_deg * kArcsecPerDeg * options_.tilt_direction, "tilt (arc-seconds)");
    if (!v) return std::unexpected(v.error());
    tilt = *v;
  }
  if (move.zoom_raw || move.zoom) {
    if (!zoom_abs_.Writable()) return MakeError(Errc::kNotSupported, Name() + " has no absolute zoom control");
    double raw = 0.0;
    if (move.zoom_raw) {
      raw = *move.zoom_raw;
    } else {
      if (!std::isfinite(*move.zoom) || *move.zoom < 0.0 || *move.zoom > 1.0)
        return MakeError(Errc::kInvalidArgument, "normalised zoom must be in [0, 1]");
      raw = zoom_abs_.minimum + *move.zoom * (double(zoom_abs_.maximum) - zoom_abs_.minimum);
    }
    auto v = ToControl(zoom_abs_, raw, "zoom (raw)");
    if (!v) return std::unexpected(v.error());
    zoom = *v;
  }
  // Everything validated before the first write, so a refused move sends nothing.
  if (pan) {
    if (auto r = Set(pan_abs_, *pan); !r) return r;
    pan_target_ = pan;
  }
  if (tilt) {
    if (auto r = Set(tilt_abs_, *tilt); !r) return r;
    tilt_target_ = tilt;
  }
  if (zoom) {
    if (auto r = Set(zoom_abs_, *zoom); !r) return r;
    zoom_target_ = zoom;
  }
  return {};
}

Result<void> UvcPtz::MoveRelative(const RelativeMove& move) {
  if (auto r = CheckOpen(); !r) return r;
  if (!std::isfinite(move.pan_deg) || !std::isfinite(move.tilt_deg) || !std::isfinite(move.zoom))
    return MakeError(Errc::kInvalidArgument, "relative move is not finite");
  AbsoluteMove abs;
  bool use_abs = false;
  if (move.pan_deg != 0.0 && pan_abs_.Readable() && pan_abs_.Writable()) {
    auto cur = Get(pan_abs_);
    if (!cur) return std::unexpected(cur.error());
    abs.pan_deg = *cur / kArcsecPerDeg * options_.pan_direction + move.pan_deg;
    use_abs = true;
  } else if (move.pan_deg != 0.0) {
    if (!pan_rel_.Writable()) return MakeError(Errc::kNotSupported, Name() + " cannot move pan relatively");
    // The unit of PAN_RELATIVE is undefined by V4L2; arc-seconds, as the absolute control, is assumed.
    auto v = ToControl(pan_rel_, move.pan_deg * kArcsecPerDeg * options_.pan_direction, "relative pan");
    if (!v) return std::unexpected(v.error());
    if (auto r = Set(pan_rel_, *v); !r) return r;
  }
  if (move.tilt_deg != 0.0 && tilt_abs_.Readable() && tilt_abs_.Writable()) {
    auto cur = Get(tilt_abs_);
    if (!cur) return std::unexpected(cur.error());
    abs.tilt_deg = *cur / kArcsecPerDeg * options_.tilt_direction + move.tilt_deg;
    use_abs = true;
  } else if (move.tilt_deg != 0.0) {
    if (!tilt_rel_.Writable()) return MakeError(Errc::kNotSupported, Name() + " cannot move tilt relatively");
    auto v = ToControl(tilt_rel_, move.tilt_deg * kArcsecPerDeg * options_.tilt_direction, "relative tilt");
    if (!v) return std::unexpected(v.error());
    if (auto r = Set(tilt_rel_, *v); !r) return r;
  }
  if (move.zoom != 0.0) {
    if (!zoom_abs_.Readable() || !zoom_abs_.Writable())
      return MakeError(Errc::kNotSupported, Name() + " cannot move zoom relatively");
    auto cur = Get(zoom_abs_);
    if (!cur) return std::unexpected(cur.error());
    const double span = double(zoom_abs_.maximum) - zoom_abs_.minimum;
    abs.zoom_raw = *cur + move.zoom * span;
    use_abs = true;
  }
  return use_abs ? MoveAbsolute(abs) : Result<void>{};
}

Result<void> UvcPtz::MoveContinuous(const ContinuousMove& move) {
  if (auto r = CheckOpen(); !r) return r;
  for (double s : {move.pan_speed, move.tilt_speed, move.zoom_speed})
    if (!std::isfinite(s) || s < -1.0 || s > 1.0) return MakeError(Errc::kInvalidArgument, "speed outside [-1, 1]");
  auto write = [&](const UvcControlInfo& speed, const UvcControlInfo& rel, double fraction, int dir,
                   const char* axis) -> Result<void> {
    const UvcControlInfo& c = speed.Writable() ? speed : rel;
    if (!c.Writable()) {
      if (fraction == 0.0) return {};
      return MakeError(Errc::kNotSupported, Name() + " has no " + axis + " speed control");
    }
    // The kernel derives min = -max for speed controls; use the larger magnitude as full speed.
    const double full = std::max(std::abs(double(c.maximum)), std::abs(double(c.minimum)));
    const int32_t value = static_cast<int32_t>(std::clamp(std::round(fraction * dir * full), double(c.minimum), double(c.maximum)));
    return Set(c, value);
  };
  if (auto r = write(pan_speed_, pan_rel_, move.pan_speed, options_.pan_direction, "pan"); !r) return r;
  if (auto r = write(tilt_speed_, tilt_rel_, move.tilt_speed, options_.tilt_direction, "tilt"); !r) return r;
  if (zoom_cont_.Writable()) {
    const double full = std::max(std::abs(double(zoom_cont_.maximum)), std::abs(double(zoom_cont_.minimum)));
    if (auto r = Set(zoom_cont_, static_cast<int32_t>(std::round(move.zoom_speed * full))); !r) return r;
  } else if (move.zoom_speed != 0.0) {
    return MakeError(Errc::kNotSupported, Name() + " has no continuous zoom control");
  }
  continuous_active_ = move.pan_speed != 0.0 || move.tilt_speed != 0.0 || move.zoom_speed != 0.0;
  return {};
}

Result<void> UvcPtz::Stop() {
  if (auto r = CheckOpen(); !r) return r;
  // Speed and relative controls latch until a 0 is written: stop every one the camera has.
  Result<void> first_error;
  for (const UvcControlInfo* c : {&pan_speed_, &tilt_speed_, &zoom_cont_}) {
    if (!c->Writable()) continue;
    if (auto r = Set(*c, 0); !r && first_error) first_error = r;
  }
  if (!pan_speed_.Writable() && pan_rel_.Writable())
    if (auto r = Set(pan_rel_, 0); !r && first_error) first_error = r;
  if (!tilt_speed_.Writable() && tilt_rel_.Writable())
    if (auto r = Set(tilt_rel_, 0); !r && first_error) first_error = r;
  continuous_active_ = false;
  // An absolute move in flight is stopped by commanding the position read back now.
  for (auto [info, target] : {std::pair{&pan_abs_, &pan_target_}, std::pair{&tilt_abs_, &tilt_target_}}) {
    if (!target->has_value() || !info->Readable() || !info->Writable()) continue;
    auto cur = Get(*info);
    if (!cur) {
      if (first_error) first_error = std::unexpected(cur.error());
      continue;
    }
    if (*cur != **target) {
      if (auto r = Set(*info, *cur); !r && first_error) first_error = r;
      *target = *cur;
    }
  }
  return first_error;
}

Result<void> UvcPtz::Home() {
  if (auto r = CheckOpen(); !r) return r;
  AbsoluteMove m;
  if (pan_abs_.Writable()) m.pan_deg = 0.0;
  if (tilt_abs_.Writable()) m.tilt_deg = 0.0;
  if (!m.pan_deg && !m.tilt_deg) return MakeError(Errc::kNotSupported, Name() + " has no absolute pan/tilt control");
  return MoveAbsolute(m);
}

Result<PtzPosition> UvcPtz::Position() {
  if (auto r = CheckOpen(); !r) return std::unexpected(r.error());
  PtzPosition p;
  if (pan_abs_.Readable()) {
    auto v = Get(pan_abs_);
    if (!v) return std::unexpected(v.error());
    p.pan_deg = *v / kArcsecPerDeg * options_.pan_direction;
    if (pan_target_ && *pan_target_ != *v) p.moving = true;
  }
  if (tilt_abs_.Readable()) {
    auto v = Get(tilt_abs_);
    if (!v) return std::unexpected(v.error());
    p.tilt_deg = *v / kArcsecPerDeg * options_.tilt_direction;
    if (tilt_target_ && *tilt_target_ != *v) p.moving = true;
  }
  if (zoom_abs_.Readable()) {
    auto v = Get(zoom_abs_);
    if (!v) return std::unexpected(v.error());
    p.zoom_raw = *v;
    const double span = double(zoom_abs_.maximum) - zoom_abs_.minimum;
    p.zoom = span > 0 ? (*v - zoom_abs_.minimum) / span : 0.0;
  }
  if (continuous_active_) p.moving = true;
  return p;
}

Result<void> UvcPtz::WaitIdle(int timeout_ms) {
  if (auto r = CheckOpen(); !r) return r;
  if (timeout_ms < 0) return MakeError(Errc::kInvalidArgument, "negative timeout");
  if (continuous_active_) return MakeError(Errc::kBusy, Name() + ": continuous motion runs until Stop()");
  if (!pan_abs_.Readable() && !tilt_abs_.Readable())
    return MakeError(Errc::kNotSupported, Name() + " reports no position, so idle cannot be observed");
  // Idle = the read-back reached the commanded target, or stopped changing for three periods
  // (cameras that clamp or report the position in coarser units than they accept).
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  std::optional<std::pair<int32_t, int32_t>> last;
  int unchanged = 0;
  for (;;) {
    int32_t pan = 0, tilt = 0;
    bool reached = true;
    if (pan_abs_.Readable()) {
      auto v = Get(pan_abs_);
      if (!v) return std::unexpected(v.error());
      pan = *v;
      if (pan_target_ && std::abs(int64_t(*pan_target_) - pan) > pan_abs_.step) reached = false;
    }
    if (tilt_abs_.Readable()) {
      auto v = Get(tilt_abs_);
      if (!v) return std::unexpected(v.error());
      tilt = *v;
      if (tilt_target_ && std::abs(int64_t(*tilt_target_) - tilt) > tilt_abs_.step) reached = false;
    }
    if (reached) return {};
    if (last && *last == std::pair{pan, tilt}) {
      if (++unchanged >= 3) return {};
    } else {
      unchanged = 0;
    }
    last = std::pair{pan, tilt};
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now()).count();
    if (left <= 0) return MakeError(Errc::kTimeout, Name() + ": still moving after " + std::to_string(timeout_ms) + " ms");
    // The read-back period, not a guess of when the motion ends (a V4L2 fd cannot be polled for it).
    std::this_thread::sleep_for(std::chrono::milliseconds(std::min<int64_t>(left, std::max(1, options_.poll_interval_ms))));
  }
}

}  // namespace ptzcal::drivers
