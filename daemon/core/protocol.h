// The ptzcald client protocol (docs/protocol.md is the specification): JSON lines over a Unix
// stream socket. The server speaks first with a VERSION object; every request is one JSON object
// with a "command" and an optional "id"; every reply echoes the id; errors carry a code and a
// message; events (PROGRESS, POSITION, CALIBRATION, DRIFT, JOB) are sent unsolicited. This codec
// is linked by both ptzcald and ptzctl, so the grammar exists in one place only.
#pragma once

#include <nlohmann/json.hpp>

#include <cstddef>
#include <expected>
#include <optional>
#include <string>
#include <string_view>

#include "daemon/core/error.h"

namespace ptzcal::daemon {

inline constexpr int kProtoMajor = 1;
inline constexpr int kProtoMinor = 2;  // 1: center, project; 2: metrics
inline constexpr size_t kDefaultMaxLineBytes = 65536;

struct Request {
  nlohmann::json id;  // null when the client sent none
  std::string command;
  nlohmann::json args;  // the whole request object
};

// Parses one line (without its newline). On failure the error says why; `id` is still filled
// when the line was an object with one, so the error reply can echo it.
Result<Request> ParseRequest(std::string_view line, nlohmann::json* id_out);

// Encoders: each returns one line, newline included.
std::string EncodeVersion(std::string_view release);
std::string EncodeReply(const nlohmann::json& id, std::string_view command, nlohmann::json body);
std::string EncodeError(const nlohmann::json& id, Errc code, std::string_view message);
inline std::string EncodeError(const nlohmann::json& id, const Error& e) { return EncodeError(id, e.code, e.message); }
std::string EncodeEvent(std::string_view cls, nlohmann::json body);

// Argument accessors with messages naming the argument. A missing optional argument is nullopt;
// a present one of the wrong type or non-finite is an error.
Result<std::optional<double>> OptionalNumber(const nlohmann::json& args, const char* key);
Result<std::optional<bool>> OptionalBool(const nlohmann::json& args, const char* key);
Result<std::optional<std::string>> OptionalString(const nlohmann::json& args, const char* key);
Result<std::optional<int64_t>> OptionalInteger(const nlohmann::json& args, const char* key);

// Splits a byte stream into lines, enforcing the line limit without buffering an oversize line:
// once a line passes the limit its bytes are dropped up to the next newline, and Next() reports
// it once as oversize.
class LineSplitter {
 public:
  explicit LineSplitter(size_t max_line_bytes = kDefaultMaxLineBytes) : max_(max_line_bytes) {}

  void Append(const char* data, size_t size);

  enum class Status { kNone, kLine, kOversize };
  Status Next(std::string* line);

  size_t buffered() const { return buf_.size(); }

 private:
  size_t max_;
  std::string buf_;
  size_t scan_ = 0;           // bytes of buf_ already searched for a newline
  bool discarding_ = false;   // inside an oversize line, already reported
};

}  // namespace ptzcal::daemon
