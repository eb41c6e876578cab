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
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>

#include "calib/io/export.h"
#include "calib/zoom/zoom_model.h"
#include "daemon/core/log.h"

namespace ptzcal::daemon {
namespace {

PTZCAL_LOG_CATEGORY(kLog, "Server");

constexpr size_t kMaxOutputBytes = 4u << 20;  // a client that reads nothing is dropped past this
constexpr int kTimerPeriodMs = 50;

int64_t NowMs() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000 + ts.tv_nsec / 1000000;
}

nlohmann::json PositionJson(const drivers::PtzPosition& p) {
  return {{"pan_deg", p.pan_deg}, {"tilt_deg", p.tilt_deg}, {"zoom", p.zoom}, {"zoom_raw", p.zoom_raw}, {"moving", p.moving}};
}

ProtoErrc FromDriver(drivers::Errc e) {
  switch (e) {
    case drivers::Errc::kOutOfLimits: return ProtoErrc::kOutOfLimits;
    case drivers::Errc::kInvalidArgument: return ProtoErrc::kBadArgument;
    case drivers::Errc::kBusy: return ProtoErrc::kBusy;
    default: return ProtoErrc::kDevice;
  }
}

const std::set<std::string> kTopics = {"position", "progress", "calibration", "drift"};

// The zoom model of a calibration record: one setting per calibrated zoom.
calib::Result<calib::ZoomModel> ZoomModelOf(const CalibrationRecord& record) {
  std::vector<calib::ZoomSetting> settings;
  for (const ZoomCalibration& z : record.zooms) settings.push_back({z.zoom_raw, z.intrinsics, z.distortion, z.stddev});
  return calib::ZoomModel::Fit(std::move(settings));
}

}  // namespace

Server::Server(ServerOptions options, std::unique_ptr<DeviceWorker> worker, CalibrationStore store, SolveFn solve)
    : options_(std::move(options)), worker_(std::move(worker)), store_(std::move(store)), solve_(std::move(solve)) {}

Server::~Server() {
  if (job_) {
    job_->cancel = true;
    if (job_->thread.joinable()) job_->thread.join();
  }
  if (worker_) worker_->Shutdown();
}

void Server::RequestStop() {
  stop_ = true;
  const uint64_t one = 1;
  if (event_fd_) (void)!write(event_fd_.get(), &one, sizeof one);
}

