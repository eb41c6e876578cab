// OnvifDriver: a PtzDriver for IP cameras through ONVIF's PTZ service (ONVIF PTZ Service
// Specification; the Profile S/T PTZ feature set), SOAP 1.2 over HTTP (onvif_soap.h) through an
// HttpTransport (http_transport.h).
//
// Open() finds the media and PTZ service addresses (GetServices, or GetCapabilities on cameras
// without it), the profile (the one configured, else the first with a PTZ configuration) and the
// spaces (GetConfigurationOptions), then maps them to the project's degrees:
//   - pan_range_deg/tilt_range_deg, when configured, are what the generic position space
//     (-1..1, or the XRange/YRange the camera publishes) spans, linearly;
//   - else a spherical position space in degrees, when the camera publishes one, is used as is;
//   - else Open() fails, asking for the ranges: a generic space means nothing in degrees alone.
// invert_pan/invert_tilt turn the camera's sense into ptzcal's (pan positive to the right, tilt
// positive up). Zoom stays raw (the camera's zoom position space) and normalised.
//
// Authentication: a WS-Security UsernameToken with PasswordDigest on every request (Created from
// the device's clock, learnt with GetSystemDateAndTime, which ONVIF lets anyone call); when the
// device answers 401 with a digest challenge instead, HTTP digest from then on.
//
// Errors: a SOAP fault is kDeviceError naming its code, subcode and reason (an authentication
// failure says so); the transport's timeouts and refused connections are kTimeout/kDeviceGone;
// an answer that is not the expected SOAP is kGarbledReply. The daemon reports all of them as
// device-error.
#pragma once

#include <ctime>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "drivers/common/clock.h"
#include "drivers/onvif/http_transport.h"
#include "drivers/onvif/onvif_soap.h"
#include "drivers/ptz_driver.h"

namespace ptzcal::drivers {

struct OnvifOptions {
  std::string url;  // the device service, http://camera/onvif/device_service
  std::string username;
  std::string password;
  std::string password_file;  // when set, the password is its first line (read at Open())
  std::string profile;  // empty: the first profile with a PTZ configuration
  int timeout_ms = 5000;
  std::optional<AxisRange> pan_range_deg;   // what the generic space spans; empty: the camera's degrees
  std::optional<AxisRange> tilt_range_deg;
  bool invert_pan = false;
  bool invert_tilt = false;
  // Degrees per second at full continuous velocity (ONVIF publishes none); 0: unknown. The soft
  // limits stop a continuous move this far ahead of a limit (drivers/common/soft_limits.h).
  double max_pan_speed_dps = 0.0;
  double max_tilt_speed_dps = 0.0;
  int poll_ms = 20;  // WaitIdle's GetStatus period
};

// The first line of a password file, which must not be readable by everyone (a secret).
Result<std::string> ReadPasswordFile(const std::string& path);

class OnvifDriver final : public PtzDriver {
 public:
  OnvifDriver(std::unique_ptr<onvif::HttpTransport> transport, OnvifOptions options, Clock* clock = nullptr);

  std::string Name() const override { return "onvif[" + options_.url + "]"; }
  Result<void> Open() override;
  void Close() override { open_ = false; }
  bool IsOpen() const override { return open_; }
  PtzCapabilities Capabilities() const override { return caps_; }
  Result<void> MoveAbsolute(const AbsoluteMove& move) override;
  Result<void> MoveRelative(const RelativeMove& move) override;
  Result<void> MoveContinuous(const ContinuousMove& move) override;
  Result<void> Stop() override;
  Result<void> Home() override;
  Result<PtzPosition> Position() override;
  Result<void> WaitIdle(int timeout_ms) override;

  // What Open() found (for `ptzcal ptz status` and the tests).
  const std::string& profile_token() const { return profile_; }
  const std::string& ptz_address() const { return ptz_url_; }
  const std::string& media_address() const { return media_url_; }
  bool using_http_digest() const { return http_digest_; }
  // The RTSP URL of the profile (GetStreamUri).
  Result<std::string> StreamUri();

 private:
  // One axis' map between the camera's position space and degrees.
  struct AxisMap {
    onvif::Range space;       // the camera's values
    AxisRange degrees;        // what they span
    bool invert = false;
    double ToDegrees(double v) const;
    double FromDegrees(double deg) const;
    double DegreesPerUnit() const { return (degrees.max - degrees.min) / (space.max - space.min); }
  };
  Result<std::string> Call(const std::string& url, const std::function<onvif::SoapRequest(
                                                       const std::optional<onvif::UsernameToken>&)>& build);
  Result<void> Ready() const;
  Result<void> Discover();
  Result<void> LearnSpaces();
  Clock& clock() const { return clock_ ? *clock_ : MonotonicClock(); }

  std::unique_ptr<onvif::HttpTransport> transport_;
  OnvifOptions options_;
  Clock* clock_;
  bool open_ = false;
  bool http_digest_ = false;
  bool last_move_status_known_ = true;  // the last GetStatus had a MoveStatus
  std::time_t clock_offset_s_ = 0;  // device UTC - ours
  std::string media_url_, ptz_url_, profile_, ptz_config_;
  PtzCapabilities caps_;
  AxisMap pan_, tilt_;
  std::optional<AxisMap> generic_pan_, generic_tilt_;  // the generic space, when the maps are for degrees
  std::string pan_tilt_space_;  // the absolute position space URI the maps are for
  std::optional<onvif::Space> translation_, velocity_, speed_, zoom_, zoom_translation_, zoom_velocity_, zoom_speed_;
};

}  // namespace ptzcal::drivers
