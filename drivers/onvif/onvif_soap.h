// The ONVIF wire format the onvif driver speaks: SOAP 1.2 envelopes (ONVIF Core Specification,
// 5.1-5.3) with a WS-Security UsernameToken (OASIS Username Token Profile 1.0, 3.1: PasswordDigest
// = Base64(SHA-1(nonce + created + password))), the requests of the device, media and PTZ
// services the driver uses, and the parsers of their answers. Pure functions of text: no I/O, so
// that the parsers can be fed random and mutated answers (the fuzz test).
//
// A parser accepts a SOAP 1.2 envelope whose body is the expected response element, in its
// service's namespace; a SOAP fault is an error naming its code, subcode and reason (kDeviceError,
// or an authentication failure for ter:NotAuthorized); anything else -- not XML, another envelope,
// a missing element, a number that does not parse -- is kGarbledReply saying what was wrong.
// Elements are matched by namespace and local name, never by prefix or by string search.
#pragma once

#include <ctime>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "drivers/common/driver_error.h"

namespace ptzcal::drivers::onvif {

inline constexpr std::string_view kSoap12Namespace = "http://www.w3.org/2003/05/soap-envelope";
inline constexpr std::string_view kDeviceNamespace = "http://www.onvif.org/ver10/device/wsdl";
inline constexpr std::string_view kMediaNamespace = "http://www.onvif.org/ver10/media/wsdl";
inline constexpr std::string_view kPtzNamespace = "http://www.onvif.org/ver20/ptz/wsdl";
inline constexpr std::string_view kGenericPanTiltSpace =
    "http://www.onvif.org/ver10/tptz/PanTiltSpaces/PositionGenericSpace";
inline constexpr std::string_view kDegreesPanTiltSpace =
    "http://www.onvif.org/ver10/tptz/PanTiltSpaces/SphericalPositionSpaceDegrees";
inline constexpr std::string_view kGenericTranslationSpace =
    "http://www.onvif.org/ver10/tptz/PanTiltSpaces/TranslationGenericSpace";
inline constexpr std::string_view kDegreesTranslationSpace =
    "http://www.onvif.org/ver10/tptz/PanTiltSpaces/SphericalTranslationSpaceDegrees";

// The WS-Security header's token.
struct UsernameToken {
  std::string username;
  std::string nonce_base64;
  std::string created;  // xsd:dateTime, UTC
  std::string password_digest;
};
// Base64(SHA-1(nonce + created + password)) with the raw (decoded) nonce.
std::string PasswordDigest(std::string_view nonce, std::string_view created, std::string_view password);
// A token with 16 random bytes of nonce, created at `now` (the device's clock, as far as known).
Result<UsernameToken> MakeUsernameToken(const std::string& username, const std::string& password, std::time_t now);
std::string FormatUtc(std::time_t t);

// One value of a request: a PanTilt or Zoom vector (x, y and a space URI; y unused for zoom).
struct Vector {
  double x = 0.0;
  double y = 0.0;
  std::string space;
};

// The requests. `service_namespace` + "/" + `operation` is the SOAP action.
struct SoapRequest {
  std::string service_namespace;
  std::string operation;
  std::string envelope;  // the whole document
  std::string Action() const { return service_namespace + "/" + operation; }
  std::string ContentType() const { return "application/soap+xml; charset=utf-8; action=\"" + Action() + "\""; }
};
SoapRequest GetSystemDateAndTimeRequest();
SoapRequest GetServicesRequest(const std::optional<UsernameToken>& token);
SoapRequest GetCapabilitiesRequest(const std::optional<UsernameToken>& token);
SoapRequest GetProfilesRequest(const std::optional<UsernameToken>& token);
SoapRequest GetStreamUriRequest(const std::optional<UsernameToken>& token, const std::string& profile);
SoapRequest GetConfigurationOptionsRequest(const std::optional<UsernameToken>& token, const std::string& config);
// An axis left empty is not moved. Speeds are in the speed spaces (empty: the camera's default).
SoapRequest AbsoluteMoveRequest(const std::optional<UsernameToken>& token, const std::string& profile,
                                const std::optional<Vector>& pan_tilt, const std::optional<Vector>& zoom,
                                const std::optional<Vector>& pan_tilt_speed, const std::optional<Vector>& zoom_speed);
SoapRequest RelativeMoveRequest(const std::optional<UsernameToken>& token, const std::string& profile,
                                const std::optional<Vector>& pan_tilt, const std::optional<Vector>& zoom,
                                const std::optional<Vector>& pan_tilt_speed, const std::optional<Vector>& zoom_speed);
SoapRequest ContinuousMoveRequest(const std::optional<UsernameToken>& token, const std::string& profile,
                                  const Vector& pan_tilt, const Vector& zoom);
SoapRequest StopRequest(const std::optional<UsernameToken>& token, const std::string& profile);
SoapRequest GetStatusRequest(const std::optional<UsernameToken>& token, const std::string& profile);

// A SOAP fault, when the answer is one.
struct SoapFault {
  std::string code;     // "env:Sender"
  std::string subcode;  // "ter:NotAuthorized" (the innermost), or empty
  std::string reason;
  bool NotAuthorized() const;
};
std::optional<SoapFault> FaultOf(std::string_view body);
// The error a fault is: "SOAP fault env:Sender/ter:InvalidArgVal: reason" (kDeviceError).
Error FaultError(const SoapFault& fault, std::string_view operation);

// The answers.
struct ServiceAddresses {
  std::string media;
  std::string ptz;
};
Result<ServiceAddresses> ParseGetServices(std::string_view body);
Result<ServiceAddresses> ParseGetCapabilities(std::string_view body);
Result<std::time_t> ParseGetSystemDateAndTime(std::string_view body);

struct Profile {
  std::string token;
  std::string name;
  std::string ptz_configuration;  // token; empty when the profile has no PTZ configuration
};
Result<std::vector<Profile>> ParseGetProfiles(std::string_view body);
Result<std::string> ParseGetStreamUri(std::string_view body);

struct Range {
  double min = 0.0;
  double max = 0.0;
};
struct Space {
  std::string uri;
  Range x;
  std::optional<Range> y;  // absent for zoom and speed spaces
};
struct PtzSpaces {
  std::vector<Space> absolute_pan_tilt;
  std::vector<Space> absolute_zoom;
  std::vector<Space> relative_pan_tilt;
  std::vector<Space> relative_zoom;
  std::vector<Space> continuous_pan_tilt;
  std::vector<Space> continuous_zoom;
  std::vector<Space> pan_tilt_speed;
  std::vector<Space> zoom_speed;
};
Result<PtzSpaces> ParseGetConfigurationOptions(std::string_view body);

struct PtzStatus {
  std::optional<Vector> pan_tilt;
  std::optional<Vector> zoom;
  std::optional<bool> pan_tilt_moving;  // absent when the camera reports no MoveStatus
  std::optional<bool> zoom_moving;
};
Result<PtzStatus> ParseGetStatus(std::string_view body);
// An answer with nothing in it but the response element (AbsoluteMoveResponse, StopResponse).
Result<void> ParseEmptyResponse(std::string_view body, std::string_view service_namespace, std::string_view operation);

}  // namespace ptzcal::drivers::onvif