bool Server::SetUpSocket(std::string* error) {
  const int n = sd_listen_fds(1);
  if (n > 1) {
    *error = "socket activation passed " + std::to_string(n) + " sockets; expected one";
    return false;
  }
  if (n == 1) {
    listen_fd_.reset(SD_LISTEN_FDS_START);
    socket_activated_ = true;
    const int flags = fcntl(listen_fd_.get(), F_GETFL);
    fcntl(listen_fd_.get(), F_SETFL, flags | O_NONBLOCK);
    PTZCAL_LOG(kLog, kInfo) << "using the socket passed by systemd";
    return true;
  }
  const std::string& path = options_.config.daemon.socket_path;
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  if (path.size() >= sizeof addr.sun_path) {
    *error = "socket path too long: " + path;
    return false;
  }
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
  drivers::UniqueFd fd(socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0));
  if (!fd) {
    *error = std::string("socket: ") + std::strerror(errno);
    return false;
  }
  // A socket file left by a daemon that died: remove it only if nobody answers on it.
  struct stat st;
  if (lstat(path.c_str(), &st) == 0) {
    if (!S_ISSOCK(st.st_mode)) {
      *error = path + " exists and is not a socket";
      return false;
    }
    drivers::UniqueFd probe(socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0));
    if (connect(probe.get(), reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0) {
      *error = "another ptzcald is listening on " + path;
      return false;
    }
    unlink(path.c_str());
  }
  std::error_code ec;
  std::filesystem::create_directories(std::filesystem::path(path).parent_path(), ec);
  if (bind(fd.get(), reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    *error = "bind " + path + ": " + std::strerror(errno);
    return false;
  }
  chmod(path.c_str(), 0660);
  if (listen(fd.get(), 64) != 0) {
    *error = std::string("listen: ") + std::strerror(errno);
    return false;
  }
  listen_fd_ = std::move(fd);
  return true;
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

int Server::Run() {
  started_ms_ = NowMs();
  event_fd_.reset(eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC));
  timer_fd_.reset(timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC));
  sigset_t mask;
  sigemptyset(&mask);
  sigaddset(&mask, SIGTERM);
  sigaddset(&mask, SIGINT);
  sigaddset(&mask, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &mask, nullptr);
  signal_fd_.reset(signalfd(-1, &mask, SFD_NONBLOCK | SFD_CLOEXEC));
  signal(SIGPIPE, SIG_IGN);
  if (!event_fd_ || !timer_fd_ || !signal_fd_) {
    PTZCAL_LOG(kLog, kError) << "cannot create the loop's descriptors: " << std::strerror(errno);
    return 1;
  }

  std::string error;
  if (!SetUpSocket(&error)) {
    PTZCAL_LOG(kLog, kError) << error;
    return 1;
  }

  worker_->Start();
  // Open the devices on the device thread; a device that is absent now is retried by its driver
  // (reconnection) and reported in status, but the daemon still serves calibrations.
  worker_->Post([this](Devices& d) {
    std::string err;
    std::optional<drivers::PtzCapabilities> caps;
    if (d.ptz) {
      if (auto r = d.ptz->Open(); !r) err += "ptz: " + r.error().ToString();
      else caps = d.ptz->Capabilities();
    }
    if (d.frames) {
      auto r = d.frames->Open();
      if (r) r = d.frames->Start();
      if (!r) err += (err.empty() ? "" : "; ") + std::string("frames: ") + r.error().ToString();
    }
    Post([this, err, caps] {
      last_device_error_ = err;
      capabilities_ = caps;
      if (!err.empty()) PTZCAL_LOG(kLog, kError) << "opening devices: " << err;
    });
  });

  if (sd_watchdog_enabled(0, &watchdog_usec_) <= 0) watchdog_usec_ = 0;
  if (!store_.load_warning().empty()) PTZCAL_LOG(kLog, kWarning) << "state: " << store_.load_warning();
  sd_notifyf(0, "READY=1\nSTATUS=serving on %s", options_.config.daemon.socket_path.c_str());
  PTZCAL_LOG(kLog, kNotice) << "ptzcald " << options_.release << " ready on " << options_.config.daemon.socket_path
                            << " (ptz " << worker_->ptz_name() << ", frames " << worker_->frames_name() << ")";

  std::vector<pollfd> fds;
  while (!stop_) {
    ArmTimer();
    fds.clear();
    fds.push_back({listen_fd_.get(), POLLIN, 0});
    fds.push_back({event_fd_.get(), POLLIN, 0});
    fds.push_back({timer_fd_.get(), POLLIN, 0});
    fds.push_back({signal_fd_.get(), POLLIN, 0});
    for (auto& [id, c] : clients_) {
      short ev = c->read_closed ? 0 : POLLIN;
      if (!c->out.empty()) ev |= POLLOUT;
      fds.push_back({c->fd.get(), ev, 0});
    }
    const int n = poll(fds.data(), fds.size(), -1);  // the timer bounds every wait that matters
    if (n < 0) {
      if (errno == EINTR) continue;
      PTZCAL_LOG(kLog, kError) << "poll: " << std::strerror(errno);
      break;
    }
    if (fds[3].revents & POLLIN) {
      signalfd_siginfo si;
      while (read(signal_fd_.get(), &si, sizeof si) == sizeof si) {
        if (si.ssi_signo == SIGHUP) {
          Request r;
          r.command = "reload";
          r.args = nlohmann::json::object();
          Client dummy(1024);
          CmdReload(dummy, r);
        } else {
          PTZCAL_LOG(kLog, kNotice) << "signal " << si.ssi_signo << ": shutting down";
          stop_ = true;
        }
      }
    }
    if (fds[1].revents & POLLIN) DrainPosted();
    if (fds[2].revents & POLLIN) {
      uint64_t expirations;
      (void)!read(timer_fd_.get(), &expirations, sizeof expirations);
      OnTimer();
    }
    if (fds[0].revents & POLLIN) Accept();
    for (size_t i = 4; i < fds.size(); ++i) {
      auto it = fd_to_client_.find(fds[i].fd);
      if (it == fd_to_client_.end()) continue;
      const int id = it->second;
      auto cit = clients_.find(id);
      if (cit == clients_.end()) continue;
      Client& c = *cit->second;
      if (fds[i].revents & (POLLERR | POLLNVAL)) {
        CloseClient(id);
        continue;
      }
      if (fds[i].revents & (POLLIN | POLLHUP)) ReadClient(c);
      if (clients_.count(id) && (fds[i].revents & POLLOUT)) FlushClient(c);
      if (clients_.count(id)) {
        Client& cc = *clients_[id];
        if (cc.read_closed && cc.out.empty()) CloseClient(id);
      }
    }
  }

  sd_notify(0, "STOPPING=1");
  compute_.Shutdown();
  if (job_) {
    job_->cancel = true;
    if (job_->thread.joinable()) job_->thread.join();
    DrainPosted();
  }
  worker_->Shutdown();
  for (auto& [id, c] : clients_) FlushClient(*c);
  clients_.clear();
  fd_to_client_.clear();
  if (!socket_activated_) unlink(options_.config.daemon.socket_path.c_str());
  PTZCAL_LOG(kLog, kNotice) << "stopped";
  return 0;
}

void Server::Accept() {
  for (;;) {
    drivers::UniqueFd fd(accept4(listen_fd_.get(), nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC));
    if (!fd) {
      if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) return;
      if (errno == EMFILE || errno == ENFILE) {
        PTZCAL_LOG(kLog, kWarning) << "accept: out of file descriptors";
        return;
      }
      PTZCAL_LOG(kLog, kWarning) << "accept: " << std::strerror(errno);
      return;
    }
    if (static_cast<int>(clients_.size()) >= options_.config.daemon.max_clients) {
      const std::string line = EncodeError(nullptr, ProtoErrc::kBusy, "too many clients");
      (void)!send(fd.get(), line.data(), line.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
      continue;  // fd closes here
    }
    auto c = std::make_unique<Client>(static_cast<size_t>(options_.config.daemon.max_line_bytes));
    c->id = next_client_id_++;
    c->fd = std::move(fd);
    c->out = EncodeVersion(options_.release);
    fd_to_client_[c->fd.get()] = c->id;
    PTZCAL_LOG(kLog, kDebug) << "client " << c->id << " connected";
    clients_[c->id] = std::move(c);
  }
}

