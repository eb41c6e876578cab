#include "drivers/onvif/onvif_soap.h"

#include <openssl/evp.h>
#include <openssl/rand.h>
#include <openssl/sha.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <pugixml.hpp>
#include <sstream>

namespace ptzcal::drivers::onvif {
namespace {

constexpr const char* kSchema = "http://www.onvif.org/ver10/schema";
constexpr const char* kWsse = "http://docs.oasis-open.org/wss/2004/01/oasis-200401-wss-wssecurity-secext-1.0.xsd";
constexpr const char* kWsu = "http://docs.oasis-open.org/wss/2004/01/oasis-200401-wss-wssecurity-utility-1.0.xsd";
constexpr const char* kPasswordDigestType =
    "http://docs.oasis-open.org/wss/2004/01/oasis-200401-wss-username-token-profile-1.0#PasswordDigest";
constexpr const char* kBase64Type =
    "http://docs.oasis-open.org/wss/2004/01/oasis-200401-wss-soap-message-security-1.0#Base64Binary";

std::string Base64(const unsigned char* data, size_t n) {
  std::string out(4 * ((n + 2) / 3) + 1, '\0');
  const int len = EVP_EncodeBlock(reinterpret_cast<unsigned char*>(out.data()), data, static_cast<int>(n));
  out.resize(static_cast<size_t>(len));
  return out;
}

std::string Number(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

// ---- building ----

// A request under construction: envelope, header with the token, body with the operation.
struct Builder {
  pugi::xml_document doc;
  pugi::xml_node op;
  SoapRequest request;

  Builder(std::string_view ns, const char* prefix, const char* operation, const std::optional<UsernameToken>& token) {
    request.service_namespace = std::string(ns);
    request.operation = operation;
    auto decl = doc.append_child(pugi::node_declaration);
    decl.append_attribute("version") = "1.0";
    decl.append_attribute("encoding") = "UTF-8";
    auto env = doc.append_child("s:Envelope");
    env.append_attribute("xmlns:s") = std::string(kSoap12Namespace).c_str();
    env.append_attribute((std::string("xmlns:") + prefix).c_str()) = std::string(ns).c_str();
    env.append_attribute("xmlns:tt") = kSchema;
    if (token) {
      auto security = env.append_child("s:Header").append_child("wsse:Security");
      security.append_attribute("xmlns:wsse") = kWsse;
      security.append_attribute("xmlns:wsu") = kWsu;
      security.append_attribute("s:mustUnderstand") = "1";
      auto t = security.append_child("wsse:UsernameToken");
      t.append_child("wsse:Username").text() = token->username.c_str();
      auto p = t.append_child("wsse:Password");
      p.append_attribute("Type") = kPasswordDigestType;
      p.text() = token->password_digest.c_str();
      auto n = t.append_child("wsse:Nonce");
      n.append_attribute("EncodingType") = kBase64Type;
      n.text() = token->nonce_base64.c_str();
      t.append_child("wsu:Created").text() = token->created.c_str();
    }
    op = env.append_child("s:Body").append_child((std::string(prefix) + ":" + operation).c_str());
  }
  pugi::xml_node Add(pugi::xml_node parent, const char* name, const std::string& text) {
    auto n = parent.append_child(name);
    n.text() = text.c_str();
    return n;
  }
  SoapRequest Done() {
    std::ostringstream os;
    doc.save(os, "", pugi::format_raw, pugi::encoding_utf8);
    request.envelope = os.str();
    return request;
  }
};

void AddVector(pugi::xml_node parent, const char* name, const Vector& v, bool two_d) {
  auto n = parent.append_child(name);
  n.append_attribute("x") = Number(v.x).c_str();
  if (two_d) n.append_attribute("y") = Number(v.y).c_str();
  if (!v.space.empty()) n.append_attribute("space") = v.space.c_str();
}

SoapRequest Move(const char* operation, const char* where, const std::optional<UsernameToken>& token,
                 const std::string& profile, const std::optional<Vector>& pan_tilt, const std::optional<Vector>& zoom,
                 const std::optional<Vector>& pan_tilt_speed, const std::optional<Vector>& zoom_speed) {
  Builder b(kPtzNamespace, "tptz", operation, token);
  b.Add(b.op, "tptz:ProfileToken", profile);
  auto w = b.op.append_child(where);
  if (pan_tilt) AddVector(w, "tt:PanTilt", *pan_tilt, true);
  if (zoom) AddVector(w, "tt:Zoom", *zoom, false);
  if (pan_tilt_speed || zoom_speed) {
    auto s = b.op.append_child("tptz:Speed");
    if (pan_tilt_speed) AddVector(s, "tt:PanTilt", *pan_tilt_speed, true);
    if (zoom_speed) AddVector(s, "tt:Zoom", *zoom_speed, false);
  }
  return b.Done();
}

// ---- parsing ----

std::string NamespaceOf(pugi::xml_node node) {
  const std::string_view qname = node.name();
  const size_t colon = qname.find(':');
  const std::string attr =
      colon == std::string_view::npos ? std::string("xmlns") : "xmlns:" + std::string(qname.substr(0, colon));
  for (pugi::xml_node n = node; n; n = n.parent())
    if (auto a = n.attribute(attr.c_str())) return a.value();
  return "";
}

std::string_view LocalName(pugi::xml_node node) {
  const std::string_view qname = node.name();
  const size_t colon = qname.find(':');
  return colon == std::string_view::npos ? qname : qname.substr(colon + 1);
}

bool Is(pugi::xml_node n, std::string_view ns, std::string_view local) {
  return n.type() == pugi::node_element && LocalName(n) == local && NamespaceOf(n) == ns;
}

// The first child element with this local name in the ONVIF schema namespace or `ns`.
pugi::xml_node Child(pugi::xml_node parent, std::string_view local, std::string_view ns = kSchema) {
  for (auto c : parent.children())
    if (Is(c, ns, local)) return c;
  return {};
}

std::unexpected<Error> Garbled(std::string_view operation, const std::string& why) {
  return MakeError(Errc::kGarbledReply, "ONVIF " + std::string(operation) + ": " + why);
}

// The answer's body element, checked: a SOAP 1.2 envelope with one element in its body.
struct Parsed {
  pugi::xml_document doc;
  pugi::xml_node element;
};

Result<void> ParseBody(std::string_view body, Parsed& out, std::string_view operation) {
  const auto r = out.doc.load_buffer(body.data(), body.size(), pugi::parse_default, pugi::encoding_utf8);
  if (!r) return Garbled(operation, std::string("not XML (") + r.description() + " at byte " + std::to_string(r.offset) + ")");
  auto env = out.doc.document_element();
  if (!Is(env, kSoap12Namespace, "Envelope")) return Garbled(operation, "not a SOAP 1.2 envelope");
  auto b = Child(env, "Body", kSoap12Namespace);
  if (!b) return Garbled(operation, "the envelope has no Body");
  for (auto c : b.children())
    if (c.type() == pugi::node_element) {
      out.element = c;
      return {};
    }
  return Garbled(operation, "the Body is empty");
}

std::optional<SoapFault> FaultFrom(pugi::xml_node element) {
  if (!Is(element, kSoap12Namespace, "Fault")) return std::nullopt;
  SoapFault f;
  auto code = Child(element, "Code", kSoap12Namespace);
  f.code = Child(code, "Value", kSoap12Namespace).text().get();
  // The innermost subcode is the most specific (ter:InvalidArgVal / ter:NoProfile).
  for (auto sub = Child(code, "Subcode", kSoap12Namespace); sub; sub = Child(sub, "Subcode", kSoap12Namespace))
    f.subcode = Child(sub, "Value", kSoap12Namespace).text().get();
  auto reason = Child(element, "Reason", kSoap12Namespace);
  f.reason = Child(reason, "Text", kSoap12Namespace).text().get();
  if (f.code.empty()) f.code = "(no code)";
  return f;
}

// The response element of `operation`, or the fault, or what was garbled.
Result<void> Expect(std::string_view body, Parsed& p, std::string_view ns, std::string_view operation) {
  if (auto r = ParseBody(body, p, operation); !r) return r;
  if (auto f = FaultFrom(p.element)) return std::unexpected(FaultError(*f, operation));
  const std::string want = std::string(operation) + "Response";
  if (!Is(p.element, ns, want))
    return Garbled(operation, "expected {" + std::string(ns) + "}" + want + ", got " + p.element.name());
  return {};
}

std::optional<double> NumberOf(const char* text) {
  if (!text) return std::nullopt;
  while (*text == ' ' || *text == '\t' || *text == '\n' || *text == '\r') ++text;
  if (!*text) return std::nullopt;
  char* end = nullptr;
  const double v = std::strtod(text, &end);
  while (*end == ' ' || *end == '\t' || *end == '\n' || *end == '\r') ++end;
  if (*end != '\0' || !std::isfinite(v)) return std::nullopt;
  return v;
}

Result<Range> RangeOf(pugi::xml_node n, std::string_view operation, const std::string& what) {
  auto min = NumberOf(Child(n, "Min").text().get()), max = NumberOf(Child(n, "Max").text().get());
  if (!min || !max) return Garbled(operation, what + " has no numeric Min and Max");
  if (*min > *max) return Garbled(operation, what + " has Min > Max");
  return Range{*min, *max};
}

Result<std::vector<Space>> SpacesOf(pugi::xml_node spaces, const char* name, bool two_d, std::string_view operation) {
  std::vector<Space> out;
  for (auto c : spaces.children()) {
    if (!Is(c, kSchema, name)) continue;
    Space s;
    s.uri = Child(c, "URI").text().get();
    if (s.uri.empty()) return Garbled(operation, std::string(name) + " without URI");
    auto x = RangeOf(Child(c, "XRange"), operation, s.uri + " XRange");
    if (!x) return std::unexpected(x.error());
    s.x = *x;
    if (two_d) {
      auto y = RangeOf(Child(c, "YRange"), operation, s.uri + " YRange");
      if (!y) return std::unexpected(y.error());
      s.y = *y;
    }
    out.push_back(std::move(s));
  }
  return out;
}

Result<Vector> VectorOf(pugi::xml_node n, bool two_d, std::string_view operation) {
  Vector v;
  auto x = NumberOf(n.attribute("x").value());
  if (!x) return Garbled(operation, std::string(n.name()) + " has no numeric x");
  v.x = *x;
  if (two_d) {
    auto y = NumberOf(n.attribute("y").value());
    if (!y) return Garbled(operation, std::string(n.name()) + " has no numeric y");
    v.y = *y;
  }
  v.space = n.attribute("space").value();
  return v;
}

Result<std::optional<bool>> MoveStatusOf(pugi::xml_node n, std::string_view operation) {
  if (!n) return std::optional<bool>();
  const std::string s = n.text().get();
  if (s == "IDLE") return std::optional<bool>(false);
  if (s == "MOVING") return std::optional<bool>(true);
  if (s == "UNKNOWN") return std::optional<bool>();
  return Garbled(operation, "MoveStatus '" + s + "' is none of IDLE, MOVING, UNKNOWN");
}

}  // namespace

std::string PasswordDigest(std::string_view nonce, std::string_view created, std::string_view password) {
  std::string material;
  material.reserve(nonce.size() + created.size() + password.size());
  material.append(nonce).append(created).append(password);
  unsigned char sha[SHA_DIGEST_LENGTH];
  SHA1(reinterpret_cast<const unsigned char*>(material.data()), material.size(), sha);
  return Base64(sha, sizeof sha);
}

std::string FormatUtc(std::time_t t) {
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

Result<UsernameToken> MakeUsernameToken(const std::string& username, const std::string& password, std::time_t now) {
  unsigned char nonce[16];
  if (RAND_bytes(nonce, sizeof nonce) != 1) return MakeError(Errc::kIo, "no random bytes for the WS-Security nonce");
  UsernameToken t;
  t.username = username;
  t.nonce_base64 = Base64(nonce, sizeof nonce);
  t.created = FormatUtc(now);
  t.password_digest =
      PasswordDigest(std::string_view(reinterpret_cast<const char*>(nonce), sizeof nonce), t.created, password);
  return t;
}

SoapRequest GetSystemDateAndTimeRequest() {
  return Builder(kDeviceNamespace, "tds", "GetSystemDateAndTime", std::nullopt).Done();
}

SoapRequest GetServicesRequest(const std::optional<UsernameToken>& token) {
  Builder b(kDeviceNamespace, "tds", "GetServices", token);
  b.Add(b.op, "tds:IncludeCapability", "false");
  return b.Done();
}

SoapRequest GetCapabilitiesRequest(const std::optional<UsernameToken>& token) {
  Builder b(kDeviceNamespace, "tds", "GetCapabilities", token);
  b.Add(b.op, "tds:Category", "All");
  return b.Done();
}

SoapRequest GetProfilesRequest(const std::optional<UsernameToken>& token) {
  return Builder(kMediaNamespace, "trt", "GetProfiles", token).Done();
}

SoapRequest GetStreamUriRequest(const std::optional<UsernameToken>& token, const std::string& profile) {
  Builder b(kMediaNamespace, "trt", "GetStreamUri", token);
  auto setup = b.op.append_child("trt:StreamSetup");
  b.Add(setup, "tt:Stream", "RTP-Unicast");
  b.Add(setup.append_child("tt:Transport"), "tt:Protocol", "RTSP");
  b.Add(b.op, "trt:ProfileToken", profile);
  return b.Done();
}

SoapRequest GetConfigurationOptionsRequest(const std::optional<UsernameToken>& token, const std::string& config) {
  Builder b(kPtzNamespace, "tptz", "GetConfigurationOptions", token);
  b.Add(b.op, "tptz:ConfigurationToken", config);
  return b.Done();
}

SoapRequest AbsoluteMoveRequest(const std::optional<UsernameToken>& token, const std::string& profile,
                                const std::optional<Vector>& pan_tilt, const std::optional<Vector>& zoom,
                                const std::optional<Vector>& pan_tilt_speed, const std::optional<Vector>& zoom_speed) {
  return Move("AbsoluteMove", "tptz:Position", token, profile, pan_tilt, zoom, pan_tilt_speed, zoom_speed);
}

SoapRequest RelativeMoveRequest(const std::optional<UsernameToken>& token, const std::string& profile,
                                const std::optional<Vector>& pan_tilt, const std::optional<Vector>& zoom,
                                const std::optional<Vector>& pan_tilt_speed, const std::optional<Vector>& zoom_speed) {
  return Move("RelativeMove", "tptz:Translation", token, profile, pan_tilt, zoom, pan_tilt_speed, zoom_speed);
}

SoapRequest ContinuousMoveRequest(const std::optional<UsernameToken>& token, const std::string& profile,
                                  const Vector& pan_tilt, const Vector& zoom) {
  Builder b(kPtzNamespace, "tptz", "ContinuousMove", token);
  b.Add(b.op, "tptz:ProfileToken", profile);
  auto v = b.op.append_child("tptz:Velocity");
  AddVector(v, "tt:PanTilt", pan_tilt, true);
  AddVector(v, "tt:Zoom", zoom, false);
  return b.Done();
}

SoapRequest StopRequest(const std::optional<UsernameToken>& token, const std::string& profile) {
  Builder b(kPtzNamespace, "tptz", "Stop", token);
  b.Add(b.op, "tptz:ProfileToken", profile);
  b.Add(b.op, "tptz:PanTilt", "true");
  b.Add(b.op, "tptz:Zoom", "true");
  return b.Done();
}

SoapRequest GetStatusRequest(const std::optional<UsernameToken>& token, const std::string& profile) {
  Builder b(kPtzNamespace, "tptz", "GetStatus", token);
  b.Add(b.op, "tptz:ProfileToken", profile);
  return b.Done();
}

bool SoapFault::NotAuthorized() const {
  const auto local = [](const std::string& q) { return q.substr(q.find(':') == std::string::npos ? 0 : q.find(':') + 1); };
  return local(subcode) == "NotAuthorized" || local(subcode) == "FailedAuthentication" ||
         local(subcode) == "InvalidSecurity";
}

std::optional<SoapFault> FaultOf(std::string_view body) {
  Parsed p;
  if (!ParseBody(body, p, "fault")) return std::nullopt;
  return FaultFrom(p.element);
}

Error FaultError(const SoapFault& fault, std::string_view operation) {
  std::string m = "ONVIF " + std::string(operation) + ": SOAP fault " + fault.code;
  if (!fault.subcode.empty()) m += "/" + fault.subcode;
  m += ": " + (fault.reason.empty() ? std::string("(no reason given)") : fault.reason);
  if (fault.NotAuthorized()) m = "authentication failed (check username and password): " + m;
  return Error{Errc::kDeviceError, 0, m};
}

Result<ServiceAddresses> ParseGetServices(std::string_view body) {
  Parsed p;
  if (auto r = Expect(body, p, kDeviceNamespace, "GetServices"); !r) return std::unexpected(r.error());
  ServiceAddresses a;
  for (auto s : p.element.children()) {
    if (!Is(s, kDeviceNamespace, "Service")) continue;
    const std::string ns = Child(s, "Namespace", kDeviceNamespace).text().get();
    const std::string xaddr = Child(s, "XAddr", kDeviceNamespace).text().get();
    if (ns == kMediaNamespace) a.media = xaddr;
    if (ns == kPtzNamespace) a.ptz = xaddr;
  }
  return a;
}

Result<ServiceAddresses> ParseGetCapabilities(std::string_view body) {
  Parsed p;
  if (auto r = Expect(body, p, kDeviceNamespace, "GetCapabilities"); !r) return std::unexpected(r.error());
  auto caps = Child(p.element, "Capabilities", kDeviceNamespace);
  if (!caps) return Garbled("GetCapabilities", "no Capabilities");
  ServiceAddresses a;
  a.media = Child(Child(caps, "Media"), "XAddr").text().get();
  a.ptz = Child(Child(caps, "PTZ"), "XAddr").text().get();
  return a;
}

Result<std::time_t> ParseGetSystemDateAndTime(std::string_view body) {
  Parsed p;
  if (auto r = Expect(body, p, kDeviceNamespace, "GetSystemDateAndTime"); !r) return std::unexpected(r.error());
  auto utc = Child(Child(p.element, "SystemDateAndTime", kDeviceNamespace), "UTCDateTime");
  auto date = Child(utc, "Date"), time = Child(utc, "Time");
  auto get = [](pugi::xml_node n, const char* name) { return NumberOf(Child(n, name).text().get()); };
  auto y = get(date, "Year"), mo = get(date, "Month"), d = get(date, "Day");
  auto h = get(time, "Hour"), mi = get(time, "Minute"), s = get(time, "Second");
  if (!y || !mo || !d || !h || !mi || !s) return Garbled("GetSystemDateAndTime", "no complete UTCDateTime");
  if (*y < 1970 || *y > 9999 || *mo < 1 || *mo > 12 || *d < 1 || *d > 31 || *h < 0 || *h > 23 || *mi < 0 ||
      *mi > 59 || *s < 0 || *s > 61)
    return Garbled("GetSystemDateAndTime", "UTCDateTime out of range");
  std::tm tm{};
  tm.tm_year = static_cast<int>(*y) - 1900;
  tm.tm_mon = static_cast<int>(*mo) - 1;
  tm.tm_mday = static_cast<int>(*d);
  tm.tm_hour = static_cast<int>(*h);
  tm.tm_min = static_cast<int>(*mi);
  tm.tm_sec = static_cast<int>(*s);
  return timegm(&tm);
}

Result<std::vector<Profile>> ParseGetProfiles(std::string_view body) {
  Parsed p;
  if (auto r = Expect(body, p, kMediaNamespace, "GetProfiles"); !r) return std::unexpected(r.error());
  std::vector<Profile> out;
  for (auto c : p.element.children()) {
    if (!Is(c, kMediaNamespace, "Profiles")) continue;
    Profile prof;
    prof.token = c.attribute("token").value();
    if (prof.token.empty()) return Garbled("GetProfiles", "a profile without token");
    prof.name = Child(c, "Name").text().get();
    if (auto ptz = Child(c, "PTZConfiguration")) {
      prof.ptz_configuration = ptz.attribute("token").value();
      if (prof.ptz_configuration.empty()) return Garbled("GetProfiles", "a PTZConfiguration without token");
    }
    out.push_back(std::move(prof));
  }
  return out;
}

Result<std::string> ParseGetStreamUri(std::string_view body) {
  Parsed p;
  if (auto r = Expect(body, p, kMediaNamespace, "GetStreamUri"); !r) return std::unexpected(r.error());
  const std::string uri = Child(Child(p.element, "MediaUri", kMediaNamespace), "Uri").text().get();
  if (uri.empty()) return Garbled("GetStreamUri", "no MediaUri/Uri");
  return uri;
}

Result<PtzSpaces> ParseGetConfigurationOptions(std::string_view body) {
  Parsed p;
  constexpr std::string_view op = "GetConfigurationOptions";
  if (auto r = Expect(body, p, kPtzNamespace, op); !r) return std::unexpected(r.error());
  auto spaces = Child(Child(p.element, "PTZConfigurationOptions", kPtzNamespace), "Spaces");
  if (!spaces) return Garbled(op, "no PTZConfigurationOptions/Spaces");
  PtzSpaces s;
  struct Entry {
    std::vector<Space>* list;
    const char* name;
    bool two_d;
  };
  for (const Entry& e : {Entry{&s.absolute_pan_tilt, "AbsolutePanTiltPositionSpace", true},
                         Entry{&s.absolute_zoom, "AbsoluteZoomPositionSpace", false},
                         Entry{&s.relative_pan_tilt, "RelativePanTiltTranslationSpace", true},
                         Entry{&s.relative_zoom, "RelativeZoomTranslationSpace", false},
                         Entry{&s.continuous_pan_tilt, "ContinuousPanTiltVelocitySpace", true},
                         Entry{&s.continuous_zoom, "ContinuousZoomVelocitySpace", false},
                         Entry{&s.pan_tilt_speed, "PanTiltSpeedSpace", false},
                         Entry{&s.zoom_speed, "ZoomSpeedSpace", false}}) {
    auto list = SpacesOf(spaces, e.name, e.two_d, op);
    if (!list) return std::unexpected(list.error());
    *e.list = std::move(*list);
  }
  return s;
}

Result<PtzStatus> ParseGetStatus(std::string_view body) {
  Parsed p;
  constexpr std::string_view op = "GetStatus";
  if (auto r = Expect(body, p, kPtzNamespace, op); !r) return std::unexpected(r.error());
  auto status = Child(p.element, "PTZStatus", kPtzNamespace);
  if (!status) return Garbled(op, "no PTZStatus");
  PtzStatus s;
  auto position = Child(status, "Position");
  if (auto pt = Child(position, "PanTilt")) {
    auto v = VectorOf(pt, true, op);
    if (!v) return std::unexpected(v.error());
    s.pan_tilt = *v;
  }
  if (auto z = Child(position, "Zoom")) {
    auto v = VectorOf(z, false, op);
    if (!v) return std::unexpected(v.error());
    s.zoom = *v;
  }
  auto move = Child(status, "MoveStatus");
  auto pt_moving = MoveStatusOf(Child(move, "PanTilt"), op);
  if (!pt_moving) return std::unexpected(pt_moving.error());
  auto zoom_moving = MoveStatusOf(Child(move, "Zoom"), op);
  if (!zoom_moving) return std::unexpected(zoom_moving.error());
  s.pan_tilt_moving = *pt_moving;
  s.zoom_moving = *zoom_moving;
  return s;
}

Result<void> ParseEmptyResponse(std::string_view body, std::string_view service_namespace, std::string_view operation) {
  Parsed p;
  return Expect(body, p, service_namespace, operation);
}

}  // namespace ptzcal::drivers::onvif
