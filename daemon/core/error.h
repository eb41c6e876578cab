// The daemon's one error vocabulary: a code from a small enum and a message. Everything that can
// fail on the way from a driver or the calibration library to a client answers with this type, and
// the code travels unchanged to the protocol's ERROR `code` and to a failed job's JOB event
// (docs/protocol.md, "Error codes"). The drivers' and the library's own codes are mapped to it in
// one place (daemon/ptzcald/errors.h), where the daemon composes them.
#pragma once

#include <expected>
#include <optional>
#include <string>
#include <string_view>
#include <utility>

namespace ptzcal::daemon {

enum class Errc {
  kBadJson,           // "bad-json": the line is not a JSON object
  kLineTooLong,       // "line-too-long": over the documented limit; the line is discarded
  kUnknownCommand,    // "unknown-command"
  kBadArgument,       // "bad-argument": a missing, mistyped, non-finite or out-of-range argument
  kBusy,              // "busy": the device is held by a running job, or too many clients
  kOutOfLimits,       // "out-of-limits": refused by the soft limits, nothing was sent
  kDevice,            // "device-error": the hardware failed (timeout, gone, garbled)
  kNotFound,          // "not-found": no such job or log category
  kNoCalibration,     // "no-calibration": nothing calibrated yet
  kNotConverged,      // "not-converged": a solver stopped before converging
  kPoorlyDetermined,  // "poorly-determined": a parameter the poses could not pin
  kRejected,          // "rejected": the validation before commit refused the result
  kDegenerateMotion,  // "degenerate-motion": no frame could be registered to the others
  kCancelled,         // "cancelled": a job stopped on request
  kInternal,          // "internal": a bug, or a failure of the daemon's own files
};

std::string_view WireName(Errc code);
std::optional<Errc> ErrcFromWire(std::string_view name);

struct Error {
  Errc code = Errc::kInternal;
  std::string message;
};

template <typename T>
using Result = std::expected<T, Error>;

inline std::unexpected<Error> MakeError(Errc code, std::string message) {
  return std::unexpected<Error>(Error{code, std::move(message)});
}

}  // namespace ptzcal::daemon