void Server::ReadClient(Client& c) {
  char buf[16384];
  const int id = c.id;
  for (;;) {
    const ssize_t n = recv(c.fd.get(), buf, sizeof buf, 0);
    if (n > 0) {
      c.in.Append(buf, static_cast<size_t>(n));
      std::string line;
      for (;;) {
        const auto st = c.in.Next(&line);
        if (st == LineSplitter::Status::kNone) break;
        if (st == LineSplitter::Status::kOversize) {
          Send(id, EncodeError(nullptr, ProtoErrc::kLineTooLong,
                               "request line longer than " + std::to_string(options_.config.daemon.max_line_bytes) +
                                   " bytes; discarded"));
        } else if (!line.empty()) {
          HandleLine(c, line);
        }
        if (!clients_.count(id)) return;
      }
      if (n < static_cast<ssize_t>(sizeof buf)) return;
      continue;
    }
    if (n == 0) {
      // Half-closed: answer what was asked, then close once the replies are out.
      c.read_closed = true;
      return;
    }
    if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) return;
    CloseClient(id);
    return;
  }
}

void Server::FlushClient(Client& c) {
  while (!c.out.empty()) {
    const ssize_t n = send(c.fd.get(), c.out.data(), c.out.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n > 0) {
      c.out.erase(0, static_cast<size_t>(n));
      continue;
    }
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) return;
    CloseClient(c.id);
    return;
  }
}

void Server::CloseClient(int id) {
  auto it = clients_.find(id);
  if (it == clients_.end()) return;
  PTZCAL_LOG(kLog, kDebug) << "client " << id << " closed";
  fd_to_client_.erase(it->second->fd.get());
  clients_.erase(it);
  std::erase_if(move_waiters_, [id](const MoveWaiter& w) { return w.client == id; });
}

void Server::Send(int client_id, const std::string& line) {
  auto it = clients_.find(client_id);
  if (it == clients_.end()) return;
  Client& c = *it->second;
  if (c.out.size() + line.size() > kMaxOutputBytes) {
    PTZCAL_LOG(kLog, kWarning) << "client " << client_id << " does not read its replies; dropped";
    CloseClient(client_id);
    return;
  }
  const bool was_empty = c.out.empty();
  c.out += line;
  if (was_empty) FlushClient(c);
}

void Server::Broadcast(const std::string& topic, const std::string& line, int except_client) {
  std::vector<int> ids;
  for (auto& [id, c] : clients_)
    if (id != except_client && c->subscriptions.count(topic)) ids.push_back(id);
  for (int id : ids) Send(id, line);
}

void Server::HandleLine(Client& c, const std::string& line) {
  nlohmann::json id;
  auto req = ParseRequest(line, &id);
  if (!req) {
    Send(c.id, EncodeError(id, req.error().code, req.error().message));
    return;
  }
  PTZCAL_LOG(kLog, kDebug) << "client " << c.id << ": " << req->command;
  static const std::map<std::string, void (Server::*)(Client&, const Request&)> kCommands = {
      {"status", &Server::CmdStatus},           {"position", &Server::CmdPosition},
      {"move", &Server::CmdMove},               {"stop", &Server::CmdStop},
      {"recalibrate", &Server::CmdRecalibrate}, {"cancel", &Server::CmdCancel},
      {"calibration", &Server::CmdCalibration}, {"export", &Server::CmdExport},
      {"subscribe", &Server::CmdSubscribe},     {"reload", &Server::CmdReload},
      {"log-level", &Server::CmdLogLevel},
  };
  auto it = kCommands.find(req->command);
  if (it == kCommands.end()) {
    Send(c.id, EncodeError(id, ProtoErrc::kUnknownCommand, "unknown command '" + req->command + "'"));
    return;
  }
  (this->*(it->second))(c, *req);
}

// The 50 ms tick runs only while something is being polled (a move waiting to settle, the
// drift monitor's watch, position subscribers); otherwise the loop sleeps until a descriptor is
// ready, waking only for the systemd watchdog (at half its period), so an idle daemon costs
// nothing.
bool Server::AnyPositionSubscriber() const {
  return std::any_of(clients_.begin(), clients_.end(),
                     [](const auto& entry) { return entry.second->subscriptions.count("position") > 0; });
}

void Server::ArmTimer() {
  const bool fast = !move_waiters_.empty() || monitor_watch_.has_value() || AnyPositionSubscriber();
  const int64_t period_ns = fast                ? kTimerPeriodMs * 1000000LL
                            : watchdog_usec_ > 0 ? static_cast<int64_t>(watchdog_usec_) * 500LL
                                                 : 0;
  if (period_ns == timer_period_ns_) return;
  timer_period_ns_ = period_ns;
  itimerspec its{};
  its.it_interval.tv_sec = period_ns / 1000000000LL;
  its.it_interval.tv_nsec = period_ns % 1000000000LL;
  its.it_value = its.it_interval;  // all zero: disarmed
  timerfd_settime(timer_fd_.get(), 0, &its, nullptr);
}

void Server::OnTimer() {
  const int64_t now = NowMs();
  if (watchdog_usec_ > 0 && (now - last_watchdog_ms_) * 2000 >= static_cast<int64_t>(watchdog_usec_)) {
    sd_notify(0, "WATCHDOG=1");
    last_watchdog_ms_ = now;
  }
  PollMoveWaiters();
  PollMonitor();
  // Position events for subscribers, published when the position changes.
  static int64_t last_query_ms = 0;
  if (AnyPositionSubscriber() && !position_query_pending_ && now - last_query_ms >= 200) {
    last_query_ms = now;
    position_query_pending_ = true;
    worker_->Post([this](Devices& d) {
      auto p = d.ptz->Position();
      Post([this, p] {
        position_query_pending_ = false;
        if (!p) return;
        last_position_ = *p;
        nlohmann::json j = PositionJson(*p);
        if (j != last_published_position_) {
          last_published_position_ = j;
          Broadcast("position", EncodeEvent("POSITION", j));
        }
      });
    });
  }
}

