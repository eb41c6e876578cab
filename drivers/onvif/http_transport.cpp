#include "drivers/onvif/http_transport.h"

#include <curl/curl.h>

#include <cctype>
#include <mutex>

namespace ptzcal::drivers::onvif {
namespace {

struct Sink {
  std::string body;
  bool overflow = false;
  bool digest_challenge = false;
};

size_t OnBody(char* data, size_t size, size_t count, void* user) {
  auto* sink = static_cast<Sink*>(user);
  const size_t n = size * count;
  if (sink->body.size() + n > CurlHttpTransport::kMaxResponseBytes) {
    sink->overflow = true;
    return 0;  // aborts the transfer
  }
  sink->body.append(data, n);
  return n;
}

size_t OnHeader(char* data, size_t size, size_t count, void* user) {
  auto* sink = static_cast<Sink*>(user);
  const size_t n = size * count;
  std::string line(data, n);
  for (auto& ch : line) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  if (line.rfind("www-authenticate:", 0) == 0 && line.find("digest") != std::string::npos) sink->digest_challenge = true;
  if (line.rfind("http/", 0) == 0) sink->digest_challenge = false;  // a new response (after a 401, or 100)
  return n;
}

}  // namespace

CurlHttpTransport::CurlHttpTransport() {
  static std::once_flag once;
  std::call_once(once, [] { curl_global_init(CURL_GLOBAL_DEFAULT); });
  curl_ = curl_easy_init();
}

CurlHttpTransport::~CurlHttpTransport() {
  if (curl_) curl_easy_cleanup(static_cast<CURL*>(curl_));
}

Result<HttpResponse> CurlHttpTransport::Post(const HttpRequest& request) {
  CURL* curl = static_cast<CURL*>(curl_);
  if (!curl) return MakeError(Errc::kIo, "libcurl could not be initialised");
  curl_easy_reset(curl);
  Sink sink;
  curl_slist* headers = nullptr;
  headers = curl_slist_append(headers, ("Content-Type: " + request.content_type).c_str());
  headers = curl_slist_append(headers, "Expect:");  // no 100-continue round trip
  char error[CURL_ERROR_SIZE] = "";
  curl_easy_setopt(curl, CURLOPT_URL, request.url.c_str());
  curl_easy_setopt(curl, CURLOPT_POST, 1L);
  curl_easy_setopt(curl, CURLOPT_POSTFIELDS, request.body.data());
  curl_easy_setopt(curl, CURLOPT_POSTFIELDSIZE, static_cast<long>(request.body.size()));
  curl_easy_setopt(curl, CURLOPT_HTTPHEADER, headers);
  curl_easy_setopt(curl, CURLOPT_TIMEOUT_MS, static_cast<long>(request.timeout_ms));
  curl_easy_setopt(curl, CURLOPT_CONNECTTIMEOUT_MS, static_cast<long>(request.timeout_ms));
  curl_easy_setopt(curl, CURLOPT_NOSIGNAL, 1L);  // a daemon's threads: no SIGALRM for DNS timeouts
  curl_easy_setopt(curl, CURLOPT_NOPROXY, "*");  // a camera on the local network, never via a proxy
  curl_easy_setopt(curl, CURLOPT_PROTOCOLS_STR, "http,https");
  curl_easy_setopt(curl, CURLOPT_WRITEFUNCTION, OnBody);
  curl_easy_setopt(curl, CURLOPT_WRITEDATA, &sink);
  curl_easy_setopt(curl, CURLOPT_HEADERFUNCTION, OnHeader);
  curl_easy_setopt(curl, CURLOPT_HEADERDATA, &sink);
  curl_easy_setopt(curl, CURLOPT_ERRORBUFFER, error);
  if (request.digest_auth) {
    curl_easy_setopt(curl, CURLOPT_HTTPAUTH, CURLAUTH_DIGEST);
    curl_easy_setopt(curl, CURLOPT_USERNAME, request.username.c_str());
    curl_easy_setopt(curl, CURLOPT_PASSWORD, request.password.c_str());
  }
  const CURLcode rc = curl_easy_perform(curl);
  long status = 0;
  curl_easy_getinfo(curl, CURLINFO_RESPONSE_CODE, &status);
  curl_slist_free_all(headers);
  const std::string what = request.url + ": " + (error[0] ? error : curl_easy_strerror(rc));
  switch (rc) {
    case CURLE_OK: break;
    case CURLE_OPERATION_TIMEDOUT:
      return MakeError(Errc::kTimeout, "no answer from " + request.url + " within " +
                                           std::to_string(request.timeout_ms) + " ms");
    case CURLE_COULDNT_CONNECT:
    case CURLE_COULDNT_RESOLVE_HOST:
    case CURLE_COULDNT_RESOLVE_PROXY: return MakeError(Errc::kDeviceGone, "cannot connect to " + what);
    case CURLE_WRITE_ERROR:
      if (sink.overflow)
        return MakeError(Errc::kGarbledReply, "the answer of " + request.url + " is larger than " +
                                                  std::to_string(kMaxResponseBytes) + " bytes");
      return MakeError(Errc::kIo, what);
    case CURLE_URL_MALFORMAT:
    case CURLE_UNSUPPORTED_PROTOCOL: return MakeError(Errc::kInvalidArgument, "bad URL " + what);
    case CURLE_GOT_NOTHING:
    case CURLE_RECV_ERROR:
    case CURLE_SEND_ERROR:
    case CURLE_PARTIAL_FILE: return MakeError(Errc::kDeviceGone, "connection lost: " + what);
    default: return MakeError(Errc::kIo, what);
  }
  return HttpResponse{status, std::move(sink.body), sink.digest_challenge};
}

}  // namespace ptzcal::drivers::onvif
