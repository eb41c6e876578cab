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

Errc FromCalib(calib::Errc code) {
  switch (code) {
    case calib::Errc::kNoConvergence:
    case calib::Errc::kSolverFailure:
    case calib::Errc::kNotPositiveDefinite:
    case calib::Errc::kNonFinite: return Errc::kNotConverged;
    case calib::Errc::kDegenerateMotion:
    case calib::Errc::kDegenerateInput:
    case calib::Errc::kTooFewPoints: return Errc::kDegenerateMotion;
    case calib::Errc::kNotInvertible: return Errc::kRejected;
    case calib::Errc::kInvalidArgument:
    case calib::Errc::kParse:
    case calib::Errc::kIo: return Errc::kInternal;
  }
  return Errc::kInternal;
}

Error FromCalib(const calib::Error& error) { return {FromCalib(error.code), error.ToString()}; }

}  // namespace ptzcal::daemon