void Server::PollMoveWaiters() {
  const int64_t now = NowMs();
  for (MoveWaiter& w : move_waiters_) {
    if (w.query_pending) continue;
    if (now > w.deadline_ms) {
      Send(w.client, EncodeError(w.id, ProtoErrc::kDevice, "the head did not settle in time"));
      w.client = -1;
      continue;
    }
    w.query_pending = true;
    const int client = w.client;
    // The driver's own idle test (completions, status polling), in short slices so that other
    // requests interleave on the device thread.
    worker_->Post([this, client](Devices& d) {
      auto idle = d.ptz->WaitIdle(50);
      std::optional<drivers::Result<drivers::PtzPosition>> p;
      if (idle) p = d.ptz->Position();
      Post([this, client, idle, p] {
        auto it = std::find_if(move_waiters_.begin(), move_waiters_.end(),
                               [client](const MoveWaiter& m) { return m.client == client; });
        if (it == move_waiters_.end()) return;
        it->query_pending = false;
        if (!idle && idle.error().code == drivers::Errc::kTimeout) return;  // still moving
        const drivers::Error* err = !idle ? &idle.error() : (p && !*p) ? &p->error() : nullptr;
        if (err) {
          Send(client, EncodeError(it->id, FromDriver(err->code), err->ToString()));
        } else {
          last_position_ = **p;
          Send(client, EncodeReply(it->id, "move", {{"position", PositionJson(**p)}, {"settled", true}}));
        }
        move_waiters_.erase(it);
      });
    });
  }
  std::erase_if(move_waiters_, [](const MoveWaiter& w) { return w.client < 0; });
}

std::optional<ZoomCalibration> Server::CalibrationAt(double zoom_raw) const {
  if (!store_.current() || store_.current()->zooms.empty()) return std::nullopt;
  const CalibrationRecord& cur = *store_.current();
  auto model = ZoomModelOf(cur);
  if (!model) return std::nullopt;
  const calib::ZoomModelQuery q = model->At(zoom_raw);
  // The encoder scales are the head's, not the lens's: take the nearest setting's.
  const ZoomCalibration* nearest = &cur.zooms.front();
  for (const ZoomCalibration& z : cur.zooms)
    if (std::abs(z.zoom_raw - zoom_raw) < std::abs(nearest->zoom_raw - zoom_raw)) nearest = &z;
  ZoomCalibration z = *nearest;
  z.zoom_raw = zoom_raw;
  z.intrinsics = q.intrinsics;
  z.distortion = q.distortion;
  z.stddev = q.stddev;
  return z;
}

void Server::PollMonitor() {
  if (!monitor_watch_ || monitor_watch_->query_pending) return;
  if (job_ || NowMs() > monitor_watch_->deadline_ms) {
    monitor_watch_.reset();
    return;
  }
  monitor_watch_->query_pending = true;
  const int grab_ms = options_.config.frames.grab_timeout_ms;
  worker_->Post([this, grab_ms](Devices& d) {
    auto idle = d.ptz->WaitIdle(50);
    const bool settled = idle.has_value();
    const bool still_moving = !idle && idle.error().code == drivers::Errc::kTimeout;
    std::optional<drivers::Result<drivers::PtzPosition>> pos;
    std::optional<drivers::Frame> after;
    if (settled) {
      pos = d.ptz->Position();
      if (*pos && d.frames) {
        if (auto f = d.frames->Grab(grab_ms)) after = std::move(*f);
      }
    }
    Post([this, settled, still_moving, pos, after = std::move(after)] {
      if (!monitor_watch_) return;
      monitor_watch_->query_pending = false;
      if (still_moving) return;  // not settled yet: poll again
      if (!settled || !pos || !*pos) {
        monitor_watch_.reset();
        return;
      }
      const drivers::PtzPosition* p = &**pos;
      MonitorWatch w = std::move(*monitor_watch_);
      monitor_watch_.reset();
      auto cal = CalibrationAt(p->zoom_raw);
      if (!after || !cal) return;
      DriftInput in{w.before.grey, after->grey, w.position_before, *p, *cal};
      compute_.Post([this, in] {
        auto m = MeasureDrift(in);
        Post([this, m] { OnDrift(m); });
      });
    });
  });
}

void Server::OnDrift(std::expected<DriftMeasurement, std::string> m) {
  if (!m) {
    PTZCAL_LOG(kLog, kDebug) << "monitor: no measurement: " << m.error();
    return;
  }
  last_drift_ = *m;
  const double thr = options_.config.monitor.drift_threshold_px;
  const bool over = m->disagreement_px > thr;
  std::string action = "none";
  if (over) {
    action = "warn";
    PTZCAL_LOG(kLog, kWarning) << "monitor: the calibration disagrees with the images by " << m->disagreement_px
                               << " px (threshold " << thr << ")";
    const int64_t now = NowMs();
    if (options_.config.monitor.action == "recalibrate" && !job_ &&
        (last_monitor_job_ms_ < 0 || now - last_monitor_job_ms_ >= 1000LL * options_.config.monitor.min_interval_s)) {
      last_monitor_job_ms_ = now;
      action = "recalibrate";
      StartJob(options_.config.recalibration.zoom_settings, 0, nullptr);
    }
  }
  Broadcast("drift", EncodeEvent("DRIFT", {{"disagreement_px", m->disagreement_px},
                                           {"matches", m->matches},
                                           {"threshold_px", thr},
                                           {"over_threshold", over},
                                           {"action", action}}));
}

