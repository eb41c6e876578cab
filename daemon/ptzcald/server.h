// ptzcald's event loop (issue 7, "ptzcald"): one thread polls the listening socket, the clients,
// an eventfd that the device thread and the job thread post to, a timerfd, and a signalfd. It owns
// the client connections, the calibration store and the job bookkeeping; the device thread owns the
// hardware; the job thread does the long computation. Requests and replies are the JSON lines of
// daemon/core/protocol.h (docs/protocol.md).
#pragma once

#include <atomic>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "daemon/core/config.h"
#include "daemon/core/protocol.h"
#include "daemon/ptzcald/calibration_store.h"
#include "daemon/ptzcald/device_worker.h"
#include "daemon/ptzcald/drift_monitor.h"
#include "daemon/ptzcald/recalibration_job.h"
#include "daemon/ptzcald/work_queue.h"
#include "drivers/common/unique_fd.h"

namespace ptzcal::daemon {

struct ServerOptions {
  Config config;
  std::string config_path;  // for `reload`; empty: reload re-applies the same config
  std::string release = "0.1.0";
};

class Server {
 public:
  Server(ServerOptions options, std::unique_ptr<DeviceWorker> worker, CalibrationStore store, SolveFn solve);
  ~Server();

  // Binds the socket (or adopts a socket-activated one), opens the devices, tells systemd it is
  // ready, and runs until SIGTERM/SIGINT. Returns the process exit code.
  int Run();

  // Asks a running loop to stop (thread-safe); used by tests that run the server in-process.
  void RequestStop();

 private:
  struct Client {
    int id = 0;
    drivers::UniqueFd fd;
    LineSplitter in;
    std::string out;
    bool read_closed = false;
    std::set<std::string> subscriptions;
    explicit Client(size_t max_line) : in(max_line) {}
  };
  struct Job {
    int64_t id = 0;
    int requester = 0;  // client id, 0 when started by the monitor
    std::atomic<bool> cancel{false};
    std::thread thread;
    nlohmann::json last_progress;
  };

  bool SetUpSocket(std::string* error);
  void Post(std::function<void()> fn);  // thread-safe: run fn on the loop thread
  void DrainPosted();
  void Accept();
  void ReadClient(Client& c);
  void FlushClient(Client& c);
  void CloseClient(int id);
  void Send(int client_id, const std::string& line);
  void Broadcast(const std::string& topic, const std::string& line, int except_client = 0);
  void HandleLine(Client& c, const std::string& line);
  bool AnyPositionSubscriber() const;
  void ArmTimer();
  void OnTimer();

  // Commands.
  void CmdStatus(Client& c, const Request& r);
  void CmdPosition(Client& c, const Request& r);
  void CmdMove(Client& c, const Request& r);
  void CmdStop(Client& c, const Request& r);
  void CmdRecalibrate(Client& c, const Request& r);
  void CmdCancel(Client& c, const Request& r);
  void CmdCalibration(Client& c, const Request& r);
  void CmdExport(Client& c, const Request& r);
  void CmdSubscribe(Client& c, const Request& r);
  void CmdReload(Client& c, const Request& r);
  void CmdLogLevel(Client& c, const Request& r);

  void StartJob(std::vector<double> zooms, int requester, const nlohmann::json& request_id);
  void PollMonitor();
  void OnDrift(std::expected<DriftMeasurement, std::string> m);
  std::optional<ZoomCalibration> CalibrationAt(double zoom_raw) const;
  void FinishJob(JobOutcome outcome);
  void PollMoveWaiters();

  ServerOptions options_;
  std::unique_ptr<DeviceWorker> worker_;
  CalibrationStore store_;
  SolveFn solve_;

  drivers::UniqueFd listen_fd_, event_fd_, timer_fd_, signal_fd_;
  bool socket_activated_ = false;
  std::map<int, std::unique_ptr<Client>> clients_;
  std::map<int, int> fd_to_client_;
  int next_client_id_ = 1;
  std::atomic<bool> stop_{false};

  std::mutex posted_mutex_;
  std::vector<std::function<void()>> posted_;

  std::unique_ptr<Job> job_;
  int64_t next_job_id_ = 1;
  nlohmann::json last_job_result_;

  // Cached from the device thread.
  std::optional<drivers::PtzPosition> last_position_;
  std::optional<drivers::PtzCapabilities> capabilities_;  // read once the head is open
  std::string last_device_error_;
  bool position_query_pending_ = false;
  nlohmann::json last_published_position_;

  struct MoveWaiter {
    int client = 0;
    nlohmann::json id;
    int64_t deadline_ms = 0;
    bool query_pending = false;
  };
  std::vector<MoveWaiter> move_waiters_;

  // Online monitoring: the frame before a client's move, until the head has settled after it.
  struct MonitorWatch {
    drivers::Frame before;
    drivers::PtzPosition position_before;
    int64_t deadline_ms = 0;
    bool query_pending = false;
  };
  std::optional<MonitorWatch> monitor_watch_;
  bool monitor_grab_pending_ = false;
  WorkQueue compute_;
  std::optional<DriftMeasurement> last_drift_;
  int64_t last_monitor_job_ms_ = -1;

  uint64_t watchdog_usec_ = 0;
  int64_t timer_period_ns_ = -1;  // as armed; 0 disarmed, -1 never set
  int64_t last_watchdog_ms_ = 0;
  int64_t started_ms_ = 0;
};

}  // namespace ptzcal::daemon
