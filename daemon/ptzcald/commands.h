// ptzcald's commands: one table from the protocol's command names to their handlers, and the
// dispatch of a request line through it. The handlers live in one file per group:
//   commands_head.cpp         position, move, stop, center, project (the head, through the device thread)
//   commands_job.cpp          recalibrate, cancel (the recalibration job)
//   commands_calibration.cpp  calibration, export (the committed record and its zoom model)
//   commands_admin.cpp        status, subscribe, reload, log-level
// Adding a command is one handler function in its group's file and one entry in that group's
// table (docs/daemon.md, "Adding a command").
#pragma once

#include <span>
#include <string>
#include <string_view>

#include "daemon/ptzcald/server_state.h"

namespace ptzcal::daemon {

// Answers the call exactly once (ServerState::Reply or Fail), now or from a later callback.
using CommandHandler = void (*)(ServerState& state, const Call& call);

struct CommandEntry {
  std::string_view name;  // the protocol's "command"
  CommandHandler handler;
};

std::span<const CommandEntry> HeadCommands();
std::span<const CommandEntry> JobCommands();
std::span<const CommandEntry> CalibrationCommands();
std::span<const CommandEntry> AdminCommands();

// The handler of a command name, or nullptr.
CommandHandler FindCommand(std::string_view name);

// Parses one request line and runs its handler; a line that does not parse, or names no command,
// is answered with the protocol's error.
void Dispatch(ServerState& state, int client, std::string_view line);

// Work the loop's timer drives (while something is polled; server.cpp decides when).
void PollMoveWaiters(ServerState& state);  // commands_head.cpp
// Answers `call` once the head has settled (for "wait"): `body` with "settled" and "position".
void StartSettleWait(ServerState& state, const Call& call, std::string command, nlohmann::json body);  // commands_head.cpp
void PublishPosition(ServerState& state);  // commands_head.cpp: POSITION events for subscribers
void PollMonitor(ServerState& state);      // drift_watch.cpp
// Starts a recalibration job; `requester` 0 for the monitor (commands_job.cpp).
void StartJob(ServerState& state, std::vector<double> zooms, int requester, const nlohmann::json& request_id);

// The reload of the configuration, for `reload` and SIGHUP (commands_admin.cpp).
void ReloadConfiguration(ServerState& state, const Call& call);

}  // namespace ptzcal::daemon