void Server::CmdStatus(Client& c, const Request& r) {
  nlohmann::json j{{"release", options_.release},
                   {"proto_major", kProtoMajor},
                   {"proto_minor", kProtoMinor},
                   {"uptime_s", (NowMs() - started_ms_) / 1000},
                   {"ptz", worker_->ptz_name()},
                   {"frames", worker_->frames_name()},
                   {"clients", clients_.size()},
                   {"device_error", last_device_error_}};
  if (last_position_) j["position"] = PositionJson(*last_position_);
  if (capabilities_) {
    const drivers::PtzCapabilities& k = *capabilities_;
    j["capabilities"] = {{"pan_min_deg", k.pan_deg.min},        {"pan_max_deg", k.pan_deg.max},
                         {"tilt_min_deg", k.tilt_deg.min},      {"tilt_max_deg", k.tilt_deg.max},
                         {"pan_step_deg", k.pan_step_deg},      {"tilt_step_deg", k.tilt_step_deg},
                         {"has_zoom", k.has_zoom},              {"reports_position", k.reports_position},
                         {"zoom_raw_min", k.zoom_raw.min},      {"zoom_raw_max", k.zoom_raw.max}};
  }
  if (last_drift_) j["drift"] = {{"disagreement_px", last_drift_->disagreement_px}, {"matches", last_drift_->matches}};
  if (job_) {
    j["job"] = {{"id", job_->id}, {"state", "running"}, {"progress", job_->last_progress}};
  } else if (!last_job_result_.is_null()) {
    j["job"] = last_job_result_;
  }
  if (store_.current()) {
    j["calibration"] = {{"sequence", store_.current()->sequence},
                        {"committed_at", store_.current()->committed_at},
                        {"zoom_settings", store_.current()->zooms.size()}};
  }
  j["limits"] = {{"pan_min_deg", options_.config.limits.pan_min_deg},
                 {"pan_max_deg", options_.config.limits.pan_max_deg},
                 {"tilt_min_deg", options_.config.limits.tilt_min_deg},
                 {"tilt_max_deg", options_.config.limits.tilt_max_deg},
                 {"zoom_min", options_.config.limits.zoom_min},
                 {"zoom_max", options_.config.limits.zoom_max}};
  Send(c.id, EncodeReply(r.id, r.command, j));
}

void Server::CmdPosition(Client& c, const Request& r) {
  const int client = c.id;
  const nlohmann::json id = r.id;
  worker_->Post([this, client, id](Devices& d) {
    auto p = d.ptz->Position();
    Post([this, client, id, p] {
      if (!p) {
        Send(client, EncodeError(id, FromDriver(p.error().code), p.error().ToString()));
        return;
      }
      last_position_ = *p;
      Send(client, EncodeReply(id, "position", PositionJson(*p)));
    });
  });
}

void Server::CmdMove(Client& c, const Request& r) {
  if (job_) {
    Send(c.id, EncodeError(r.id, ProtoErrc::kBusy, "recalibration job " + std::to_string(job_->id) + " holds the head; cancel it first"));
    return;
  }
  auto pan = OptionalNumber(r.args, "pan_deg");
  auto tilt = OptionalNumber(r.args, "tilt_deg");
  auto zoom = OptionalNumber(r.args, "zoom");
  auto zoom_raw = OptionalNumber(r.args, "zoom_raw");
  auto speed = OptionalNumber(r.args, "speed");
  auto relative = OptionalBool(r.args, "relative");
  auto wait = OptionalBool(r.args, "wait");
  for (const auto* e : {&pan, &tilt, &zoom, &zoom_raw, &speed}) {
    if (!*e) {
      Send(c.id, EncodeError(r.id, e->error().code, e->error().message));
      return;
    }
  }
  for (const auto* e : {&relative, &wait}) {
    if (!*e) {
      Send(c.id, EncodeError(r.id, e->error().code, e->error().message));
      return;
    }
  }
  if (!*pan && !*tilt && !*zoom && !*zoom_raw) {
    Send(c.id, EncodeError(r.id, ProtoErrc::kBadArgument, "move needs at least one of pan_deg, tilt_deg, zoom, zoom_raw"));
    return;
  }
  const double spd = speed->value_or(1.0);
  if (!(spd > 0.0 && spd <= 1.0)) {
    Send(c.id, EncodeError(r.id, ProtoErrc::kBadArgument, "argument 'speed': must be in (0, 1]"));
    return;
  }
  const bool rel = relative->value_or(false);
  if (rel && zoom_raw->has_value()) {
    Send(c.id, EncodeError(r.id, ProtoErrc::kBadArgument, "argument 'zoom_raw': not allowed in a relative move"));
    return;
  }
  const int client = c.id;
  const nlohmann::json id = r.id;
  const bool do_wait = wait->value_or(false);
  const int settle_ms = options_.config.recalibration.settle_timeout_ms;
  drivers::AbsoluteMove am;
  drivers::RelativeMove rm;
  if (rel) {
    rm.pan_deg = pan->value_or(0.0);
    rm.tilt_deg = tilt->value_or(0.0);
    rm.zoom = zoom->value_or(0.0);
    rm.speed = spd;
  } else {
    am.pan_deg = *pan;
    am.tilt_deg = *tilt;
    am.zoom = *zoom;
    am.zoom_raw = *zoom_raw;
    am.speed = spd;
  }
  // Online monitoring needs the frame from before the move (and a calibration to compare with).
  const bool monitor = options_.config.monitor.enabled && store_.current() && !monitor_watch_ &&
                       !monitor_grab_pending_ && compute_.pending() == 0;
  if (monitor) monitor_grab_pending_ = true;
  const int grab_ms = options_.config.frames.grab_timeout_ms;
  worker_->Post([this, client, id, rel, am, rm, do_wait, settle_ms, monitor, grab_ms](Devices& d) {
    std::optional<drivers::Frame> before;
    std::optional<drivers::PtzPosition> before_pos;
    if (monitor && d.frames) {
      auto p = d.ptz->Position();
      if (p && !p->moving) {
        if (auto f = d.frames->Grab(grab_ms)) {
          before = std::move(*f);
          before_pos = *p;
        }
      }
    }
    auto res = rel ? d.ptz->MoveRelative(rm) : d.ptz->MoveAbsolute(am);
    Post([this, client, id, res, do_wait, settle_ms, monitor, before = std::move(before), before_pos] {
      if (monitor) monitor_grab_pending_ = false;
      if (res && before && before_pos)
        monitor_watch_ = MonitorWatch{*before, *before_pos, NowMs() + settle_ms, false};
      if (!res) {
        Send(client, EncodeError(id, FromDriver(res.error().code), res.error().ToString()));
        return;
      }
      if (do_wait) {
        move_waiters_.push_back({client, id, NowMs() + settle_ms, false});
      } else {
        Send(client, EncodeReply(id, "move", {{"accepted", true}}));
      }
    });
  });
}

