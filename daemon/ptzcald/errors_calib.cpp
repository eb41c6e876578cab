// The calibration library's side of errors.h, apart from the drivers' side (which counts device
// errors in the daemon's metrics), so that the vision module links it alone.
#include "daemon/ptzcald/errors.h"

namespace ptzcal::daemon {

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
