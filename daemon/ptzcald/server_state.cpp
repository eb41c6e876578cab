#include "daemon/ptzcald/server_state.h"

#include <time.h>

#include <algorithm>

#include "daemon/ptzcald/metrics.h"

namespace ptzcal::daemon {

int64_t MonotonicMs() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000 + ts.tv_nsec / 1000000;
}

ServerState::ServerState(ServerOptions options_in, DeviceWorker& worker_in, CalibrationStore store_in, SolveFn solve_in,
                         Outbox& out_in)
    : options(std::move(options_in)),
      worker(worker_in),
      store(std::move(store_in)),
      solve(std::move(solve_in)),
      out(out_in),
      started_ms(MonotonicMs()) {}

ServerState::~ServerState() {
  compute.Shutdown();
  if (job) {
    job->cancel = true;
    if (job->thread.joinable()) job->thread.join();
  }
}

void ServerState::Reply(const Call& call, nlohmann::json body) {
  ReplyTo(call.client, call.request.id, call.request.command, std::move(body));
}

void ServerState::Fail(const Call& call, const Error& error) { FailTo(call.client, call.request.id, error); }

void ServerState::ReplyTo(int client, const nlohmann::json& id, std::string_view command, nlohmann::json body) {
  out.Reply(client, EncodeReply(id, command, std::move(body)));
}

void ServerState::FailTo(int client, const nlohmann::json& id, const Error& error) {
  DaemonMetricsRegistry().CountProtocolError(WireName(error.code));
  out.Reply(client, EncodeError(id, error));
}

void ServerState::ForgetClient(int client) {
  std::erase_if(move_waiters, [client](const MoveWaiter& w) { return w.client == client; });
  if (job && job->requester == client) job->requester = 0;
}

}  // namespace ptzcal::daemon