void Server::CmdStop(Client& c, const Request& r) {
  if (job_) job_->cancel = true;
  const int client = c.id;
  const nlohmann::json id = r.id;
  worker_->Post([this, client, id](Devices& d) {
    auto res = d.ptz->Stop();
    Post([this, client, id, res] {
      if (!res) {
        Send(client, EncodeError(id, FromDriver(res.error().code), res.error().ToString()));
        return;
      }
      Send(client, EncodeReply(id, "stop", {{"stopped", true}}));
    });
  });
}

void Server::CmdRecalibrate(Client& c, const Request& r) {
  if (job_) {
    Send(c.id, EncodeError(r.id, ProtoErrc::kBusy, "job " + std::to_string(job_->id) + " is running"));
    return;
  }
  std::vector<double> zooms = options_.config.recalibration.zoom_settings;
  if (auto it = r.args.find("zooms"); it != r.args.end()) {
    if (!it->is_array() || it->empty()) {
      Send(c.id, EncodeError(r.id, ProtoErrc::kBadArgument, "argument 'zooms': expected a non-empty array of numbers in [0, 1]"));
      return;
    }
    zooms.clear();
    for (const auto& z : *it) {
      if (!z.is_number() || !std::isfinite(z.get<double>()) || z.get<double>() < options_.config.limits.zoom_min ||
          z.get<double>() > options_.config.limits.zoom_max) {
        Send(c.id, EncodeError(r.id, ProtoErrc::kBadArgument, "argument 'zooms': each zoom must be a number within the zoom limits"));
        return;
      }
      zooms.push_back(z.get<double>());
    }
  }
  StartJob(std::move(zooms), c.id, r.id);
}

void Server::StartJob(std::vector<double> zooms, int requester, const nlohmann::json& request_id) {
  job_ = std::make_unique<Job>();
  job_->id = next_job_id_++;
  job_->requester = requester;
  JobRequest req;
  req.id = job_->id;
  req.zoom_settings = std::move(zooms);
  req.config = options_.config;
  req.previous = store_.current();
  if (requester) Send(requester, EncodeReply(request_id, "recalibrate", {{"job", job_->id}}));
  const nlohmann::json started{{"job", job_->id}, {"state", "running"}};
  Broadcast("progress", EncodeEvent("JOB", started), requester);
  if (requester) Send(requester, EncodeEvent("JOB", started));
  PTZCAL_LOG(kLog, kNotice) << "job " << job_->id << ": recalibration started";
  Job* job = job_.get();
  job->thread = std::thread([this, job, req] {
    auto emit = [this, job](nlohmann::json p) {
      Post([this, job, p] {
        if (job_.get() != job) return;
        job->last_progress = p;
        const std::string line = EncodeEvent("PROGRESS", p);
        if (job->requester) Send(job->requester, line);
        Broadcast("progress", line, job->requester);
      });
    };
    JobOutcome outcome = RunRecalibration(req, *worker_, solve_, job->cancel, emit);
    Post([this, outcome] { FinishJob(outcome); });
  });
}

