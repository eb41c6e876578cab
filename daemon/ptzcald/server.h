// ptzcald's event loop: one thread polls the listening socket, the clients (client_connections.h),
// an eventfd that the device thread and the job thread post to, a timerfd, and a signalfd. It owns
// the connections and the daemon's state (server_state.h) and hands every request line to the
// command table (commands.h); the device thread owns the hardware; the job thread does the long
// computation. Requests and replies are the JSON lines of daemon/core/protocol.h
// (docs/protocol.md).
#pragma once

#include <signal.h>

#include <atomic>
#include <functional>
#include <memory>
#include <mutex>
#include <vector>

#include "daemon/core/error.h"
#include "daemon/ptzcald/client_connections.h"
#include "daemon/ptzcald/server_state.h"
#include "drivers/common/unique_fd.h"

namespace ptzcal::daemon {

// SIGTERM, SIGINT and SIGHUP: the signals the event loop reads from a signalfd, so they must be
// blocked in every thread (main blocks them before any thread exists; Run blocks them again).
sigset_t ShutdownSignals();

class Server final : private Outbox {
 public:
  Server(ServerOptions options, std::unique_ptr<DeviceWorker> worker, CalibrationStore store, SolveFn solve);
  ~Server() override;

  // Binds the socket (or adopts a socket-activated one), opens the devices, tells systemd it is
  // ready, and runs until SIGTERM/SIGINT. Returns the process exit code.
  int Run();

  // Asks a running loop to stop (thread-safe); used by tests that run the server in-process.
  void RequestStop();

 private:
  // Outbox
  void Reply(int client, const std::string& line) override { clients_.Reply(client, line); }
  void Event(int client, const std::string& line) override { clients_.Event(client, line); }
  void Broadcast(std::string_view topic, const std::string& line, int except_client) override {
    clients_.Broadcast(topic, line, except_client);
  }
  void SetSubscriptions(int client, std::set<std::string> topics) override {
    clients_.SetSubscriptions(client, std::move(topics));
  }
  bool AnySubscriber(std::string_view topic) const override { return clients_.AnySubscriber(topic); }
  size_t ClientCount() const override { return clients_.size(); }
  void Post(std::function<void()> fn) override;

  Result<void> SetUpSocket();
  void OpenDevices();
  void DrainPosted();
  void ArmTimer();
  void OnTimer();
  void OnSignals();

  std::unique_ptr<DeviceWorker> worker_;
  ClientConnections clients_;
  std::unique_ptr<ServerState> state_;

  drivers::UniqueFd listen_fd_, event_fd_, timer_fd_, signal_fd_;
  bool socket_activated_ = false;
  std::atomic<bool> stop_{false};

  std::mutex posted_mutex_;
  std::vector<std::function<void()>> posted_;

  uint64_t watchdog_usec_ = 0;
  int64_t timer_period_ns_ = -1;  // as armed; 0 disarmed, -1 never set
  int64_t last_watchdog_ms_ = 0;
};

}  // namespace ptzcal::daemon
