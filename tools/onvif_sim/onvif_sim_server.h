// OnvifSimServer: a simulated ONVIF IP camera's HTTP side (device, media and PTZ services, SOAP
// 1.2 over HTTP on libmicrohttpd), answering from a SimulatedHead it shares with whatever else
// shows that head (the RTSP stream of `ptzcal sim-ip`). For the tests of the onvif driver, for
// `ptzcal sim-ip` and for bring-up without a camera.
//
// It checks every request on its own, with code of its own (never the driver's): a well-formed
// SOAP 1.2 envelope (http://www.w3.org/2003/05/soap-envelope), the Content-Type
// application/soap+xml whose action parameter, when given, names the body's element, an
// operation the addressed service has, and the credentials: a WS-Security UsernameToken whose
// PasswordDigest = Base64(SHA-1(nonce + created + password)) it recomputes, or HTTP digest
// authentication (RFC 7616, MD5), whichever the options accept. A request that breaks a rule is
// answered with a SOAP fault and recorded in violations(), which tests assert empty.
//
// Faults on request (SetFaults): SOAP faults with a chosen code and reason, stalled answers,
// garbled (non-XML or truncated) answers.
//
// Spaces: the camera's generic pan/tilt position space -1..1 spans pan_range_deg/tilt_range_deg
// of the head, in the camera's own sense (invert_pan: generic x grows to the left). With
// publish_degrees the camera also publishes a spherical position space in degrees (its own
// sense), as some cameras do.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <limits>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "drivers/common/driver_error.h"
#include "drivers/ptz_driver.h"
#include "tools/onvif_sim/simulated_head.h"

struct MHD_Daemon;
struct MHD_Connection;

namespace ptzcal::sim_ip {

enum class OnvifAuth {
  kWsSecurity,  // UsernameToken PasswordDigest only (HTTP digest is refused with 401 and no challenge)
  kHttpDigest,  // HTTP digest only (a UsernameToken alone gets 401 and a digest challenge)
  kEither,      // either one is enough
  kNone,        // no authentication required (credentials sent are still checked)
};

struct OnvifSimOptions {
  std::string bind_address = "127.0.0.1";
  uint16_t port = 0;  // 0: an ephemeral port (port() says which)
  std::string username = "admin";
  std::string password = "secret";
  OnvifAuth auth = OnvifAuth::kEither;
  bool get_services = true;  // false: GetServices is answered with ter:ActionNotSupported (old cameras)
  // What the generic position space -1..1 spans on this camera, in degrees of the head.
  drivers::AxisRange pan_range_deg{-170.0, 170.0};
  drivers::AxisRange tilt_range_deg{-30.0, 90.0};
  bool invert_pan = false;   // the camera's x grows to the left
  bool invert_tilt = false;  // the camera's y grows downwards
  bool publish_degrees = false;  // also publish SphericalPositionSpaceDegrees
  // The first profile has no PTZ configuration (as on many cameras: a second stream); the PTZ
  // profile is the second one, with this token.
  std::string ptz_profile_token = "profile_ptz";
  std::string stream_uri = "rtsp://127.0.0.1:8554/stream";  // what GetStreamUri answers
  int max_request_bytes = 64 * 1024;
};

struct OnvifSimFaults {
  int soap_fault_next = 0;  // the next N requests are answered with this fault
  std::string fault_code = "env:Receiver";
  std::string fault_subcode = "ter:Action";
  std::string fault_reason = "simulated failure";
  int stall_next = 0;     // the next N requests are answered after stall_ms (or never, while stalled)
  int stall_ms = 60000;
  int garble_next = 0;    // the next N answers are garbage instead of XML
  bool truncate = false;  // garbled answers are a truncated envelope rather than random bytes
};

// One request as the server saw it.
struct OnvifSimRequest {
  std::string path;    // "/onvif/ptz_service"
  std::string action;  // the body's element, "AbsoluteMove"
  std::string auth;    // "ws-security", "http-digest" or "none"
  int http_status = 200;
  std::string problem;  // empty when the request was valid; else why it was refused
  bool violation = false;  // the problem is the client's protocol error (not a wrong password)
  // The target an AbsoluteMove or RelativeMove asked for, in head degrees (NaN: axis not moved).
  double pan_target_deg = std::numeric_limits<double>::quiet_NaN();
  double tilt_target_deg = std::numeric_limits<double>::quiet_NaN();
};

class OnvifSimServer {
 public:
  OnvifSimServer(SimulatedHead& head, OnvifSimOptions options = {});
  ~OnvifSimServer();
  OnvifSimServer(const OnvifSimServer&) = delete;
  OnvifSimServer& operator=(const OnvifSimServer&) = delete;

  drivers::Result<void> Start();
  void Stop();  // also releases stalled answers at once

  uint16_t port() const { return port_; }
  std::string device_url() const;  // http://127.0.0.1:<port>/onvif/device_service

  void SetFaults(const OnvifSimFaults& faults);
  void SetStreamUri(const std::string& uri);
  void SetPassword(const std::string& password);

  std::vector<OnvifSimRequest> requests() const;
  // The requests that broke a rule of SOAP 1.2, of the action, or of the authentication schemes
  // (a wrong password alone is not a violation: that is the user's mistake, not the driver's).
  std::vector<std::string> violations() const;
  void ClearLog();

  // The mapping of the camera's generic space (-1..1) onto head degrees, in the camera's sense.
  double PanFromGeneric(double x) const;
  double TiltFromGeneric(double y) const;
  double GenericFromPan(double pan_deg) const;
  double GenericFromTilt(double tilt_deg) const;

 private:
  friend struct OnvifSimCallbacks;
  struct Reply {
    int status = 200;
    std::string body;
    std::string content_type = "application/soap+xml; charset=utf-8";
    bool digest_challenge = false;
    bool garble = false;
  };
  Reply Answer(MHD_Connection* c, const std::string& path, const std::string& method, const std::string& body,
               OnvifSimRequest& log);
  bool Stall(int ms);  // false when the server stopped meanwhile

  SimulatedHead& head_;
  OnvifSimOptions options_;
  MHD_Daemon* daemon_ = nullptr;
  uint16_t port_ = 0;
  std::string digest_random_;
  mutable std::mutex mutex_;
  std::condition_variable stop_cv_;
  bool stopping_ = false;
  OnvifSimFaults faults_;
  std::vector<OnvifSimRequest> requests_;
  std::vector<std::string> violations_;
  std::vector<std::string> nonces_seen_;
};

}  // namespace ptzcal::sim_ip