void Server::FinishJob(JobOutcome outcome) {
  if (!job_) return;
  if (job_->thread.joinable()) job_->thread.join();
  nlohmann::json ev{{"job", job_->id}, {"state", ToString(outcome.state)}};
  if (outcome.state == JobOutcome::State::kDone) {
    CalibrationRecord rec;
    if (store_.current()) rec = *store_.current();
    rec.job = job_->id;
    rec.image_size = outcome.image_size;
    for (const ZoomCalibration& z : outcome.zooms) {
      std::erase_if(rec.zooms, [&](const ZoomCalibration& old) { return std::abs(old.zoom_raw - z.zoom_raw) < 0.5; });
      rec.zooms.push_back(z);
    }
    std::sort(rec.zooms.begin(), rec.zooms.end(),
              [](const ZoomCalibration& a, const ZoomCalibration& b) { return a.zoom_raw < b.zoom_raw; });
    auto committed = store_.Commit(rec);
    if (!committed) {
      ev["state"] = "failed";
      ev["error"] = "could not commit: " + committed.error();
      PTZCAL_LOG(kLog, kError) << "job " << job_->id << ": commit failed: " << committed.error();
    } else {
      ev["sequence"] = committed->sequence;
      Broadcast("calibration", EncodeEvent("CALIBRATION", ToJson(*committed)));
      PTZCAL_LOG(kLog, kNotice) << "job " << job_->id << ": committed calibration " << committed->sequence;
    }
  } else {
    ev["error"] = outcome.error;
    PTZCAL_LOG(kLog, kWarning) << "job " << job_->id << " " << ToString(outcome.state) << ": " << outcome.error;
  }
  const std::string line = EncodeEvent("JOB", ev);
  if (job_->requester) Send(job_->requester, line);
  Broadcast("progress", line, job_->requester);
  last_job_result_ = ev;
  job_.reset();
}

void Server::CmdCancel(Client& c, const Request& r) {
  auto id = OptionalInteger(r.args, "job");
  if (!id) {
    Send(c.id, EncodeError(r.id, id.error().code, id.error().message));
    return;
  }
  if (!job_ || (*id && **id != job_->id)) {
    Send(c.id, EncodeError(r.id, ProtoErrc::kNotFound, "no such running job"));
    return;
  }
  job_->cancel = true;
  Send(c.id, EncodeReply(r.id, r.command, {{"job", job_->id}, {"cancelling", true}}));
}

void Server::CmdCalibration(Client& c, const Request& r) {
  auto history = OptionalInteger(r.args, "history");
  auto zoom = OptionalNumber(r.args, "zoom");
  auto zoom_raw = OptionalNumber(r.args, "zoom_raw");
  if (!history || !zoom || !zoom_raw) {
    const ProtoError& e = !history ? history.error() : !zoom ? zoom.error() : zoom_raw.error();
    Send(c.id, EncodeError(r.id, e.code, e.message));
    return;
  }
  if (*history) {
    if (**history < 1 || **history > 10000) {
      Send(c.id, EncodeError(r.id, ProtoErrc::kBadArgument, "argument 'history': must be in [1, 10000]"));
      return;
    }
    nlohmann::json list = nlohmann::json::array();
    for (const CalibrationRecord& rec : store_.History(static_cast<size_t>(**history))) list.push_back(ToJson(rec));
    Send(c.id, EncodeReply(r.id, r.command, {{"history", list}}));
    return;
  }
  if (!store_.current()) {
    Send(c.id, EncodeError(r.id, ProtoErrc::kNoCalibration, "no calibration has been committed yet"));
    return;
  }
  const CalibrationRecord& cur = *store_.current();
  if (!*zoom && !*zoom_raw) {
    Send(c.id, EncodeReply(r.id, r.command, {{"calibration", ToJson(cur)}}));
    return;
  }
  auto model = ZoomModelOf(cur);
  if (!model) {
    Send(c.id, EncodeError(r.id, ProtoErrc::kInternal, "zoom model: " + model.error().message));
    return;
  }
  // A normalised zoom maps to raw through the zoom settings' own (zoom, zoom_raw) pairs.
  double raw = zoom_raw->value_or(0.0);
  if (*zoom) {
    if (cur.zooms.size() == 1 || cur.zooms.front().zoom == cur.zooms.back().zoom) {
      raw = cur.zooms.front().zoom_raw;
      if (cur.zooms.front().zoom > 0) raw = cur.zooms.front().zoom_raw / cur.zooms.front().zoom * **zoom;
    } else {
      const ZoomCalibration& a = cur.zooms.front();
      const ZoomCalibration& b = cur.zooms.back();
      raw = a.zoom_raw + (**zoom - a.zoom) * (b.zoom_raw - a.zoom_raw) / (b.zoom - a.zoom);
    }
  }
  const calib::ZoomModelQuery q = model->At(raw);
  ZoomCalibration z;
  z.zoom_raw = raw;
  z.zoom = zoom->value_or(0.0);
  z.intrinsics = q.intrinsics;
  z.distortion = q.distortion;
  z.stddev = q.stddev;
  nlohmann::json j = ToJson(z);
  j.erase("rms_px");
  j.erase("frames");
  j["interpolated"] = true;
  j["extrapolated"] = q.extrapolated;
  Send(c.id, EncodeReply(r.id, r.command, {{"sequence", cur.sequence}, {"at", j}}));
}

