#include "daemon/ptzcald/errors.h"

#include "daemon/ptzcald/telemetry.h"

namespace ptzcal::daemon {

Errc FromDriver(drivers::Errc code) {
  switch (code) {
    case drivers::Errc::kOutOfLimits: return Errc::kOutOfLimits;
    case drivers::Errc::kInvalidArgument: return Errc::kBadArgument;
    case drivers::Errc::kBusy: return Errc::kBusy;
    case drivers::Errc::kNotSupported:
    case drivers::Errc::kTimeout:
    case drivers::Errc::kGarbledReply:
    case drivers::Errc::kDeviceError:
    case drivers::Errc::kDeviceGone:
    case drivers::Errc::kNotOpen:
    case drivers::Errc::kIo: return Errc::kDevice;
  }
  return Errc::kDevice;
}

// Every driver error the daemon turns into its own passes here once: the place to count it.
Error FromDriver(const drivers::Error& error) {
  CountDeviceError(error);
  return {FromDriver(error.code), error.ToString()};
}

}  // namespace ptzcal::daemon
