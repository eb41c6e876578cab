// Where the drivers' and the calibration library's error codes become the daemon's (one place,
// daemon/core/error.h is the vocabulary): a driver's refusal by the soft limits stays
// out-of-limits, a solver's non-convergence stays not-converged, all the way to the client.
#pragma once

#include "calib/core/error.h"
#include "daemon/core/error.h"
#include "drivers/common/driver_error.h"

namespace ptzcal::daemon {

Errc FromDriver(drivers::Errc code);
Error FromDriver(const drivers::Error& error);  // the message says what the driver said
Errc FromCalib(calib::Errc code);
Error FromCalib(const calib::Error& error);

}  // namespace ptzcal::daemon