void Server::CmdExport(Client& c, const Request& r) {
  auto format = OptionalString(r.args, "format");
  auto zoom_raw = OptionalNumber(r.args, "zoom_raw");
  if (!format || !zoom_raw) {
    const ProtoError& e = !format ? format.error() : zoom_raw.error();
    Send(c.id, EncodeError(r.id, e.code, e.message));
    return;
  }
  const std::string fmt = format->value_or("json");
  if (fmt != "json" && fmt != "opencv-yaml" && fmt != "ros-camera-info") {
    Send(c.id, EncodeError(r.id, ProtoErrc::kBadArgument, "argument 'format': one of json, opencv-yaml, ros-camera-info"));
    return;
  }
  if (!store_.current() || store_.current()->zooms.empty()) {
    Send(c.id, EncodeError(r.id, ProtoErrc::kNoCalibration, "no calibration has been committed yet"));
    return;
  }
  const CalibrationRecord& cur = *store_.current();
  if (fmt == "json") {
    Send(c.id, EncodeReply(r.id, r.command, {{"format", fmt}, {"content", ToJson(cur).dump(2) + "\n"}}));
    return;
  }
  auto model = ZoomModelOf(cur);
  if (!model) {
    Send(c.id, EncodeError(r.id, ProtoErrc::kInternal, "zoom model: " + model.error().message));
    return;
  }
  const double raw = zoom_raw->value_or(last_position_ ? last_position_->zoom_raw : cur.zooms.front().zoom_raw);
  const calib::ZoomModelQuery q = model->At(raw);
  calib::io::CameraCalibrationExport e;
  e.camera_name = "ptzcal";
  e.image_size = cur.image_size;
  e.intrinsics = q.intrinsics;
  e.distortion = q.distortion;
  calib::io::IntrinsicsStddev sd;
  sd.fx = q.stddev.fx;
  sd.fy = q.stddev.fy;
  sd.cx = q.stddev.cx;
  sd.cy = q.stddev.cy;
  e.stddev = sd;
  const std::string text = fmt == "opencv-yaml" ? calib::io::ToOpenCvYaml(e) : calib::io::ToRosCameraInfo(e);
  Send(c.id, EncodeReply(r.id, r.command, {{"format", fmt}, {"zoom_raw", raw}, {"content", text}}));
}

void Server::CmdSubscribe(Client& c, const Request& r) {
  auto it = r.args.find("events");
  if (it == r.args.end() || !it->is_array()) {
    Send(c.id, EncodeError(r.id, ProtoErrc::kBadArgument, "argument 'events': expected an array of position, progress, calibration, drift"));
    return;
  }
  std::set<std::string> subs;
  for (const auto& e : *it) {
    if (!e.is_string() || !kTopics.count(e.get<std::string>())) {
      Send(c.id, EncodeError(r.id, ProtoErrc::kBadArgument, "argument 'events': unknown event " + e.dump()));
      return;
    }
    subs.insert(e.get<std::string>());
  }
  c.subscriptions = subs;
  Send(c.id, EncodeReply(r.id, r.command, {{"events", subs}}));
}

void Server::CmdReload(Client& c, const Request& r) {
  if (options_.config_path.empty()) {
    if (c.fd) Send(c.id, EncodeReply(r.id, r.command, {{"reloaded", false}, {"reason", "started without a configuration file"}}));
    return;
  }
  auto cfg = LoadConfig(options_.config_path);
  if (!cfg) {
    PTZCAL_LOG(kLog, kError) << "reload refused: " << cfg.error();
    if (c.fd) Send(c.id, EncodeError(r.id, ProtoErrc::kBadArgument, "configuration not reloaded: " + cfg.error()));
    return;
  }
  // What needs a restart (devices, socket, state) is kept and reported.
  std::vector<std::string> restart;
  if (cfg->ptz.driver != options_.config.ptz.driver || cfg->ptz.options != options_.config.ptz.options) restart.push_back("ptz");
  if (cfg->frames.source != options_.config.frames.source || cfg->frames.options != options_.config.frames.options) restart.push_back("frames");
  if (cfg->daemon.socket_path != options_.config.daemon.socket_path) restart.push_back("daemon.socket");
  if (cfg->daemon.state_directory != options_.config.daemon.state_directory) restart.push_back("daemon.state_directory");
  if (cfg->limits.pan_min_deg != options_.config.limits.pan_min_deg || cfg->limits.pan_max_deg != options_.config.limits.pan_max_deg ||
      cfg->limits.tilt_min_deg != options_.config.limits.tilt_min_deg || cfg->limits.tilt_max_deg != options_.config.limits.tilt_max_deg ||
      cfg->limits.zoom_min != options_.config.limits.zoom_min || cfg->limits.zoom_max != options_.config.limits.zoom_max)
    restart.push_back("limits");  // the soft limits live in the driver decorator, built at start
  Config next = *cfg;
  next.ptz = options_.config.ptz;
  next.frames = options_.config.frames;
  next.daemon.socket_path = options_.config.daemon.socket_path;
  next.daemon.state_directory = options_.config.daemon.state_directory;
  next.limits = options_.config.limits;
  options_.config = next;
  std::string err;
  ApplyLogLevels(options_.config.daemon.log_levels, &err);
  PTZCAL_LOG(kLog, kNotice) << "configuration reloaded";
  if (c.fd) Send(c.id, EncodeReply(r.id, r.command, {{"reloaded", true}, {"needs_restart", restart}}));
}

void Server::CmdLogLevel(Client& c, const Request& r) {
  auto level = OptionalString(r.args, "level");
  auto category = OptionalString(r.args, "category");
  if (!level || !category || !*level) {
    Send(c.id, EncodeError(r.id, ProtoErrc::kBadArgument, "argument 'level': one of error, warning, notice, info, debug"));
    return;
  }
  LogLevel l;
  if (!ParseLogLevel(**level, &l)) {
    Send(c.id, EncodeError(r.id, ProtoErrc::kBadArgument, "argument 'level': one of error, warning, notice, info, debug"));
    return;
  }
  const std::string cat = category->value_or("*");
  if (!SetLogLevel(cat, l)) {
    Send(c.id, EncodeError(r.id, ProtoErrc::kNotFound, "no log category '" + cat + "'"));
    return;
  }
  Send(c.id, EncodeReply(r.id, r.command, {{"category", cat}, {"level", ToString(l)}}));
}

}  // namespace ptzcal::daemon
