#include "tools/onvif_sim/onvif_sim_server.h"

#include <arpa/inet.h>
#include <microhttpd.h>
#include <netinet/in.h>
#include <openssl/evp.h>
#include <openssl/rand.h>
#include <openssl/sha.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <map>
#include <optional>
#include <pugixml.hpp>
#include <sstream>

namespace ptzcal::sim_ip {
namespace {

constexpr const char* kSoap12 = "http://www.w3.org/2003/05/soap-envelope";
constexpr const char* kDeviceNs = "http://www.onvif.org/ver10/device/wsdl";
constexpr const char* kMediaNs = "http://www.onvif.org/ver10/media/wsdl";
constexpr const char* kPtzNs = "http://www.onvif.org/ver20/ptz/wsdl";
constexpr const char* kSchemaNs = "http://www.onvif.org/ver10/schema";
constexpr const char* kErrorNs = "http://www.onvif.org/ver10/error";
constexpr const char* kWsse = "http://docs.oasis-open.org/wss/2004/01/oasis-200401-wss-wssecurity-secext-1.0.xsd";
constexpr const char* kWsu = "http://docs.oasis-open.org/wss/2004/01/oasis-200401-wss-wssecurity-utility-1.0.xsd";
constexpr const char* kDigestType =
    "http://docs.oasis-open.org/wss/2004/01/oasis-200401-wss-username-token-profile-1.0#PasswordDigest";
constexpr const char* kRealm = "ptzcal-onvif-sim";

constexpr const char* kPtGeneric = "http://www.onvif.org/ver10/tptz/PanTiltSpaces/PositionGenericSpace";
constexpr const char* kPtDegrees = "http://www.onvif.org/ver10/tptz/PanTiltSpaces/SphericalPositionSpaceDegrees";
constexpr const char* kPtTranslationGeneric = "http://www.onvif.org/ver10/tptz/PanTiltSpaces/TranslationGenericSpace";
constexpr const char* kPtTranslationDegrees =
    "http://www.onvif.org/ver10/tptz/PanTiltSpaces/SphericalTranslationSpaceDegrees";
constexpr const char* kPtVelocityGeneric = "http://www.onvif.org/ver10/tptz/PanTiltSpaces/VelocityGenericSpace";
constexpr const char* kPtSpeedGeneric = "http://www.onvif.org/ver10/tptz/PanTiltSpaces/GenericSpeedSpace";
constexpr const char* kZoomGeneric = "http://www.onvif.org/ver10/tptz/ZoomSpaces/PositionGenericSpace";
constexpr const char* kZoomTranslationGeneric = "http://www.onvif.org/ver10/tptz/ZoomSpaces/TranslationGenericSpace";
constexpr const char* kZoomVelocityGeneric = "http://www.onvif.org/ver10/tptz/ZoomSpaces/VelocityGenericSpace";
constexpr const char* kZoomSpeedGeneric = "http://www.onvif.org/ver10/tptz/ZoomSpaces/ZoomGenericSpeedSpace";

const std::map<std::string, std::pair<std::string, std::vector<std::string>>>& Services() {
  static const std::map<std::string, std::pair<std::string, std::vector<std::string>>> s = {
      {"/onvif/device_service",
       {kDeviceNs, {"GetCapabilities", "GetServices", "GetSystemDateAndTime", "GetDeviceInformation"}}},
      {"/onvif/media_service", {kMediaNs, {"GetProfiles", "GetStreamUri"}}},
      {"/onvif/ptz_service",
       {kPtzNs,
        {"GetConfigurationOptions", "AbsoluteMove", "RelativeMove", "ContinuousMove", "Stop", "GetStatus"}}},
  };
  return s;
}

// The namespace an element's (or attribute's) prefix is bound to, looked up the tree.
std::string NamespaceOf(pugi::xml_node node, std::string_view qname) {
  const size_t colon = qname.find(':');
  const std::string attr =
      colon == std::string_view::npos ? std::string("xmlns") : "xmlns:" + std::string(qname.substr(0, colon));
  for (pugi::xml_node n = node; n; n = n.parent())
    if (auto a = n.attribute(attr.c_str())) return a.value();
  return "";
}

std::string LocalName(std::string_view qname) {
  const size_t colon = qname.find(':');
  return std::string(colon == std::string_view::npos ? qname : qname.substr(colon + 1));
}

bool Is(pugi::xml_node n, const char* ns, const char* local) {
  return n.type() == pugi::node_element && LocalName(n.name()) == local && NamespaceOf(n, n.name()) == ns;
}

pugi::xml_node Child(pugi::xml_node parent, const char* ns, const char* local) {
  for (auto c : parent.children())
    if (Is(c, ns, local)) return c;
  return {};
}

std::optional<double> ParseNumber(const char* text) {
  if (!text || !*text) return std::nullopt;
  char* end = nullptr;
  const double v = std::strtod(text, &end);
  if (*end != '\0' || !std::isfinite(v)) return std::nullopt;
  return v;
}

std::string Base64(const unsigned char* data, size_t n) {
  std::string out(4 * ((n + 2) / 3) + 1, '\0');
  const int len = EVP_EncodeBlock(reinterpret_cast<unsigned char*>(out.data()), data, static_cast<int>(n));
  out.resize(static_cast<size_t>(len));
  return out;
}

std::optional<std::string> Unbase64(const std::string& text) {
  if (text.empty() || text.size() % 4 != 0) return std::nullopt;
  std::string out(text.size() / 4 * 3 + 1, '\0');
  const int len = EVP_DecodeBlock(reinterpret_cast<unsigned char*>(out.data()),
                                  reinterpret_cast<const unsigned char*>(text.data()), static_cast<int>(text.size()));
  if (len < 0) return std::nullopt;
  size_t n = static_cast<size_t>(len);
  for (size_t i = text.size(); i > 0 && text[i - 1] == '='; --i) --n;  // EVP_DecodeBlock keeps padding zeros
  out.resize(n);
  return out;
}

// xsd:dateTime in UTC ("2026-12-17T21:30:00Z", fractions allowed) as seconds since the epoch.
std::optional<time_t> ParseUtc(const std::string& s) {
  std::tm tm{};
  int consumed = 0;
  if (std::sscanf(s.c_str(), "%4d-%2d-%2dT%2d:%2d:%2d%n", &tm.tm_year, &tm.tm_mon, &tm.tm_mday, &tm.tm_hour,
                  &tm.tm_min, &tm.tm_sec, &consumed) != 6)
    return std::nullopt;
  std::string rest = s.substr(static_cast<size_t>(consumed));
  if (!rest.empty() && rest[0] == '.') {
    size_t i = 1;
    while (i < rest.size() && std::isdigit(static_cast<unsigned char>(rest[i]))) ++i;
    if (i == 1) return std::nullopt;
    rest = rest.substr(i);
  }
  if (rest != "Z") return std::nullopt;
  tm.tm_year -= 1900;
  tm.tm_mon -= 1;
  return timegm(&tm);
}

std::string UtcNow() {
  const time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

// The value of a parameter of a Content-Type header ("action" of application/soap+xml).
std::optional<std::string> ContentTypeParameter(const std::string& content_type, const std::string& name) {
  size_t pos = content_type.find(';');
  while (pos != std::string::npos) {
    size_t start = pos + 1;
    while (start < content_type.size() && content_type[start] == ' ') ++start;
    size_t next = content_type.find(';', start);
    std::string param = content_type.substr(start, next == std::string::npos ? std::string::npos : next - start);
    const size_t eq = param.find('=');
    if (eq != std::string::npos && param.substr(0, eq) == name) {
      std::string v = param.substr(eq + 1);
      if (v.size() >= 2 && v.front() == '"' && v.back() == '"') v = v.substr(1, v.size() - 2);
      return v;
    }
    pos = next;
  }
  return std::nullopt;
}

std::string Num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

// A response envelope with every namespace the answers use declared on the root.
struct Envelope {
  pugi::xml_document doc;
  pugi::xml_node body;
  Envelope() {
    auto env = doc.append_child("env:Envelope");
    env.append_attribute("xmlns:env") = kSoap12;
    env.append_attribute("xmlns:tds") = kDeviceNs;
    env.append_attribute("xmlns:trt") = kMediaNs;
    env.append_attribute("xmlns:tptz") = kPtzNs;
    env.append_attribute("xmlns:tt") = kSchemaNs;
    env.append_attribute("xmlns:ter") = kErrorNs;
    body = env.append_child("env:Body");
  }
  std::string Text() const {
    std::ostringstream os;
    doc.save(os, "", pugi::format_raw);
    return os.str();
  }
};

std::string FaultText(const std::string& code, const std::string& subcode, const std::string& reason) {
  Envelope e;
  auto fault = e.body.append_child("env:Fault");
  auto c = fault.append_child("env:Code");
  c.append_child("env:Value").text() = code.c_str();
  if (!subcode.empty()) c.append_child("env:Subcode").append_child("env:Value").text() = subcode.c_str();
  auto text = fault.append_child("env:Reason").append_child("env:Text");
  text.append_attribute("xml:lang") = "en";
  text.text() = reason.c_str();
  return e.Text();
}

void Range(pugi::xml_node parent, const char* name, double min, double max) {
  auto r = parent.append_child(name);
  r.append_child("tt:Min").text() = Num(min).c_str();
  r.append_child("tt:Max").text() = Num(max).c_str();
}

void Space2D(pugi::xml_node spaces, const char* name, const char* uri, double xmin, double xmax, double ymin,
             double ymax) {
  auto s = spaces.append_child(name);
  s.append_child("tt:URI").text() = uri;
  Range(s, "tt:XRange", xmin, xmax);
  Range(s, "tt:YRange", ymin, ymax);
}

void Space1D(pugi::xml_node spaces, const char* name, const char* uri, double xmin, double xmax) {
  auto s = spaces.append_child(name);
  s.append_child("tt:URI").text() = uri;
  Range(s, "tt:XRange", xmin, xmax);
}

// A client error found while executing an operation: a SOAP fault, and (for what a correct client
// never sends) a violation.
struct OpError {
  std::string subcode;
  std::string reason;
  bool violation = true;
};

}  // namespace

struct OnvifSimCallbacks {
  struct Upload {
    std::string body;
    bool too_large = false;
  };

