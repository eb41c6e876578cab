#include "daemon/ptzcald/server.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/eventfd.h>
#include <sys/signalfd.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/timerfd.h>
#include <sys/un.h>
#include <systemd/sd-daemon.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>

#include "daemon/core/log.h"
#include "daemon/ptzcald/commands.h"
#include "daemon/ptzcald/metrics.h"
#include "daemon/ptzcald/telemetry.h"

namespace ptzcal::daemon {
namespace {

PTZCAL_LOG_CATEGORY(kLog, "Server");

constexpr int kTimerPeriodMs = 50;

ConnectionLimits LimitsOf(const Config& c) {
  ConnectionLimits l;
  l.max_line_bytes = static_cast<size_t>(c.daemon.max_line_bytes);
  l.max_clients = c.daemon.max_clients;
  return l;
}

std::unexpected<Error> SysError(std::string what) {
  return MakeError(Errc::kInternal, std::move(what) + ": " + std::strerror(errno));
}

}  // namespace

Server::Server(ServerOptions options, std::unique_ptr<DeviceWorker> worker, CalibrationStore store, SolveFn solve)
    : worker_(std::move(worker)),
      clients_(LimitsOf(options.config), EncodeVersion(options.release),
               [this](int client, const std::string& line) { Dispatch(*state_, client, line); }) {
  state_ = std::make_unique<ServerState>(std::move(options), *worker_, std::move(store), std::move(solve),
                                         static_cast<Outbox&>(*this));
  clients_.set_on_close([this](int client) { state_->ForgetClient(client); });
}

Server::~Server() {
  // The device thread's tasks reach the state: stop them before the state goes.
  if (state_->job) state_->job->cancel = true;
  if (worker_) worker_->Shutdown();
  state_.reset();
}

void Server::RequestStop() {
  stop_ = true;
  const uint64_t one = 1;
  if (event_fd_) (void)!write(event_fd_.get(), &one, sizeof one);
}

Result<void> Server::SetUpSocket() {
  const int n = sd_listen_fds(1);
  if (n > 1) return MakeError(Errc::kInternal, "socket activation passed " + std::to_string(n) + " sockets; expected one");
  if (n == 1) {
    listen_fd_.reset(SD_LISTEN_FDS_START);
    socket_activated_ = true;
    const int flags = fcntl(listen_fd_.get(), F_GETFL);
    fcntl(listen_fd_.get(), F_SETFL, flags | O_NONBLOCK);
    PTZCAL_LOG(kLog, kInfo) << "using the socket passed by systemd";
    return {};
  }
  const std::string& path = state_->options.config.daemon.socket_path;
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  if (path.size() >= sizeof addr.sun_path) return MakeError(Errc::kInternal, "socket path too long: " + path);
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
  drivers::UniqueFd fd(socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0));
  if (!fd) return SysError("socket");
  // A socket file left by a daemon that died: remove it only if nobody answers on it.
  struct stat st;
  if (lstat(path.c_str(), &st) == 0) {
    if (!S_ISSOCK(st.st_mode)) return MakeError(Errc::kInternal, path + " exists and is not a socket");
    drivers::UniqueFd probe(socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0));
    if (connect(probe.get(), reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0)
      return MakeError(Errc::kInternal, "another ptzcald is listening on " + path);
    unlink(path.c_str());
  }
  std::error_code ec;
  std::filesystem::create_directories(std::filesystem::path(path).parent_path(), ec);
  if (bind(fd.get(), reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) return SysError("bind " + path);
  chmod(path.c_str(), 0660);
  if (listen(fd.get(), 64) != 0) return SysError("listen");
  listen_fd_ = std::move(fd);
  return {};
}

void Server::Post(std::function<void()> fn) {
  {
    std::lock_guard lock(posted_mutex_);
    posted_.push_back(std::move(fn));
  }
  const uint64_t one = 1;
  (void)!write(event_fd_.get(), &one, sizeof one);
}

void Server::DrainPosted() {
  uint64_t v;
  (void)!read(event_fd_.get(), &v, sizeof v);
  std::vector<std::function<void()>> fns;
  {
    std::lock_guard lock(posted_mutex_);
    fns.swap(posted_);
  }
  for (auto& f : fns) f();
}

// Opens the devices on the device thread; a device that is absent now is retried by its driver
// (reconnection) and reported in status, but the daemon still serves calibrations.
void Server::OpenDevices() {
  struct Opened {
    std::string error;
    std::optional<drivers::PtzCapabilities> caps;
  };
  ServerState& s = *state_;
  s.OnDevice(
      [](Devices& d) {
        Opened o;
        if (d.ptz) {
          if (auto r = d.ptz->Open(); !r) {
            CountDeviceError(r.error());
            o.error += "ptz: " + r.error().ToString();
          }
          else o.caps = d.ptz->Capabilities();
        }
        if (d.frames) {
          auto r = d.frames->Open();
          if (r) r = d.frames->Start();
          if (!r) {
            CountDeviceError(r.error());
            o.error += (o.error.empty() ? "" : "; ") + std::string("frames: ") + r.error().ToString();
          }
        }
        return o;
      },
      [&s](Opened o) {
        s.last_device_error = o.error;
        s.capabilities = o.caps;
        if (!o.error.empty()) PTZCAL_LOG(kLog, kError) << "opening devices: " << o.error;
      });
}

sigset_t ShutdownSignals() {
  sigset_t mask;
  sigemptyset(&mask);
  sigaddset(&mask, SIGTERM);
  sigaddset(&mask, SIGINT);
  sigaddset(&mask, SIGHUP);
  return mask;
}

int Server::Run() {
  ServerState& s = *state_;
  s.started_ms = s.now_ms();
  event_fd_.reset(eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC));
  timer_fd_.reset(timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC));
  const sigset_t mask = ShutdownSignals();
  pthread_sigmask(SIG_BLOCK, &mask, nullptr);
  signal_fd_.reset(signalfd(-1, &mask, SFD_NONBLOCK | SFD_CLOEXEC));
  signal(SIGPIPE, SIG_IGN);
  if (!event_fd_ || !timer_fd_ || !signal_fd_) {
    PTZCAL_LOG(kLog, kError) << "cannot create the loop's descriptors: " << std::strerror(errno);
    return 1;
  }
  if (auto r = SetUpSocket(); !r) {
    PTZCAL_LOG(kLog, kError) << r.error().message;
    return 1;
  }

  worker_->Start();
  OpenDevices();

  if (sd_watchdog_enabled(0, &watchdog_usec_) <= 0) watchdog_usec_ = 0;
  if (!s.store.load_warning().empty()) PTZCAL_LOG(kLog, kWarning) << "state: " << s.store.load_warning();
  const std::string& socket_path = s.options.config.daemon.socket_path;
  sd_notifyf(0, "READY=1\nSTATUS=serving on %s", socket_path.c_str());
  PTZCAL_LOG(kLog, kNotice) << "ptzcald " << s.options.release << " ready on " << socket_path << " (ptz "
                            << worker_->ptz_name() << ", frames " << worker_->frames_name() << ")";

  PollTelemetry(s);  // the first textfile at once, not an interval after the start

  std::vector<pollfd> fds;
  while (!stop_) {
    ArmTimer();
    fds.clear();
    fds.push_back({listen_fd_.get(), POLLIN, 0});
    fds.push_back({event_fd_.get(), POLLIN, 0});
    fds.push_back({timer_fd_.get(), POLLIN, 0});
    fds.push_back({signal_fd_.get(), POLLIN, 0});
    clients_.AppendPollFds(&fds);
    const int n = poll(fds.data(), fds.size(), -1);  // the timer bounds every wait that matters
    if (n < 0) {
      if (errno == EINTR) continue;
      PTZCAL_LOG(kLog, kError) << "poll: " << std::strerror(errno);
      break;
    }
    // ptzcal_loop_latency_seconds: from the wake-up to the next poll, what every client waits.
    const auto woke = std::chrono::steady_clock::now();
    struct ObserveOnExit {
      std::chrono::steady_clock::time_point since;
      ~ObserveOnExit() {
        DaemonMetricsRegistry().ObserveLoopLatency(
            std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count());
      }
    } observe{woke};
    if (fds[3].revents & POLLIN) OnSignals();
    if (fds[1].revents & POLLIN) DrainPosted();
    if (fds[2].revents & POLLIN) {
      uint64_t expirations;
      (void)!read(timer_fd_.get(), &expirations, sizeof expirations);
      OnTimer();
    }
    if (fds[0].revents & POLLIN) clients_.Accept(listen_fd_.get());
    for (size_t i = 4; i < fds.size(); ++i)
      if (fds[i].revents) clients_.OnPollEvents(fds[i].fd, fds[i].revents);
  }

  sd_notify(0, "STOPPING=1");
  s.compute.Shutdown();
  if (s.job) {
    s.job->cancel = true;
    if (s.job->thread.joinable()) s.job->thread.join();
    DrainPosted();
  }
  worker_->Shutdown();
  clients_.FlushAndCloseAll();
  if (!socket_activated_) unlink(socket_path.c_str());
  PTZCAL_LOG(kLog, kNotice) << "stopped";
  return 0;
}

