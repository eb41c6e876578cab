// Errors returned by the hardware drivers. The syscall layer returns errno silently; the first
// caller with context turns it into one of these (libcamera's habit, ../docs/style.md).
#pragma once

#include <expected>
#include <string>
#include <string_view>
#include <utility>

namespace ptzcal::drivers {

enum class Errc {
  kInvalidArgument,  // a caller's request that makes no sense (NaN angle, unknown option)
  kOutOfLimits,      // refused by the soft limits: nothing was sent to the device
  kNotSupported,     // the device or model lacks the capability
  kTimeout,          // no (complete) reply within the deadline
  kGarbledReply,     // bytes that do not form a valid reply
  kDeviceError,      // the device answered with an error (VISCA syntax error, SDO abort, fault)
  kBusy,             // the device cannot take another command now (VISCA buffer full)
  kDeviceGone,       // unplugged, hung up, ENODEV/EIO: reconnect needed
  kNotOpen,          // called in the wrong state
  kIo,               // any other system call failure
};

constexpr std::string_view ToString(Errc code) {
  switch (code) {
    case Errc::kInvalidArgument: return "invalid argument";
    case Errc::kOutOfLimits: return "outside soft limits";
    case Errc::kNotSupported: return "not supported";
    case Errc::kTimeout: return "timeout";
    case Errc::kGarbledReply: return "garbled reply";
    case Errc::kDeviceError: return "device error";
    case Errc::kBusy: return "device busy";
    case Errc::kDeviceGone: return "device gone";
    case Errc::kNotOpen: return "not open";
    case Errc::kIo: return "i/o error";
  }
  return "unknown error";
}

struct Error {
  Errc code = Errc::kIo;
  int sys_errno = 0;  // 0 when the failure did not come from a system call
  std::string message;

  std::string ToString() const;
};

template <typename T>
using Result = std::expected<T, Error>;

inline std::unexpected<Error> MakeError(Errc code, std::string message, int sys_errno = 0) {
  return std::unexpected<Error>(Error{code, sys_errno, std::move(message)});
}

}  // namespace ptzcal::drivers