  static MHD_Result Access(void* cls, MHD_Connection* c, const char* url, const char* method, const char*,
                           const char* upload_data, size_t* upload_data_size, void** con_cls) {
    auto* self = static_cast<OnvifSimServer*>(cls);
    auto* up = static_cast<Upload*>(*con_cls);
    if (!up) {
      *con_cls = new Upload;
      return MHD_YES;
    }
    if (*upload_data_size > 0) {
      if (up->body.size() + *upload_data_size > static_cast<size_t>(self->options_.max_request_bytes))
        up->too_large = true;
      else
        up->body.append(upload_data, *upload_data_size);
      *upload_data_size = 0;
      return MHD_YES;
    }
    OnvifSimRequest log;
    log.path = url;
    OnvifSimServer::Reply reply;
    if (up->too_large) {
      reply.status = 413;
      reply.body = FaultText("env:Sender", "", "request too large");
      log.problem = "request too large";
      log.violation = true;
    } else {
      reply = self->Answer(c, url, method, up->body, log);
    }
    log.http_status = reply.status;

    // Faults on request, applied to whatever the answer would have been.
    int stall_ms = 0;
    bool garble = false, truncate = false;
    OnvifSimFaults faults;
    {
      std::lock_guard lock(self->mutex_);
      if (log.violation) self->violations_.push_back(log.path + " " + log.action + ": " + log.problem);
      self->requests_.push_back(log);
      faults = self->faults_;
      if (self->faults_.stall_next > 0) {
        --self->faults_.stall_next;
        stall_ms = faults.stall_ms;
      }
      if (self->faults_.garble_next > 0) {
        --self->faults_.garble_next;
        garble = true;
        truncate = faults.truncate;
      }
      if (self->faults_.soap_fault_next > 0 && reply.status == 200) {
        --self->faults_.soap_fault_next;
        reply.status = faults.fault_code == "env:Sender" ? 400 : 500;
        reply.body = FaultText(faults.fault_code, faults.fault_subcode, faults.fault_reason);
      }
    }
    if (stall_ms > 0 && !self->Stall(stall_ms)) return MHD_NO;
    if (garble) {
      if (truncate) {
        reply.body = reply.body.substr(0, reply.body.size() / 2);
      } else {
        static const unsigned char junk[] = {0x13, 0x00, 0xA5, '<', '/', 'x', 0x7E, '>', 0x11, '&', 0xFF};
        reply.body.assign(reinterpret_cast<const char*>(junk), sizeof junk);
      }
    }
    MHD_Response* response =
        MHD_create_response_from_buffer(reply.body.size(), reply.body.data(), MHD_RESPMEM_MUST_COPY);
    MHD_add_response_header(response, MHD_HTTP_HEADER_CONTENT_TYPE, reply.content_type.c_str());
    MHD_Result r;
    if (reply.digest_challenge)
      r = MHD_queue_auth_fail_response2(c, kRealm, "ptzcal", response, MHD_NO, MHD_DIGEST_ALG_MD5);
    else
      r = MHD_queue_response(c, static_cast<unsigned>(reply.status), response);
    MHD_destroy_response(response);
    return r;
  }

