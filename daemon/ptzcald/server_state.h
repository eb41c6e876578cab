// What ptzcald's command handlers act on: the daemon's state, owned by the event-loop thread, and
// the ports through which the handlers reach the world: the clients (an Outbox), the device thread
// (a DeviceWorker) and the loop itself (Outbox::Post, for work the other threads hand back). The
// loop (server.h) wires these to the socket; the unit tests wire them to a recorder, so that every
// handler is tested without a socket.
#pragma once

#include <nlohmann/json.hpp>

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "daemon/core/config.h"
#include "daemon/core/error.h"
#include "daemon/core/protocol.h"
#include "daemon/ptzcald/calibration_store.h"
#include "daemon/ptzcald/device_worker.h"
#include "daemon/ptzcald/vision.h"
#include "daemon/ptzcald/head_motion.h"
#include "daemon/ptzcald/recalibration_job.h"
#include "daemon/ptzcald/work_queue.h"

namespace ptzcal::daemon {

struct ServerOptions {
  Config config;
  std::string config_path;  // for `reload`; empty: reload re-applies the same config
  std::string release = "0.1.0";
};

// Where the handlers' lines go. Client 0 is the daemon itself (a reload on SIGHUP).
class Outbox {
 public:
  virtual ~Outbox() = default;
  virtual void Reply(int client, const std::string& line) = 0;  // the one answer to a request
  virtual void Event(int client, const std::string& line) = 0;
  virtual void Broadcast(std::string_view topic, const std::string& line, int except_client = 0) = 0;
  virtual void SetSubscriptions(int client, std::set<std::string> topics) = 0;
  virtual bool AnySubscriber(std::string_view topic) const = 0;
  virtual size_t ClientCount() const = 0;
  // Thread-safe: runs fn on the loop thread (the device and job threads hand results back so).
  virtual void Post(std::function<void()> fn) = 0;
};

// One request being handled: who asked, and what.
struct Call {
  int client = 0;
  Request request;
};

int64_t MonotonicMs();

struct ServerState {
  ServerState(ServerOptions options, DeviceWorker& worker, CalibrationStore store, SolveFn solve, Outbox& out);
  ~ServerState();  // cancels and joins a running job
  ServerState(const ServerState&) = delete;
  ServerState& operator=(const ServerState&) = delete;

  // The one answer to a call: a REPLY with `body`, or an ERROR.
  void Reply(const Call& call, nlohmann::json body);
  void Fail(const Call& call, const Error& error);
  void Fail(const Call& call, Errc code, std::string message) { Fail(call, Error{code, std::move(message)}); }
  // For answers that arrive later (from the device thread): the same, by client and id.
  void ReplyTo(int client, const nlohmann::json& id, std::string_view command, nlohmann::json body);
  void FailTo(int client, const nlohmann::json& id, const Error& error);

  // Runs fn on the device thread, then then(result) back on the loop thread.
  template <typename F, typename Then>
  void OnDevice(F fn, Then then) {
    worker.Post([this, fn = std::move(fn), then = std::move(then)](Devices& d) mutable {
      auto result = fn(d);
      out.Post([then = std::move(then), result = std::move(result)]() mutable { then(std::move(result)); });
    });
  }

  // Forgets what was pending for a client that went away.
  void ForgetClient(int client);

  ServerOptions options;
  DeviceWorker& worker;
  CalibrationStore store;
  SolveFn solve;
  Outbox& out;
  std::function<int64_t()> now_ms = MonotonicMs;
  int64_t started_ms = 0;

  // The recalibration job (one at a time).
  struct Job {
    int64_t id = 0;
    int requester = 0;  // client id, 0 when started by the monitor
    std::atomic<bool> cancel{false};
    std::thread thread;
    nlohmann::json last_progress;
  };
  std::unique_ptr<Job> job;
  int64_t next_job_id = 1;
  nlohmann::json last_job_result;

  // What the device thread last reported.
  std::optional<drivers::PtzPosition> last_position;
  std::optional<drivers::PtzCapabilities> capabilities;  // read once the head is open
  std::string last_device_error;
  bool position_query_pending = false;
  int64_t last_position_query_ms = 0;
  nlohmann::json last_published_position;

  // `move` with "wait": polled until the head reports idle or the deadline passes.
  // `move` and `center` with "wait": polled until the head reports idle and its reported
  // position has held still for recalibration.settle_interval_ms (head_motion.h), or the deadline.
  struct MoveWaiter {
    int64_t serial = 0;  // tells apart the waits of one client's pipelined moves
    int client = 0;
    nlohmann::json id;
    int64_t deadline_ms = 0;
    bool query_pending = false;
    std::string command = "move";                   // the reply's command
    nlohmann::json body = nlohmann::json::object();  // the reply, before "settled" and "position"
    std::shared_ptr<SettleTracker> settle;
  };
  std::vector<MoveWaiter> move_waiters;
  int64_t next_move_waiter = 1;

  // Online monitoring: the frame before a client's move, until the head has settled after it.
  struct MonitorWatch {
    drivers::Frame before;
    drivers::PtzPosition position_before;
    int64_t deadline_ms = 0;
    bool query_pending = false;
  };
  std::optional<MonitorWatch> monitor_watch;
  bool monitor_grab_pending = false;
  WorkQueue compute;
  // The [telemetry] textfile (telemetry.h): written on a thread of its own, never by the loop.
  WorkQueue telemetry_writer;
  int64_t last_textfile_ms = -1;
  std::shared_ptr<std::atomic<bool>> textfile_write_pending = std::make_shared<std::atomic<bool>>(false);
  std::shared_ptr<std::atomic<bool>> textfile_failing = std::make_shared<std::atomic<bool>>(false);
  std::optional<DriftMeasurement> last_drift;
  int64_t last_monitor_job_ms = -1;
};

}  // namespace ptzcal::daemon
