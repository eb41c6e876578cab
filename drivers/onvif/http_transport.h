// HttpTransport: the one system interface of the onvif driver, an HTTP POST with a deadline, so
// that tests can put a fake behind the driver as they do behind the serial and CAN drivers.
// CurlHttpTransport is the real one, on libcurl, with HTTP digest authentication (RFC 7616) when
// asked for: the fallback of cameras that take no WS-Security UsernameToken.
//
// Errors: no answer within timeout_ms is kTimeout; a refused or unreachable connection (or an
// unresolvable name) is kDeviceGone; an answer larger than max_response_bytes is kGarbledReply.
// An HTTP error status is not an error here: a SOAP fault comes with 400 or 500, and the caller
// reads it.
#pragma once

#include <memory>
#include <string>

#include "drivers/common/driver_error.h"

namespace ptzcal::drivers::onvif {

struct HttpRequest {
  std::string url;
  std::string content_type;
  std::string body;
  int timeout_ms = 5000;  // the whole exchange, connection included
  bool digest_auth = false;  // answer an HTTP digest challenge with these credentials
  std::string username;
  std::string password;
};

struct HttpResponse {
  long status = 0;
  std::string body;
  bool digest_challenge = false;  // a WWW-Authenticate: Digest header came with the answer
};

class HttpTransport {
 public:
  virtual ~HttpTransport() = default;
  virtual Result<HttpResponse> Post(const HttpRequest& request) = 0;
};

class CurlHttpTransport final : public HttpTransport {
 public:
  static constexpr size_t kMaxResponseBytes = 1 << 20;
  CurlHttpTransport();
  ~CurlHttpTransport() override;
  CurlHttpTransport(const CurlHttpTransport&) = delete;
  CurlHttpTransport& operator=(const CurlHttpTransport&) = delete;
  Result<HttpResponse> Post(const HttpRequest& request) override;

 private:
  void* curl_ = nullptr;  // CURL*, reused so that connections are kept alive
};

}  // namespace ptzcal::drivers::onvif
