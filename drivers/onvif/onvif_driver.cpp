#include "drivers/onvif/onvif_driver.h"

#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <sstream>

namespace ptzcal::drivers {
namespace {

using onvif::SoapRequest;
using onvif::UsernameToken;
using onvif::Vector;
using Token = std::optional<UsernameToken>;

std::string Deg(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

std::unexpected<Error> WithContext(Error e, const std::string& context) {
  e.message = context + ": " + e.message;
  return std::unexpected(std::move(e));
}

// A value of a space, clamped when it lies within rounding of an end (a move to the very end of
// the range must not be refused for 1e-16), else nullopt when outside.
std::optional<double> InRange(double v, const onvif::Range& r) {
  const double eps = 1e-9 * std::max(1.0, r.max - r.min);
  if (v < r.min - eps || v > r.max + eps || !std::isfinite(v)) return std::nullopt;
  return std::clamp(v, r.min, r.max);
}

const onvif::Space* Find(const std::vector<onvif::Space>& spaces, std::string_view uri) {
  for (const auto& s : spaces)
    if (s.uri == uri) return &s;
  return nullptr;
}

std::optional<onvif::Space> FirstOrGeneric(const std::vector<onvif::Space>& spaces, std::string_view generic_suffix) {
  for (const auto& s : spaces)
    if (s.uri.ends_with(generic_suffix)) return s;
  if (!spaces.empty()) return spaces.front();
  return std::nullopt;
}

// A SOAP fault other than an authentication failure: the device refused this one operation.
bool IsPlainFault(const Error& e) {
  return e.code == Errc::kDeviceError && e.message.find("SOAP fault") != std::string::npos &&
         e.message.find("authentication failed") == std::string::npos;
}

// A signed fraction in [-1, 1] of a space whose range is [min, max] around 0.
double Scale(double fraction, const onvif::Range& r) { return fraction >= 0 ? fraction * r.max : -fraction * r.min; }

}  // namespace

Result<std::string> ReadPasswordFile(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0)
    return MakeError(Errc::kInvalidArgument, "password_file " + path + ": " + std::strerror(errno), errno);
  if (st.st_mode & S_IROTH)
    return MakeError(Errc::kInvalidArgument,
                     "password_file " + path + " is readable by everyone: chmod o-r it (it holds a secret)");
  std::ifstream f(path);
  std::string line;
  if (!f || !std::getline(f, line))
    return MakeError(Errc::kInvalidArgument, "password_file " + path + " cannot be read or is empty");
  if (!line.empty() && line.back() == '\r') line.pop_back();
  return line;
}

double OnvifDriver::AxisMap::ToDegrees(double v) const {
  double t = (v - space.min) / (space.max - space.min);
  if (invert) t = 1.0 - t;
  return degrees.min + t * (degrees.max - degrees.min);
}

double OnvifDriver::AxisMap::FromDegrees(double deg) const {
  double t = (deg - degrees.min) / (degrees.max - degrees.min);
  if (invert) t = 1.0 - t;
  return space.min + t * (space.max - space.min);
}

OnvifDriver::OnvifDriver(std::unique_ptr<onvif::HttpTransport> transport, OnvifOptions options, Clock* clock)
    : transport_(std::move(transport)), options_(std::move(options)), clock_(clock) {}

Result<void> OnvifDriver::Ready() const {
  if (!open_) return MakeError(Errc::kNotOpen, Name() + " is not open");
  return {};
}

Result<std::string> OnvifDriver::Call(const std::string& url,
                                      const std::function<SoapRequest(const Token&)>& build) {
  const auto deadline = clock().After(options_.timeout_ms);
  for (int attempt = 0; attempt < 2; ++attempt) {
    Token token;
    if (!options_.username.empty() && !http_digest_) {
      auto t = onvif::MakeUsernameToken(options_.username, options_.password, std::time(nullptr) + clock_offset_s_);
      if (!t) return std::unexpected(t.error());
      token = *t;
    }
    const SoapRequest request = build(token);
    const std::string what = "ONVIF " + request.operation + " at " + url;
    onvif::HttpRequest http;
    http.url = url;
    http.content_type = request.ContentType();
    http.body = request.envelope;
    http.timeout_ms = std::max(1, clock().MsUntil(deadline));
    http.digest_auth = http_digest_ && !options_.username.empty();
    http.username = options_.username;
    http.password = options_.password;
    auto response = transport_->Post(http);
    if (!response) return WithContext(response.error(), "ONVIF " + request.operation);
    if (response->status == 401 && response->digest_challenge && !http_digest_ && !options_.username.empty() &&
        attempt == 0) {
      // The device wants HTTP digest (alone, or because it refused the token): from now on.
      http_digest_ = true;
      continue;
    }
    if (response->status == 401) {
      std::string m = "authentication failed (check username and password): " + what + " answered HTTP 401";
      if (auto f = onvif::FaultOf(response->body)) m += " with " + onvif::FaultError(*f, request.operation).message;
      return MakeError(Errc::kDeviceError, m);
    }
    if (response->status != 200) {
      if (auto f = onvif::FaultOf(response->body)) return std::unexpected(onvif::FaultError(*f, request.operation));
      return MakeError(Errc::kDeviceError, what + " answered HTTP " + std::to_string(response->status) +
                                               " without a SOAP fault");
    }
    return std::move(response->body);
  }
  return MakeError(Errc::kDeviceError, "authentication failed (check username and password)");
}

Result<void> OnvifDriver::Open() {
  if (open_) return {};
  if (options_.url.empty()) return MakeError(Errc::kInvalidArgument, "onvif: no device service url");
  http_digest_ = false;
  if (!options_.password_file.empty()) {
    auto password = ReadPasswordFile(options_.password_file);
    if (!password) return std::unexpected(password.error());
    options_.password = *password;
  }
  // The device's clock, for the token's Created (a camera refuses a token too far from its time).
  // Callable without authentication; a device that faults on it keeps our clock.
  auto time = Call(options_.url, [](const Token&) { return onvif::GetSystemDateAndTimeRequest(); });
  if (!time) {
    if (!IsPlainFault(time.error())) return std::unexpected(time.error());
  } else if (auto t = onvif::ParseGetSystemDateAndTime(*time)) {
    clock_offset_s_ = *t - std::time(nullptr);
  } else if (!IsPlainFault(t.error())) {
    return std::unexpected(t.error());
  }
  if (auto r = Discover(); !r) return r;
  if (auto r = LearnSpaces(); !r) return r;
  open_ = true;
  return {};
}

Result<void> OnvifDriver::Discover() {
  auto services = Call(options_.url, [](const Token& t) { return onvif::GetServicesRequest(t); });
  std::optional<onvif::ServiceAddresses> addresses;
  if (services) {
    auto parsed = onvif::ParseGetServices(*services);
    if (parsed) addresses = *parsed;
    else if (!IsPlainFault(parsed.error())) return std::unexpected(parsed.error());
  } else if (!IsPlainFault(services.error())) {
    return std::unexpected(services.error());
  }
  if (!addresses || addresses->ptz.empty() || addresses->media.empty()) {
    // Older devices (ONVIF before 2.0) know only GetCapabilities.
    auto caps = Call(options_.url, [](const Token& t) { return onvif::GetCapabilitiesRequest(t); });
    if (!caps) return std::unexpected(caps.error());
    auto parsed = onvif::ParseGetCapabilities(*caps);
    if (!parsed) return std::unexpected(parsed.error());
    addresses = *parsed;
  }
  if (addresses->ptz.empty()) return MakeError(Errc::kNotSupported, options_.url + " has no ONVIF PTZ service");
  if (addresses->media.empty()) return MakeError(Errc::kNotSupported, options_.url + " has no ONVIF media service");
  media_url_ = addresses->media;
  ptz_url_ = addresses->ptz;

  auto body = Call(media_url_, [](const Token& t) { return onvif::GetProfilesRequest(t); });
  if (!body) return std::unexpected(body.error());
  auto profiles = onvif::ParseGetProfiles(*body);
  if (!profiles) return std::unexpected(profiles.error());
  const onvif::Profile* chosen = nullptr;
  std::string known;
  for (const auto& p : *profiles) {
    known += (known.empty() ? "" : ", ") + p.token + (p.ptz_configuration.empty() ? " (no PTZ)" : "");
    if (options_.profile.empty() ? (!p.ptz_configuration.empty() && !chosen) : p.token == options_.profile) chosen = &p;
  }
  if (!chosen)
    return MakeError(options_.profile.empty() ? Errc::kNotSupported : Errc::kInvalidArgument,
                     options_.profile.empty() ? "no media profile of " + options_.url + " has a PTZ configuration (" +
                                                    known + ")"
                                              : "no profile '" + options_.profile + "' on " + options_.url +
                                                    " (it has " + known + ")");
  if (chosen->ptz_configuration.empty())
    return MakeError(Errc::kInvalidArgument, "profile '" + chosen->token + "' has no PTZ configuration");
  profile_ = chosen->token;
  ptz_config_ = chosen->ptz_configuration;
  return {};
}

Result<void> OnvifDriver::LearnSpaces() {
  auto body = Call(ptz_url_, [this](const Token& t) { return onvif::GetConfigurationOptionsRequest(t, ptz_config_); });
  if (!body) return std::unexpected(body.error());
  auto spaces = onvif::ParseGetConfigurationOptions(*body);
  if (!spaces) return std::unexpected(spaces.error());
  caps_ = PtzCapabilities{};
  const bool configured = options_.pan_range_deg && options_.tilt_range_deg;
  if (options_.pan_range_deg.has_value() != options_.tilt_range_deg.has_value())
    return MakeError(Errc::kInvalidArgument, "onvif: pan_range_deg and tilt_range_deg go together");
  const onvif::Space* position = nullptr;
  if (configured) {
    position = Find(spaces->absolute_pan_tilt, onvif::kGenericPanTiltSpace);
    if (!position && !spaces->absolute_pan_tilt.empty()) position = &spaces->absolute_pan_tilt.front();
    if (!position) return MakeError(Errc::kNotSupported, options_.url + " publishes no absolute pan/tilt space");
    pan_ = AxisMap{position->x, *options_.pan_range_deg, options_.invert_pan};
    tilt_ = AxisMap{*position->y, *options_.tilt_range_deg, options_.invert_tilt};
  } else {
    position = Find(spaces->absolute_pan_tilt, onvif::kDegreesPanTiltSpace);
    if (!position)
      return MakeError(Errc::kInvalidArgument,
                       options_.url + " publishes its pan/tilt only in the generic space (-1..1), which means "
                                      "nothing in degrees: set pan_range_deg and tilt_range_deg to what it spans");
    // Degrees in the camera's sense: ptzcal's are the same or their negatives.
    auto degrees = [](const onvif::Range& r, bool invert) {
      return invert ? AxisRange{-r.max, -r.min} : AxisRange{r.min, r.max};
    };
    pan_ = AxisMap{position->x, degrees(position->x, options_.invert_pan), options_.invert_pan};
    tilt_ = AxisMap{*position->y, degrees(*position->y, options_.invert_tilt), options_.invert_tilt};
  }
  if (!(position->x.max > position->x.min) || !(position->y->max > position->y->min))
    return MakeError(Errc::kGarbledReply, options_.url + " publishes an empty pan/tilt range");
  pan_tilt_space_ = position->uri;
  const bool degrees_space = pan_tilt_space_ == onvif::kDegreesPanTiltSpace;
  // A camera that moves in degrees may still report its status in the generic space, which then
  // spans the same degrees.
  generic_pan_.reset();
  generic_tilt_.reset();
  if (const auto* g = Find(spaces->absolute_pan_tilt, onvif::kGenericPanTiltSpace); g && degrees_space && g->y &&
                                                                                  g->x.max > g->x.min &&
                                                                                  g->y->max > g->y->min) {
    generic_pan_ = AxisMap{g->x, pan_.degrees, pan_.invert};
    generic_tilt_ = AxisMap{*g->y, tilt_.degrees, tilt_.invert};
  }
  translation_.reset();
  if (const auto* t = Find(spaces->relative_pan_tilt,
                           degrees_space ? onvif::kDegreesTranslationSpace : onvif::kGenericTranslationSpace))
    translation_ = *t;
  velocity_ = FirstOrGeneric(spaces->continuous_pan_tilt, "VelocityGenericSpace");
  speed_ = FirstOrGeneric(spaces->pan_tilt_speed, "GenericSpeedSpace");
  zoom_ = FirstOrGeneric(spaces->absolute_zoom, "PositionGenericSpace");
  zoom_translation_ = FirstOrGeneric(spaces->relative_zoom, "TranslationGenericSpace");
  zoom_velocity_ = FirstOrGeneric(spaces->continuous_zoom, "VelocityGenericSpace");
  zoom_speed_ = FirstOrGeneric(spaces->zoom_speed, "ZoomGenericSpeedSpace");

  caps_.pan_deg = {std::min(pan_.degrees.min, pan_.degrees.max), std::max(pan_.degrees.min, pan_.degrees.max)};
  caps_.tilt_deg = {std::min(tilt_.degrees.min, tilt_.degrees.max), std::max(tilt_.degrees.min, tilt_.degrees.max)};
  caps_.has_zoom = zoom_.has_value() && zoom_->x.max > zoom_->x.min;
  if (caps_.has_zoom) caps_.zoom_raw = {zoom_->x.min, zoom_->x.max};
  caps_.absolute_move = true;
  caps_.relative_move = translation_.has_value();
  caps_.continuous_move = velocity_.has_value();
  caps_.reports_position = true;
  caps_.max_pan_speed_dps = options_.max_pan_speed_dps;
  caps_.max_tilt_speed_dps = options_.max_tilt_speed_dps;
  return {};
}

Result<void> OnvifDriver::MoveAbsolute(const AbsoluteMove& move) {
  if (auto r = Ready(); !r) return r;
  if (!(move.speed > 0.0 && move.speed <= 1.0)) return MakeError(Errc::kInvalidArgument, "speed must be in (0, 1]");
  std::optional<Vector> pan_tilt, zoom, pt_speed, zoom_speed;
  if (move.pan_deg || move.tilt_deg) {
    // ONVIF moves pan and tilt together: an axis left out stays where the head reports it.
    double pan = move.pan_deg.value_or(0.0), tilt = move.tilt_deg.value_or(0.0);
    if (!move.pan_deg || !move.tilt_deg) {
      auto now = Position();
      if (!now) return std::unexpected(now.error());
      if (!move.pan_deg) pan = now->pan_deg;
      if (!move.tilt_deg) tilt = now->tilt_deg;
    }
    if (!std::isfinite(pan) || !std::isfinite(tilt)) return MakeError(Errc::kInvalidArgument, "angle not finite");
    auto x = InRange(pan_.FromDegrees(pan), pan_.space);
    auto y = InRange(tilt_.FromDegrees(tilt), tilt_.space);
    if (!x) return MakeError(Errc::kInvalidArgument, "pan " + Deg(pan) + " deg outside the camera's range " +
                                                         Deg(caps_.pan_deg.min) + ".." + Deg(caps_.pan_deg.max));
    if (!y) return MakeError(Errc::kInvalidArgument, "tilt " + Deg(tilt) + " deg outside the camera's range " +
                                                         Deg(caps_.tilt_deg.min) + ".." + Deg(caps_.tilt_deg.max));
    pan_tilt = Vector{*x, *y, pan_tilt_space_};
    if (speed_) pt_speed = Vector{move.speed * speed_->x.max, move.speed * speed_->x.max, speed_->uri};
  }
  if (move.zoom || move.zoom_raw) {
    if (!caps_.has_zoom) return MakeError(Errc::kNotSupported, Name() + " publishes no zoom position space");
    const double raw = move.zoom_raw ? *move.zoom_raw : zoom_->x.min + *move.zoom * (zoom_->x.max - zoom_->x.min);
    auto z = InRange(raw, zoom_->x);
    if (!z) return MakeError(Errc::kInvalidArgument, "zoom " + Deg(raw) + " outside the camera's zoom range");
    zoom = Vector{*z, 0.0, zoom_->uri};
    if (zoom_speed_) zoom_speed = Vector{move.speed * zoom_speed_->x.max, 0.0, zoom_speed_->uri};
  }
  if (!pan_tilt && !zoom) return {};
  auto body = Call(ptz_url_, [&](const Token& t) {
    return onvif::AbsoluteMoveRequest(t, profile_, pan_tilt, zoom, pt_speed, zoom_speed);
  });
  if (!body) return std::unexpected(body.error());
  return onvif::ParseEmptyResponse(*body, onvif::kPtzNamespace, "AbsoluteMove");
}

Result<void> OnvifDriver::MoveRelative(const RelativeMove& move) {
  if (auto r = Ready(); !r) return r;
  if (!std::isfinite(move.pan_deg) || !std::isfinite(move.tilt_deg) || !std::isfinite(move.zoom))
    return MakeError(Errc::kInvalidArgument, "relative move not finite");
  if (!(move.speed > 0.0 && move.speed <= 1.0)) return MakeError(Errc::kInvalidArgument, "speed must be in (0, 1]");
  std::optional<Vector> pan_tilt, zoom, pt_speed, zoom_speed;
  if (move.pan_deg != 0.0 || move.tilt_deg != 0.0) {
    if (!translation_) return MakeError(Errc::kNotSupported, Name() + " publishes no pan/tilt translation space");
    // A translation is at the position space's scale, in the camera's sense.
    const double x = move.pan_deg / pan_.DegreesPerUnit() * (pan_.invert ? -1.0 : 1.0);
    const double y = move.tilt_deg / tilt_.DegreesPerUnit() * (tilt_.invert ? -1.0 : 1.0);
    auto tx = InRange(x, translation_->x), ty = InRange(y, *translation_->y);
    if (!tx || !ty) return MakeError(Errc::kInvalidArgument, "relative move beyond the camera's translation range");
    pan_tilt = Vector{*tx, *ty, translation_->uri};
    if (speed_) pt_speed = Vector{move.speed * speed_->x.max, move.speed * speed_->x.max, speed_->uri};
  }
  if (move.zoom != 0.0) {
    if (!caps_.has_zoom || !zoom_translation_)
      return MakeError(Errc::kNotSupported, Name() + " publishes no zoom translation space");
    auto z = InRange(move.zoom * (zoom_->x.max - zoom_->x.min), zoom_translation_->x);
    if (!z) return MakeError(Errc::kInvalidArgument, "zoom step beyond the camera's translation range");
    zoom = Vector{*z, 0.0, zoom_translation_->uri};
    if (zoom_speed_) zoom_speed = Vector{move.speed * zoom_speed_->x.max, 0.0, zoom_speed_->uri};
  }
  if (!pan_tilt && !zoom) return {};
  auto body = Call(ptz_url_, [&](const Token& t) {
    return onvif::RelativeMoveRequest(t, profile_, pan_tilt, zoom, pt_speed, zoom_speed);
  });
  if (!body) return std::unexpected(body.error());
  return onvif::ParseEmptyResponse(*body, onvif::kPtzNamespace, "RelativeMove");
}

Result<void> OnvifDriver::MoveContinuous(const ContinuousMove& move) {
  if (auto r = Ready(); !r) return r;
  for (double s : {move.pan_speed, move.tilt_speed, move.zoom_speed})
    if (!std::isfinite(s) || s < -1.0 || s > 1.0) return MakeError(Errc::kInvalidArgument, "speeds must be in [-1, 1]");
  if (move.pan_speed == 0.0 && move.tilt_speed == 0.0 && move.zoom_speed == 0.0) return Stop();
  if (!velocity_) return MakeError(Errc::kNotSupported, Name() + " publishes no pan/tilt velocity space");
  if (move.zoom_speed != 0.0 && !zoom_velocity_)
    return MakeError(Errc::kNotSupported, Name() + " publishes no zoom velocity space");
  const Vector pt{Scale(pan_.invert ? -move.pan_speed : move.pan_speed, velocity_->x),
                  Scale(tilt_.invert ? -move.tilt_speed : move.tilt_speed, *velocity_->y), velocity_->uri};
  const Vector z{zoom_velocity_ ? Scale(move.zoom_speed, zoom_velocity_->x) : 0.0, 0.0,
                 zoom_velocity_ ? zoom_velocity_->uri : std::string()};
  auto body = Call(ptz_url_, [&](const Token& t) { return onvif::ContinuousMoveRequest(t, profile_, pt, z); });
  if (!body) return std::unexpected(body.error());
  return onvif::ParseEmptyResponse(*body, onvif::kPtzNamespace, "ContinuousMove");
}

Result<void> OnvifDriver::Stop() {
  if (auto r = Ready(); !r) return r;
  auto body = Call(ptz_url_, [&](const Token& t) { return onvif::StopRequest(t, profile_); });
  if (!body) return std::unexpected(body.error());
  return onvif::ParseEmptyResponse(*body, onvif::kPtzNamespace, "Stop");
}

Result<void> OnvifDriver::Home() {
  AbsoluteMove home;
  home.pan_deg = 0.0;
  home.tilt_deg = 0.0;
  return MoveAbsolute(home);
}

Result<PtzPosition> OnvifDriver::Position() {
  if (auto r = Ready(); !r) return std::unexpected(r.error());
  auto body = Call(ptz_url_, [&](const Token& t) { return onvif::GetStatusRequest(t, profile_); });
  if (!body) return std::unexpected(body.error());
  auto status = onvif::ParseGetStatus(*body);
  if (!status) return std::unexpected(status.error());
  if (!status->pan_tilt) return MakeError(Errc::kGarbledReply, "ONVIF GetStatus: no pan/tilt position");
  const auto& pt = *status->pan_tilt;
  const AxisMap* pan_map = &pan_;
  const AxisMap* tilt_map = &tilt_;
  if (!pt.space.empty() && pt.space != pan_tilt_space_) {
    if (pt.space != onvif::kGenericPanTiltSpace || !generic_pan_)
      return MakeError(Errc::kGarbledReply, "ONVIF GetStatus: the position is in " + pt.space + ", not in " +
                                                pan_tilt_space_ + " which the driver maps");
    pan_map = &*generic_pan_;
    tilt_map = &*generic_tilt_;
  }
  PtzPosition p;
  p.pan_deg = pan_map->ToDegrees(pt.x);
  p.tilt_deg = tilt_map->ToDegrees(pt.y);
  if (caps_.has_zoom && status->zoom) {
    p.zoom_raw = status->zoom->x;
    p.zoom = std::clamp((p.zoom_raw - zoom_->x.min) / (zoom_->x.max - zoom_->x.min), 0.0, 1.0);
  }
  p.moving = status->pan_tilt_moving.value_or(false) || status->zoom_moving.value_or(false);
  last_move_status_known_ = status->pan_tilt_moving.has_value() || status->zoom_moving.has_value();
  return p;
}

Result<void> OnvifDriver::WaitIdle(int timeout_ms) {
  if (timeout_ms < 0) return MakeError(Errc::kInvalidArgument, "negative timeout");
  if (auto r = Ready(); !r) return r;
  const auto deadline = clock().After(timeout_ms);
  std::optional<PtzPosition> previous;
  int still = 0;
  for (;;) {
    auto p = Position();
    if (!p) return std::unexpected(p.error());
    if (last_move_status_known_) {
      if (!p->moving) return {};
    } else {
      // No MoveStatus: idle once three polls in a row report the same position.
      const bool same = previous && previous->pan_deg == p->pan_deg && previous->tilt_deg == p->tilt_deg &&
                        previous->zoom_raw == p->zoom_raw;
      still = same ? still + 1 : 0;
      if (still >= 2) return {};
      previous = *p;
    }
    if (clock().MsUntil(deadline) == 0) return MakeError(Errc::kTimeout, Name() + " still moving after " +
                                                                        std::to_string(timeout_ms) + " ms");
    clock().SleepForMs(std::min(options_.poll_ms, clock().MsUntil(deadline)));
  }
}

Result<std::string> OnvifDriver::StreamUri() {
  if (auto r = Ready(); !r) return std::unexpected(r.error());
  auto body = Call(media_url_, [&](const Token& t) { return onvif::GetStreamUriRequest(t, profile_); });
  if (!body) return std::unexpected(body.error());
  return onvif::ParseGetStreamUri(*body);
}

}  // namespace ptzcal::drivers
