#include "daemon/ptzcald/commands.h"

#include "daemon/core/log.h"

namespace ptzcal::daemon {
namespace {

PTZCAL_LOG_CATEGORY(kLog, "Server");

}  // namespace

CommandHandler FindCommand(std::string_view name) {
  for (auto group : {HeadCommands(), JobCommands(), CalibrationCommands(), AdminCommands()})
    for (const CommandEntry& e : group)
      if (e.name == name) return e.handler;
  return nullptr;
}

void Dispatch(ServerState& state, int client, std::string_view line) {
  Call call;
  call.client = client;
  auto req = ParseRequest(line, &call.request.id);
  if (!req) {
    state.Fail(call, req.error());
    return;
  }
  call.request = std::move(*req);
  PTZCAL_LOG(kLog, kDebug) << "client " << client << ": " << call.request.command;
  CommandHandler handler = FindCommand(call.request.command);
  if (!handler) {
    state.Fail(call, Errc::kUnknownCommand, "unknown command '" + call.request.command + "'");
    return;
  }
  handler(state, call);
}

}  // namespace ptzcal::daemon
