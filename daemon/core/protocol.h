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

namespace ptzcal::daemon {

inline constexpr int kProtoMajor = 1;
inline constexpr int kProtoMinor = 0;
inline constexpr size_t kDefaultMaxLineBytes = 65536;

enum class ProtoErrc {
  kBadJson,         // "bad-json": the line is not a JSON object
  kLineTooLong,     // "line-too-long": over the documented limit; the line is discarded
  kUnknownCommand,  // "unknown-command"
  kBadArgument,     // "bad-argument": a missing, mistyped or out-of-range argument
  kBusy,            // "busy": the device is held by a running job
  kOutOfLimits,     // "out-of-limits": refused by the soft limits, nothing was sent
  kDevice,          // "device-error": the hardware failed (timeout, gone, garbled)
  kNotFound,        // "not-found": no such job or calibration
  kNoCalibration,   // "no-calibration": nothing calibrated yet
  kInternal,        // "internal"
};

std::string_view WireName(ProtoErrc code);
std::optional<ProtoErrc> ProtoErrcFromWire(std::string_view name);

struct ProtoError {
  ProtoErrc code;
  std::string message;
};

struct Request {
  nlohmann::json id;  // null when the client sent none
  std::string command;
  nlohmann::json args;  // the whole request object
};

// Parses one line (without its newline). On failure the error says why; `id` is still filled
// when the line was an object with one, so the error reply can echo it.
std::expected<Request, ProtoError> ParseRequest(std::string_view line, nlohmann::json* id_out);

// Encoders: each returns one line, newline included.
std::string EncodeVersion(std::string_view release);
std::string EncodeReply(const nlohmann::json& id, std::string_view command, nlohmann::json body);
std::string EncodeError(const nlohmann::json& id, ProtoErrc code, std::string_view message);
std::string EncodeEvent(std::string_view cls, nlohmann::json body);

// Argument accessors with messages naming the argument. A missing optional argument is nullopt;
// a present one of the wrong type or non-finite is an error.
std::expected<std::optional<double>, ProtoError> OptionalNumber(const nlohmann::json& args, const char* key);
std::expected<std::optional<bool>, ProtoError> OptionalBool(const nlohmann::json& args, const char* key);
std::expected<std::optional<std::string>, ProtoError> OptionalString(const nlohmann::json& args, const char* key);
std::expected<std::optional<int64_t>, ProtoError> OptionalInteger(const nlohmann::json& args, const char* key);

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
