// ptzcald's fleet telemetry: the metrics of docs/telemetry.md assembled from the process-wide
// counters (metrics.h) and the daemon's state (the committed calibration, the last drift
// measurement, the clients), for the `metrics` command and for the [telemetry] textfile, which the
// loop's timer writes every interval_s seconds off the loop thread.
#pragma once

#include <string>
#include <string_view>

#include "daemon/ptzcald/server_state.h"
#include "drivers/common/driver_error.h"

namespace ptzcal::daemon {

// The exposition text now.
std::string RenderMetrics(const ServerState& s);

// Writes the textfile when it is due (a no-op without [telemetry] textfile); called from the
// loop's timer and once at start. Returns the milliseconds until the next write is due, or -1.
int64_t PollTelemetry(ServerState& s);

// The `kind` label of ptzcal_device_errors_total for a driver error.
std::string_view DeviceErrorKind(drivers::Errc code);

// Counts a driver error met by the daemon, unless it was the caller's (an argument or a move
// outside the soft limits): those are protocol errors, counted where they are answered.
void CountDeviceError(const drivers::Error& error);

}  // namespace ptzcal::daemon