  static void Completed(void*, MHD_Connection*, void** con_cls, MHD_RequestTerminationCode) {
    delete static_cast<Upload*>(*con_cls);
    *con_cls = nullptr;
  }
};

OnvifSimServer::OnvifSimServer(SimulatedHead& head, OnvifSimOptions options)
    : head_(head), options_(std::move(options)) {}

OnvifSimServer::~OnvifSimServer() { Stop(); }

drivers::Result<void> OnvifSimServer::Start() {
  if (daemon_) return {};
  digest_random_.resize(32);
  RAND_bytes(reinterpret_cast<unsigned char*>(digest_random_.data()), static_cast<int>(digest_random_.size()));
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(options_.port);
  if (inet_pton(AF_INET, options_.bind_address.c_str(), &addr.sin_addr) != 1)
    return drivers::MakeError(drivers::Errc::kInvalidArgument, "bad bind address '" + options_.bind_address + "'");
  stopping_ = false;
  daemon_ = MHD_start_daemon(
      MHD_USE_INTERNAL_POLLING_THREAD | MHD_USE_THREAD_PER_CONNECTION, options_.port, nullptr,
      nullptr, &OnvifSimCallbacks::Access, this, MHD_OPTION_SOCK_ADDR, reinterpret_cast<sockaddr*>(&addr),
      MHD_OPTION_NOTIFY_COMPLETED, &OnvifSimCallbacks::Completed, this, MHD_OPTION_DIGEST_AUTH_RANDOM,
      digest_random_.size(), digest_random_.data(), MHD_OPTION_NONCE_NC_SIZE, 1024u,
      // A client gone without closing its kept-alive connection frees its thread after a minute.
      MHD_OPTION_CONNECTION_TIMEOUT, 60u, MHD_OPTION_END);
  if (!daemon_)
    return drivers::MakeError(drivers::Errc::kIo, "cannot start the ONVIF simulator's HTTP server on " +
                                                      options_.bind_address + ":" + std::to_string(options_.port));
  const MHD_DaemonInfo* info = MHD_get_daemon_info(daemon_, MHD_DAEMON_INFO_BIND_PORT);
  port_ = info ? info->port : options_.port;
  return {};
}

void OnvifSimServer::Stop() {
  if (!daemon_) return;
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  stop_cv_.notify_all();
  MHD_stop_daemon(daemon_);
  daemon_ = nullptr;
}

bool OnvifSimServer::Stall(int ms) {
  std::unique_lock lock(mutex_);
  return !stop_cv_.wait_for(lock, std::chrono::milliseconds(ms), [this] { return stopping_; });
}

std::string OnvifSimServer::device_url() const {
  return "http://" + options_.bind_address + ":" + std::to_string(port_) + "/onvif/device_service";
}

void OnvifSimServer::SetFaults(const OnvifSimFaults& faults) {
  std::lock_guard lock(mutex_);
  faults_ = faults;
}

void OnvifSimServer::SetStreamUri(const std::string& uri) {
  std::lock_guard lock(mutex_);
  options_.stream_uri = uri;
}

void OnvifSimServer::SetPassword(const std::string& password) {
  std::lock_guard lock(mutex_);
  options_.password = password;
}

std::vector<OnvifSimRequest> OnvifSimServer::requests() const {
  std::lock_guard lock(mutex_);
  return requests_;
}

std::vector<std::string> OnvifSimServer::violations() const {
  std::lock_guard lock(mutex_);
  return violations_;
}

void OnvifSimServer::ClearLog() {
  std::lock_guard lock(mutex_);
  requests_.clear();
  violations_.clear();
}

double OnvifSimServer::PanFromGeneric(double x) const {
  const auto& r = options_.pan_range_deg;
  return r.min + ((options_.invert_pan ? -x : x) + 1.0) / 2.0 * (r.max - r.min);
}
double OnvifSimServer::TiltFromGeneric(double y) const {
  const auto& r = options_.tilt_range_deg;
  return r.min + ((options_.invert_tilt ? -y : y) + 1.0) / 2.0 * (r.max - r.min);
}
double OnvifSimServer::GenericFromPan(double pan_deg) const {
  const auto& r = options_.pan_range_deg;
  const double x = 2.0 * (pan_deg - r.min) / (r.max - r.min) - 1.0;
  return options_.invert_pan ? -x : x;
}
double OnvifSimServer::GenericFromTilt(double tilt_deg) const {
  const auto& r = options_.tilt_range_deg;
  const double y = 2.0 * (tilt_deg - r.min) / (r.max - r.min) - 1.0;
  return options_.invert_tilt ? -y : y;
}

OnvifSimServer::Reply OnvifSimServer::Answer(MHD_Connection* c, const std::string& path, const std::string& method,
                                            const std::string& body, OnvifSimRequest& log) {
  Reply reply;
  auto refuse = [&](int status, const std::string& code, const std::string& subcode, const std::string& why,
                    bool violation) {
    log.problem = why;
    log.violation = violation;
    reply.status = status;
    reply.body = FaultText(code, subcode, why);
    return reply;
  };
  if (method != "POST") return refuse(405, "env:Sender", "", "SOAP over HTTP uses POST, got " + method, true);
  const auto service = Services().find(path);
  if (service == Services().end()) return refuse(404, "env:Sender", "", "no service at " + path, true);

  // SOAP 1.2: application/soap+xml, and the action, when given, as a parameter of it.
  const char* ct = MHD_lookup_connection_value(c, MHD_HEADER_KIND, MHD_HTTP_HEADER_CONTENT_TYPE);
  const std::string content_type = ct ? ct : "";
  if (content_type.rfind("application/soap+xml", 0) != 0)
    return refuse(415, "env:Sender", "", "Content-Type '" + content_type + "' is not SOAP 1.2's application/soap+xml",
                  true);

  // An empty POST without credentials is how an HTTP client probes for a digest challenge (curl
  // does it before sending the body): the challenge, as a web server would give it.
  if (body.empty() && options_.auth != OnvifAuth::kWsSecurity && options_.auth != OnvifAuth::kNone) {
    reply.digest_challenge = true;
    return refuse(401, "env:Sender", "ter:NotAuthorized", "Sender not authorized", false);
  }
  pugi::xml_document doc;
  const auto parsed = doc.load_buffer(body.data(), body.size(), pugi::parse_default | pugi::parse_ws_pcdata_single);
  if (!parsed) return refuse(400, "env:Sender", "", std::string("malformed XML: ") + parsed.description(), true);
  const pugi::xml_node env = doc.document_element();
  if (!Is(env, kSoap12, "Envelope"))
    return refuse(400, "env:VersionMismatch", "",
                  "the root is not a SOAP 1.2 Envelope (" + NamespaceOf(env, env.name()) + ")", true);
  pugi::xml_node header, soap_body;
  for (auto child : env.children()) {
    if (child.type() != pugi::node_element) continue;
    if (Is(child, kSoap12, "Header") && !header && !soap_body) header = child;
    else if (Is(child, kSoap12, "Body") && !soap_body) soap_body = child;
    else return refuse(400, "env:Sender", "", std::string("unexpected element in the Envelope: ") + child.name(), true);
  }
  if (!soap_body) return refuse(400, "env:Sender", "", "the Envelope has no Body", true);
  pugi::xml_node op;
  for (auto child : soap_body.children()) {
    if (child.type() != pugi::node_element) continue;
    if (op) return refuse(400, "env:Sender", "", "the Body holds more than one operation", true);
    op = child;
  }
  if (!op) return refuse(400, "env:Sender", "", "the Body is empty", true);
  const std::string op_ns = NamespaceOf(op, op.name());
  log.action = LocalName(op.name());
  const auto& [service_ns, operations] = service->second;
  if (op_ns != service_ns || std::find(operations.begin(), operations.end(), log.action) == operations.end())
    return refuse(400, "env:Sender", "ter:ActionNotSupported",
                  "the " + path + " service has no operation {" + op_ns + "}" + log.action, true);
  if (auto action = ContentTypeParameter(content_type, "action"); action && *action != service_ns + "/" + log.action)
    return refuse(400, "env:Sender", "", "the action parameter '" + *action + "' does not name the body's " +
                                             service_ns + "/" + log.action, true);

  // Authentication. A malformed token is the client's bug; a wrong password is the user's.
  std::string password;
  {
    std::lock_guard lock(mutex_);
    password = options_.password;
  }
  bool token_present = false, token_valid = false, digest_valid = false;
  if (header) {
    if (auto security = Child(header, kWsse, "Security")) {
      token_present = true;
      auto token = Child(security, kWsse, "UsernameToken");
      auto user = Child(token, kWsse, "Username");
      auto pass = Child(token, kWsse, "Password");
      auto nonce = Child(token, kWsse, "Nonce");
      auto created = Child(token, kWsu, "Created");
      if (!token || !user || !pass || !nonce || !created)
        return refuse(400, "env:Sender", "wsse:InvalidSecurityToken",
                      "UsernameToken needs Username, Password, Nonce and wsu:Created", true);
      if (std::string(pass.attribute("Type").value()) != kDigestType)
        return refuse(400, "env:Sender", "wsse:UnsupportedSecurityToken",
                      std::string("Password Type must be PasswordDigest, got '") + pass.attribute("Type").value() + "'",
                      true);
      const auto nonce_raw = Unbase64(nonce.text().get());
      if (!nonce_raw || nonce_raw->size() < 8)
        return refuse(400, "env:Sender", "wsse:InvalidSecurityToken", "the Nonce is not Base64 of >= 8 bytes", true);
      const auto when = ParseUtc(created.text().get());
      if (!when)
        return refuse(400, "env:Sender", "wsse:InvalidSecurityToken",
                      std::string("wsu:Created '") + created.text().get() + "' is not a UTC xsd:dateTime", true);
      if (std::llabs(static_cast<long long>(*when - std::time(nullptr))) > 300)
        return refuse(400, "env:Sender", "wsse:MessageExpired", "wsu:Created is more than 5 minutes off", true);
      {
        std::lock_guard lock(mutex_);
        const std::string key = nonce.text().get();
        if (std::find(nonces_seen_.begin(), nonces_seen_.end(), key) != nonces_seen_.end())
          return refuse(400, "env:Sender", "wsse:InvalidSecurityToken", "a Nonce used twice (replay)", true);
        nonces_seen_.push_back(key);
      }
      // PasswordDigest = Base64(SHA-1(nonce + created + password)), recomputed here.
      std::string material = *nonce_raw + created.text().get() + password;
      unsigned char sha[SHA_DIGEST_LENGTH];
      SHA1(reinterpret_cast<const unsigned char*>(material.data()), material.size(), sha);
      token_valid = user.text().get() == options_.username && pass.text().get() == Base64(sha, sizeof sha);
    }
  }
  if (char* user = MHD_digest_auth_get_username(c)) {
    const bool same_user = options_.username == user;
    MHD_free(user);
    const int ok = MHD_digest_auth_check2(c, kRealm, options_.username.c_str(), password.c_str(), 300,
                                          MHD_DIGEST_ALG_MD5);
    digest_valid = same_user && ok == MHD_YES;
  }
  log.auth = token_valid ? "ws-security" : digest_valid ? "http-digest" : "none";
  const bool pre_auth = log.action == "GetSystemDateAndTime";  // ONVIF: callable before authentication
  bool authorised = pre_auth;
  switch (options_.auth) {
    case OnvifAuth::kWsSecurity: authorised = authorised || token_valid; break;
    case OnvifAuth::kHttpDigest: authorised = authorised || digest_valid; break;
    case OnvifAuth::kEither: authorised = authorised || token_valid || digest_valid; break;
    case OnvifAuth::kNone: authorised = true; break;
  }
  if (!authorised) {
    if (options_.auth != OnvifAuth::kWsSecurity) {
      reply.digest_challenge = true;
      reply.status = 401;
    }
    return refuse(options_.auth == OnvifAuth::kWsSecurity ? 400 : 401, "env:Sender", "ter:NotAuthorized",
                  token_present ? "Sender not authorized: the UsernameToken does not match"
                                : "Sender not authorized",
                  false);
  }

  // The operation.
  Envelope out;
  auto respond = [&](const std::string& name) {
    const char* prefix = service_ns == kDeviceNs ? "tds:" : service_ns == kMediaNs ? "trt:" : "tptz:";
    return out.body.append_child((prefix + name + "Response").c_str());
  };
  const std::string base = "http://" + options_.bind_address + ":" + std::to_string(port_);
  std::optional<OpError> error;
  const std::string& a = log.action;
  auto token_ok = [&]() {
    auto t = Child(op, op_ns.c_str(), a == "GetConfigurationOptions" ? "ConfigurationToken" : "ProfileToken");
    if (!t) {
      error = OpError{"ter:InvalidArgVal", "missing token", true};
      return false;
    }
    const std::string want = a == "GetConfigurationOptions" ? "ptz_config" : options_.ptz_profile_token;
    if (t.text().get() != want) {
      error = OpError{"ter:NoProfile", std::string("no such token '") + t.text().get() + "'", true};
      return false;
    }
    return true;
  };
  // A PanTilt/Zoom vector element: its numbers and space, checked against what we published.
  auto vector2 = [&](pugi::xml_node n, std::vector<std::string> spaces, double& x, double& y) {
    auto px = ParseNumber(n.attribute("x").value()), py = ParseNumber(n.attribute("y").value());
    if (!px || !py) {
      error = OpError{"ter:InvalidArgVal", "PanTilt needs numeric x and y", true};
      return false;
    }
    const std::string space = n.attribute("space").value();
    if (!space.empty() && std::find(spaces.begin(), spaces.end(), space) == spaces.end()) {
      error = OpError{"ter:InvalidArgVal", "space '" + space + "' is not published", true};
      return false;
    }
    x = *px;
    y = *py;
    return spaces.empty() || space.empty() || space == spaces.front();
  };
  auto vector1 = [&](pugi::xml_node n, const char* space_uri, double& x) {
    auto px = ParseNumber(n.attribute("x").value());
    if (!px) {
      error = OpError{"ter:InvalidArgVal", "Zoom needs a numeric x", true};
      return;
    }
    const std::string space = n.attribute("space").value();
    if (!space.empty() && space != space_uri) error = OpError{"ter:InvalidArgVal", "space '" + space + "' is not published", true};
    x = *px;
  };
  auto speeds = [&](pugi::xml_node speed, double& pt, double& z) {
    pt = 1.0;
    z = 1.0;
    if (!speed) return;
    if (auto n = Child(speed, kSchemaNs, "PanTilt")) {
      double x = 1.0, y = 1.0;
      vector2(n, {kPtSpeedGeneric}, x, y);
      if (!error && (x <= 0 || x > 1 || y <= 0 || y > 1))
        error = OpError{"ter:InvalidArgVal", "speed outside GenericSpeedSpace 0..1", true};
      pt = std::max(x, y);
    }
    if (auto n = Child(speed, kSchemaNs, "Zoom")) {
      vector1(n, kZoomSpeedGeneric, z);
      if (!error && (z <= 0 || z > 1)) error = OpError{"ter:InvalidArgVal", "zoom speed outside 0..1", true};
    }
  };
  const auto& pr = options_.pan_range_deg;
  const auto& tr = options_.tilt_range_deg;
  const double sp = options_.invert_pan ? -1.0 : 1.0, st = options_.invert_tilt ? -1.0 : 1.0;

  if (a == "GetSystemDateAndTime") {
    auto dt = respond(a).append_child("tds:SystemDateAndTime");
    dt.append_child("tt:DateTimeType").text() = "NTP";
    const time_t now = std::time(nullptr);
    std::tm tm{};
    gmtime_r(&now, &tm);
    auto utc = dt.append_child("tt:UTCDateTime");
    auto date = utc.append_child("tt:Date");
    date.append_child("tt:Year").text() = tm.tm_year + 1900;
    date.append_child("tt:Month").text() = tm.tm_mon + 1;
    date.append_child("tt:Day").text() = tm.tm_mday;
    auto time = utc.append_child("tt:Time");
    time.append_child("tt:Hour").text() = tm.tm_hour;
    time.append_child("tt:Minute").text() = tm.tm_min;
    time.append_child("tt:Second").text() = tm.tm_sec;
  } else if (a == "GetDeviceInformation") {
    auto r = respond(a);
    r.append_child("tds:Manufacturer").text() = "ptzcal";
    r.append_child("tds:Model").text() = "simulated IP dome";
    r.append_child("tds:FirmwareVersion").text() = "1.0";
    r.append_child("tds:SerialNumber").text() = "SIM-0001";
    r.append_child("tds:HardwareId").text() = "sim";
  } else if (a == "GetServices") {
    if (!options_.get_services) {
      error = OpError{"ter:ActionNotSupported", "GetServices is not supported by this device", false};
    } else {
      auto r = respond(a);
      for (const auto& [p, s] : Services()) {
        auto svc = r.append_child("tds:Service");
        svc.append_child("tds:Namespace").text() = s.first.c_str();
        svc.append_child("tds:XAddr").text() = (base + p).c_str();
        auto v = svc.append_child("tds:Version");
        v.append_child("tt:Major").text() = 2;
        v.append_child("tt:Minor").text() = 60;
      }
    }
  } else if (a == "GetCapabilities") {
    auto caps = respond(a).append_child("tds:Capabilities");
    caps.append_child("tt:Device").append_child("tt:XAddr").text() = (base + "/onvif/device_service").c_str();
    caps.append_child("tt:Media").append_child("tt:XAddr").text() = (base + "/onvif/media_service").c_str();
    caps.append_child("tt:PTZ").append_child("tt:XAddr").text() = (base + "/onvif/ptz_service").c_str();
  } else if (a == "GetProfiles") {
    auto r = respond(a);
    auto second = r.append_child("trt:Profiles");
    second.append_attribute("token") = "profile_sub";
    second.append_attribute("fixed") = "true";
    second.append_child("tt:Name").text() = "substream";
    auto p = r.append_child("trt:Profiles");
    p.append_attribute("token") = options_.ptz_profile_token.c_str();
    p.append_attribute("fixed") = "true";
    p.append_child("tt:Name").text() = "mainstream";
    auto ptz = p.append_child("tt:PTZConfiguration");
    ptz.append_attribute("token") = "ptz_config";
    ptz.append_child("tt:Name").text() = "PTZ";
    ptz.append_child("tt:NodeToken").text() = "ptz_node";
    ptz.append_child("tt:DefaultAbsolutePantTiltPositionSpace").text() = kPtGeneric;
    ptz.append_child("tt:DefaultAbsoluteZoomPositionSpace").text() = kZoomGeneric;
  } else if (a == "GetStreamUri") {
    if (token_ok()) {
      std::lock_guard lock(mutex_);
      auto uri = respond(a).append_child("trt:MediaUri");
      uri.append_child("tt:Uri").text() = options_.stream_uri.c_str();
      uri.append_child("tt:InvalidAfterConnect").text() = "false";
      uri.append_child("tt:InvalidAfterReboot").text() = "false";
      uri.append_child("tt:Timeout").text() = "PT0S";
    }
  } else if (a == "GetConfigurationOptions") {
    if (token_ok()) {
      auto o = respond(a).append_child("tptz:PTZConfigurationOptions");
      auto s = o.append_child("tt:Spaces");
      Space2D(s, "tt:AbsolutePanTiltPositionSpace", kPtGeneric, -1, 1, -1, 1);
      if (options_.publish_degrees)
        Space2D(s, "tt:AbsolutePanTiltPositionSpace", kPtDegrees, std::min(sp * pr.min, sp * pr.max),
                std::max(sp * pr.min, sp * pr.max), std::min(st * tr.min, st * tr.max), std::max(st * tr.min, st * tr.max));
      Space1D(s, "tt:AbsoluteZoomPositionSpace", kZoomGeneric, 0, 1);
      Space2D(s, "tt:RelativePanTiltTranslationSpace", kPtTranslationGeneric, -1, 1, -1, 1);
      if (options_.publish_degrees)
        Space2D(s, "tt:RelativePanTiltTranslationSpace", kPtTranslationDegrees, -(pr.max - pr.min), pr.max - pr.min,
                -(tr.max - tr.min), tr.max - tr.min);
      Space1D(s, "tt:RelativeZoomTranslationSpace", kZoomTranslationGeneric, -1, 1);
      Space2D(s, "tt:ContinuousPanTiltVelocitySpace", kPtVelocityGeneric, -1, 1, -1, 1);
      Space1D(s, "tt:ContinuousZoomVelocitySpace", kZoomVelocityGeneric, -1, 1);
      Space1D(s, "tt:PanTiltSpeedSpace", kPtSpeedGeneric, 0, 1);
      Space1D(s, "tt:ZoomSpeedSpace", kZoomSpeedGeneric, 0, 1);
      auto t = o.append_child("tt:PTZTimeout");
      t.append_child("tt:Min").text() = "PT1S";
      t.append_child("tt:Max").text() = "PT60S";
    }
  } else if (a == "AbsoluteMove" || a == "RelativeMove") {
    const bool absolute = a == "AbsoluteMove";
    if (token_ok()) {
      auto where = Child(op, kPtzNs, absolute ? "Position" : "Translation");
      if (!where) error = OpError{"ter:InvalidArgVal", absolute ? "no Position" : "no Translation", true};
      double pt_speed = 1, z_speed = 1;
      if (!error) speeds(Child(op, kPtzNs, "Speed"), pt_speed, z_speed);
      std::optional<double> pan, tilt, zoom;
      const SimulatedHeadState now = head_.State();
      if (!error) {
        if (auto n = Child(where, kSchemaNs, "PanTilt")) {
          double x = 0, y = 0;
          std::vector<std::string> published = {absolute ? kPtGeneric : kPtTranslationGeneric};
          if (options_.publish_degrees) published.push_back(absolute ? kPtDegrees : kPtTranslationDegrees);
          const bool generic = vector2(n, published, x, y);
          if (!error) {
            if (absolute && generic) {
              if (x < -1 || x > 1 || y < -1 || y > 1)
                error = OpError{"ter:InvalidPosition", "position outside PositionGenericSpace -1..1", true};
              pan = PanFromGeneric(x);
              tilt = TiltFromGeneric(y);
            } else if (absolute) {
              pan = sp * x;
              tilt = st * y;
              if (*pan < pr.min - 1e-9 || *pan > pr.max + 1e-9 || *tilt < tr.min - 1e-9 || *tilt > tr.max + 1e-9)
                error = OpError{"ter:InvalidPosition", "position outside SphericalPositionSpaceDegrees", true};
            } else if (generic) {
              if (x < -1 || x > 1 || y < -1 || y > 1)
                error = OpError{"ter:InvalidTranslation", "translation outside TranslationGenericSpace -1..1", true};
              pan = now.pan_deg + sp * x * (pr.max - pr.min) / 2.0;
              tilt = now.tilt_deg + st * y * (tr.max - tr.min) / 2.0;
            } else {
              pan = now.pan_deg + sp * x;
              tilt = now.tilt_deg + st * y;
            }
          }
        }
      }
      if (!error) {
        if (auto n = Child(where, kSchemaNs, "Zoom")) {
          double x = 0;
          vector1(n, absolute ? kZoomGeneric : kZoomTranslationGeneric, x);
          if (!error && absolute && (x < 0 || x > 1))
            error = OpError{"ter:InvalidPosition", "zoom outside PositionGenericSpace 0..1", true};
          if (!error && !absolute && (x < -1 || x > 1))
            error = OpError{"ter:InvalidTranslation", "zoom translation outside -1..1", true};
          zoom = absolute ? x : std::clamp(now.zoom + x, 0.0, 1.0);
        }
      }
      if (!error) {
        if (pan) log.pan_target_deg = *pan;
        if (tilt) log.tilt_target_deg = *tilt;
        head_.MoveTo(pan, tilt, zoom, pt_speed, z_speed);
        respond(a);
      }
    }
  } else if (a == "ContinuousMove") {
    if (token_ok()) {
      auto v = Child(op, kPtzNs, "Velocity");
      if (!v) error = OpError{"ter:InvalidArgVal", "no Velocity", true};
      double x = 0, y = 0, z = 0;
      if (!error)
        if (auto n = Child(v, kSchemaNs, "PanTilt")) vector2(n, {kPtVelocityGeneric}, x, y);
      if (!error)
        if (auto n = Child(v, kSchemaNs, "Zoom")) vector1(n, kZoomVelocityGeneric, z);
      if (!error && (std::fabs(x) > 1 || std::fabs(y) > 1 || std::fabs(z) > 1))
        error = OpError{"ter:InvalidVelocity", "velocity outside VelocityGenericSpace -1..1", true};
      if (!error) {
        head_.SetVelocity(sp * x, st * y, z);
        respond(a);
      }
    }
  } else if (a == "Stop") {
    if (token_ok()) {
      auto flag = [&](const char* name) {
        auto n = Child(op, kPtzNs, name);
        return !n || std::string(n.text().get()) == "true";
      };
      head_.Stop(flag("PanTilt"), flag("Zoom"));
      respond(a);
    }
  } else if (a == "GetStatus") {
    if (token_ok()) {
      const SimulatedHeadState now = head_.State();
      auto status = respond(a).append_child("tptz:PTZStatus");
      auto pos = status.append_child("tt:Position");
      auto pt = pos.append_child("tt:PanTilt");
      pt.append_attribute("x") = Num(GenericFromPan(now.pan_deg)).c_str();
      pt.append_attribute("y") = Num(GenericFromTilt(now.tilt_deg)).c_str();
      pt.append_attribute("space") = kPtGeneric;
      auto zoom = pos.append_child("tt:Zoom");
      zoom.append_attribute("x") = Num(now.zoom).c_str();
      zoom.append_attribute("space") = kZoomGeneric;
      auto move = status.append_child("tt:MoveStatus");
      move.append_child("tt:PanTilt").text() = now.pan_tilt_moving ? "MOVING" : "IDLE";
      move.append_child("tt:Zoom").text() = now.zoom_moving ? "MOVING" : "IDLE";
      status.append_child("tt:UtcTime").text() = UtcNow().c_str();
    }
  }
  if (error) return refuse(400, "env:Sender", error->subcode, error->reason, error->violation);
  reply.body = out.Text();
  return reply;
}

}  // namespace ptzcal::sim_ip