void Server::OnSignals() {
  signalfd_siginfo si;
  while (read(signal_fd_.get(), &si, sizeof si) == sizeof si) {
    if (si.ssi_signo == SIGHUP) {
      Call call;  // client 0: the daemon itself; the outcome is logged
      call.request.command = "reload";
      call.request.args = nlohmann::json::object();
      ReloadConfiguration(*state_, call);
    } else {
      PTZCAL_LOG(kLog, kNotice) << "signal " << si.ssi_signo << ": shutting down";
      stop_ = true;
    }
  }
}

// The 50 ms tick runs only while something is being polled (a move waiting to settle, the
// drift monitor's watch, position subscribers); otherwise the loop sleeps until a descriptor is
// ready, waking only for the systemd watchdog (at half its period), so an idle daemon costs
// nothing.
void Server::ArmTimer() {
  const ServerState& s = *state_;
  const bool fast = !s.move_waiters.empty() || s.monitor_watch.has_value() || clients_.AnySubscriber("position");
  int64_t period_ns = fast                ? kTimerPeriodMs * 1000000LL
                      : watchdog_usec_ > 0 ? static_cast<int64_t>(watchdog_usec_) * 500LL
                                           : 0;
  // The [telemetry] textfile is due every interval_s: the timer wakes for it too (at most that
  // often), and OnTimer writes it when due.
  if (!fast && !s.options.config.telemetry.textfile.empty()) {
    const int64_t textfile_ns = static_cast<int64_t>(s.options.config.telemetry.interval_s) * 1000000000LL;
    if (period_ns == 0 || textfile_ns < period_ns) period_ns = textfile_ns;
  }
  if (period_ns == timer_period_ns_) return;
  timer_period_ns_ = period_ns;
  itimerspec its{};
  its.it_interval.tv_sec = period_ns / 1000000000LL;
  its.it_interval.tv_nsec = period_ns % 1000000000LL;
  its.it_value = its.it_interval;  // all zero: disarmed
  timerfd_settime(timer_fd_.get(), 0, &its, nullptr);
}

void Server::OnTimer() {
  const int64_t now = state_->now_ms();
  PollTelemetry(*state_);
  if (watchdog_usec_ > 0 && (now - last_watchdog_ms_) * 2000 >= static_cast<int64_t>(watchdog_usec_)) {
    sd_notify(0, "WATCHDOG=1");
    last_watchdog_ms_ = now;
  }
  PollMoveWaiters(*state_);
  PollMonitor(*state_);
  PublishPosition(*state_);
}

}  // namespace ptzcal::daemon
