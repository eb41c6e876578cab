// ptzctl: the command-line client of ptzcald. Every protocol command is a subcommand
// (docs/ptzctl.md); human-readable output by default, --json for scripts, and exit codes that
// scripts can test.
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include "daemon/core/protocol.h"
#include "ptzcal_version.h"

namespace {

using nlohmann::json;
using ptzcal::daemon::LineSplitter;

// Exit codes (docs/ptzctl.md).
constexpr int kOk = 0;
constexpr int kDaemonError = 1;
constexpr int kUsage = 2;
constexpr int kNoDaemon = 3;
constexpr int kTimedOut = 4;
constexpr int kOutOfLimits = 5;
constexpr int kBusy = 6;
constexpr int kJobFailed = 7;
constexpr int kJobCancelled = 8;
constexpr int kNoCalibration = 9;
constexpr int kInterrupted = 130;  // 128 + SIGINT, as a shell reports it

// Set by SIGINT while a job is followed: the wait returns, and ptzctl says what becomes of the job.
volatile sig_atomic_t g_interrupted = 0;

void OnInterrupt(int) { g_interrupted = 1; }

void CatchInterrupt() {
  struct sigaction sa {};
  sa.sa_handler = OnInterrupt;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;  // no SA_RESTART: poll() returns EINTR
  sigaction(SIGINT, &sa, nullptr);
}

int64_t NowMs() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000 + ts.tv_nsec / 1000000;
}

class Connection {
 public:
  bool Connect(const std::string& path, std::string* error) {
    fd_ = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    if (path.size() >= sizeof addr.sun_path) {
      *error = "socket path too long";
      return false;
    }
    std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
    if (connect(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
      *error = "cannot connect to ptzcald at " + path + ": " + std::strerror(errno);
      return false;
    }
    return true;
  }
  ~Connection() {
    if (fd_ >= 0) close(fd_);
  }
  bool Send(const std::string& line) {
    size_t off = 0;
    while (off < line.size()) {
      const ssize_t n = send(fd_, line.data() + off, line.size() - off, MSG_NOSIGNAL);
      if (n < 0) {
        if (errno == EINTR) continue;
        return false;
      }
      off += static_cast<size_t>(n);
    }
    return true;
  }
  // Next JSON line, or nullopt on timeout, EOF (eof_ set) or SIGINT (g_interrupted set).
  std::optional<json> Next(int64_t deadline_ms) {
    std::string line;
    for (;;) {
      const auto st = in_.Next(&line);
      if (st == LineSplitter::Status::kLine) {
        json j = json::parse(line, nullptr, false);
        if (!j.is_discarded()) return j;
        continue;
      }
      const int64_t left = deadline_ms - NowMs();
      if (left <= 0) return std::nullopt;
      pollfd p{fd_, POLLIN, 0};
      const int r = poll(&p, 1, static_cast<int>(std::min<int64_t>(left, 1000)));
      if (g_interrupted) return std::nullopt;
      if (r < 0 && errno != EINTR) return std::nullopt;
      if (r <= 0) continue;
      char buf[8192];
      const ssize_t n = recv(fd_, buf, sizeof buf, 0);
      if (n <= 0) {
        eof_ = true;
        return std::nullopt;
      }
      in_.Append(buf, static_cast<size_t>(n));
    }
  }
  bool eof() const { return eof_; }

 private:
  int fd_ = -1;
  LineSplitter in_{16u << 20};
  bool eof_ = false;
};

struct Options {
  std::string socket_path;
  bool json_out = false;
  int timeout_ms = 10000;
  bool wait = false;
  bool cancel_on_interrupt = false;
  std::string output;
};

int ExitCodeFor(const json& error) {
  const std::string code = error.value("code", "");
  if (code == "out-of-limits") return kOutOfLimits;
  if (code == "busy") return kBusy;
  if (code == "no-calibration") return kNoCalibration;
  if (code == "bad-argument" || code == "unknown-command") return kUsage;
  return kDaemonError;
}

void PrintUsage() {
  std::fprintf(stderr,
               "usage: ptzctl [--socket PATH] [--json] [--timeout-ms N] COMMAND [ARGS]\n"
               "       ptzctl --version\n"
               "commands:\n"
               "  status                          daemon, devices, job and calibration summary\n"
               "  position                        where the head is\n"
               "  move [--relative] [--pan DEG] [--tilt DEG] [--zoom Z] [--zoom-raw N] [--speed S] [--wait]\n"
               "  center U V [--wait]             bring what the pixel (U, V) shows to the principal point\n"
               "  project PAN TILT                where that reported pose's optical axis appears in the view\n"
               "  stop                            stop the head (and cancel a running job)\n"
               "  recalibrate [--zoom Z ...] [--wait [--cancel-on-interrupt]]\n"
               "                                  start a job; --wait shows its progress (Ctrl-C leaves the\n"
               "                                  job running, or cancels it with --cancel-on-interrupt)\n"
               "  cancel [JOB]                    cancel the running job\n"
               "  calibration [--zoom Z | --zoom-raw N | --history N]\n"
               "  export --format json|opencv-yaml|ros-camera-info [--zoom-raw N] [-o FILE]\n"
               "  subscribe EVENT...              print events (position progress calibration drift)\n"
               "  reload                          re-read the configuration\n"
               "  log-level LEVEL [--category C]  change a log level at run time\n"
               "  metrics                         the daemon's metrics, Prometheus text format\n"
               "The socket defaults to $PTZCAL_SOCKET or /run/ptzcal/ptzcald.sock.\n");
}

std::optional<double> ParseNumber(const std::string& s) {
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || *end != '\0' || errno != 0 || !std::isfinite(v)) return std::nullopt;
  return v;
}

void PrintTable(const json& reply) {
  // Human-readable: one "key  value" line per field, nested objects indented.
  std::function<void(const json&, int)> print = [&](const json& j, int indent) {
    for (auto it = j.begin(); it != j.end(); ++it) {
      if (it.key() == "class" || it.key() == "id" || it.key() == "command") continue;
      if (it->is_object()) {
        std::printf("%*s%s:\n", indent, "", it.key().c_str());
        print(*it, indent + 2);
      } else if (it->is_array() && !it->empty() && (*it)[0].is_object()) {
        for (size_t i = 0; i < it->size(); ++i) {
          std::printf("%*s%s[%zu]:\n", indent, "", it.key().c_str(), i);
          print((*it)[i], indent + 2);
        }
      } else if (it->is_string()) {
        std::printf("%*s%-16s %s\n", indent, "", it.key().c_str(), it->get<std::string>().c_str());
      } else if (it->is_number_float()) {
        std::printf("%*s%-16s %.6g\n", indent, "", it.key().c_str(), it->get<double>());
      } else {
        std::printf("%*s%-16s %s\n", indent, "", it.key().c_str(), it->dump().c_str());
      }
    }
  };
  print(reply, 0);
}

void ShowProgress(const json& p, bool tty) {
  const int step = p.value("step", 0), total = p.value("total", 0);
  const std::string stage = p.value("stage", "");
  std::string zoom;
  if (p.contains("zoom_index"))
    zoom = " zoom " + std::to_string(p.value("zoom_index", 0) + 1) + "/" + std::to_string(p.value("zoom_count", 0));
  if (tty) {
    const int width = 30;
    const int filled = total > 0 ? width * step / total : 0;
    std::string bar(static_cast<size_t>(filled), '#');
    bar.resize(width, '.');
    std::fprintf(stderr, "\r\033[K[%s] %-10s %d/%d%s", bar.c_str(), stage.c_str(), step, total, zoom.c_str());
    std::fflush(stderr);
  } else {
    std::fprintf(stderr, "progress: job %lld %s %d/%d%s\n", static_cast<long long>(p.value("job", 0LL)), stage.c_str(),
                 step, total, zoom.c_str());
  }
}

}  // namespace

int main(int argc, char** argv) {
  // Events are read by scripts as they come: one line, one flush.
  std::setvbuf(stdout, nullptr, _IOLBF, 0);
  std::vector<std::string> args(argv + 1, argv + argc);
  Options opt;
  if (const char* env = std::getenv("PTZCAL_SOCKET")) opt.socket_path = env;
  if (opt.socket_path.empty()) opt.socket_path = "/run/ptzcal/ptzcald.sock";
  size_t i = 0;
  for (; i < args.size() && args[i].rfind("--", 0) == 0; ++i) {
    if (args[i] == "--json") opt.json_out = true;
    else if (args[i] == "--socket" && i + 1 < args.size()) opt.socket_path = args[++i];
    else if (args[i] == "--timeout-ms" && i + 1 < args.size()) {
      auto v = ParseNumber(args[++i]);
      if (!v || *v < 1) {
        std::fprintf(stderr, "ptzctl: --timeout-ms: expected a positive number\n");
        return kUsage;
      }
      opt.timeout_ms = static_cast<int>(*v);
    } else if (args[i] == "--help") {
      PrintUsage();
      return kOk;
    } else if (args[i] == "--version") {
      std::printf("ptzctl %s (protocol %d.%d)\n", PTZCAL_VERSION_STRING, ptzcal::daemon::kProtoMajor,
                  ptzcal::daemon::kProtoMinor);
      return kOk;
    } else {
      std::fprintf(stderr, "ptzctl: unknown option %s\n", args[i].c_str());
      PrintUsage();
      return kUsage;
    }
  }
  if (i >= args.size()) {
    PrintUsage();
    return kUsage;
  }
  const std::string cmd = args[i++];
  std::vector<std::string> rest(args.begin() + static_cast<long>(i), args.end());

  json req{{"id", 1}, {"command", cmd}};
  std::vector<std::string> subscribe_events;
  auto need_value = [&](size_t& k, const char* name) -> std::optional<std::string> {
    if (k + 1 >= rest.size()) {
      std::fprintf(stderr, "ptzctl %s: %s needs a value\n", cmd.c_str(), name);
      return std::nullopt;
    }
    return rest[++k];
  };
  auto number_arg = [&](size_t& k, const char* name, const char* key) -> bool {
    auto v = need_value(k, name);
    if (!v) return false;
    auto d = ParseNumber(*v);
    if (!d) {
      std::fprintf(stderr, "ptzctl %s: %s: '%s' is not a number\n", cmd.c_str(), name, v->c_str());
      return false;
    }
    req[key] = *d;
    return true;
  };

  if (cmd == "status" || cmd == "position" || cmd == "stop" || cmd == "reload" || cmd == "metrics") {
    if (!rest.empty()) {
      std::fprintf(stderr, "ptzctl %s: takes no arguments\n", cmd.c_str());
      return kUsage;
    }
  } else if (cmd == "move") {
    for (size_t k = 0; k < rest.size(); ++k) {
      const std::string& a = rest[k];
      if (a == "--relative") req["relative"] = true;
      else if (a == "--wait") req["wait"] = true;
      else if (a == "--pan") { if (!number_arg(k, "--pan", "pan_deg")) return kUsage; }
      else if (a == "--tilt") { if (!number_arg(k, "--tilt", "tilt_deg")) return kUsage; }
      else if (a == "--zoom") { if (!number_arg(k, "--zoom", "zoom")) return kUsage; }
      else if (a == "--zoom-raw") { if (!number_arg(k, "--zoom-raw", "zoom_raw")) return kUsage; }
      else if (a == "--speed") { if (!number_arg(k, "--speed", "speed")) return kUsage; }
      else {
        std::fprintf(stderr, "ptzctl move: unknown argument %s\n", a.c_str());
        return kUsage;
      }
    }
    if (req.value("wait", false)) opt.timeout_ms = std::max(opt.timeout_ms, 120000);
  } else if (cmd == "center" || cmd == "project") {
    // Two positional numbers (a pixel, or a reported pose), then for center only --wait.
    const char* k0 = cmd == "center" ? "u" : "pan_deg";
    const char* k1 = cmd == "center" ? "v" : "tilt_deg";
    std::vector<double> values;
    for (const std::string& a : rest) {
      if (cmd == "center" && a == "--wait") {
        req["wait"] = true;
        continue;
      }
      auto d = ParseNumber(a);
      if (!d || values.size() == 2) {
        std::fprintf(stderr, "ptzctl %s: unexpected argument '%s'\n", cmd.c_str(), a.c_str());
        return kUsage;
      }
      values.push_back(*d);
    }
    if (values.size() != 2) {
      std::fprintf(stderr, "ptzctl %s: needs %s\n", cmd.c_str(), cmd == "center" ? "U V" : "PAN TILT");
      return kUsage;
    }
    req[k0] = values[0];
    req[k1] = values[1];
    if (req.value("wait", false)) opt.timeout_ms = std::max(opt.timeout_ms, 120000);
  } else if (cmd == "recalibrate") {
    json zooms = json::array();
    for (size_t k = 0; k < rest.size(); ++k) {
      if (rest[k] == "--wait") opt.wait = true;
      else if (rest[k] == "--cancel-on-interrupt") opt.cancel_on_interrupt = true;
      else if (rest[k] == "--zoom") {
        auto v = need_value(k, "--zoom");
        auto d = v ? ParseNumber(*v) : std::nullopt;
        if (!d) return kUsage;
        zooms.push_back(*d);
      } else {
        std::fprintf(stderr, "ptzctl recalibrate: unknown argument %s\n", rest[k].c_str());
        return kUsage;
      }
    }
    if (!zooms.empty()) req["zooms"] = zooms;
    if (opt.cancel_on_interrupt && !opt.wait) {
      std::fprintf(stderr, "ptzctl recalibrate: --cancel-on-interrupt goes with --wait\n");
      return kUsage;
    }
  } else if (cmd == "cancel") {
    if (rest.size() > 1) return kUsage;
    if (rest.size() == 1) {
      auto d = ParseNumber(rest[0]);
      if (!d || *d != std::floor(*d)) {
        std::fprintf(stderr, "ptzctl cancel: JOB must be a job number\n");
        return kUsage;
      }
      req["job"] = static_cast<int64_t>(*d);
    }
  } else if (cmd == "calibration") {
    for (size_t k = 0; k < rest.size(); ++k) {
      if (rest[k] == "--zoom") { if (!number_arg(k, "--zoom", "zoom")) return kUsage; }
      else if (rest[k] == "--zoom-raw") { if (!number_arg(k, "--zoom-raw", "zoom_raw")) return kUsage; }
      else if (rest[k] == "--history") {
        auto v = need_value(k, "--history");
        auto d = v ? ParseNumber(*v) : std::nullopt;
        if (!d || *d < 1 || *d != std::floor(*d)) return kUsage;
        req["history"] = static_cast<int64_t>(*d);
      } else {
        std::fprintf(stderr, "ptzctl calibration: unknown argument %s\n", rest[k].c_str());
        return kUsage;
      }
    }
  } else if (cmd == "export") {
    for (size_t k = 0; k < rest.size(); ++k) {
      if (rest[k] == "--format") {
        auto v = need_value(k, "--format");
        if (!v) return kUsage;
        req["format"] = *v;
      } else if (rest[k] == "--zoom-raw") {
        if (!number_arg(k, "--zoom-raw", "zoom_raw")) return kUsage;
      } else if (rest[k] == "-o" || rest[k] == "--output") {
        auto v = need_value(k, "-o");
        if (!v) return kUsage;
        opt.output = *v;
      } else {
        std::fprintf(stderr, "ptzctl export: unknown argument %s\n", rest[k].c_str());
        return kUsage;
      }
    }
  } else if (cmd == "subscribe") {
    if (rest.empty()) {
      std::fprintf(stderr, "ptzctl subscribe: name at least one of position progress calibration drift\n");
      return kUsage;
    }
    req["events"] = rest;
    subscribe_events = rest;
  } else if (cmd == "log-level") {
    if (rest.empty()) return kUsage;
    req["level"] = rest[0];
    for (size_t k = 1; k < rest.size(); ++k) {
      if (rest[k] == "--category") {
        auto v = need_value(k, "--category");
        if (!v) return kUsage;
        req["category"] = *v;
      } else {
        return kUsage;
      }
    }
  } else {
    std::fprintf(stderr, "ptzctl: unknown command '%s'\n", cmd.c_str());
    PrintUsage();
    return kUsage;
  }

  Connection conn;
  std::string err;
  if (!conn.Connect(opt.socket_path, &err)) {
    std::fprintf(stderr, "ptzctl: %s\n", err.c_str());
    return kNoDaemon;
  }
  const int64_t deadline = NowMs() + opt.timeout_ms;
  auto version = conn.Next(deadline);
  if (!version || version->value("class", "") != "VERSION") {
    std::fprintf(stderr, "ptzctl: no VERSION greeting from the daemon\n");
    return conn.eof() ? kNoDaemon : kTimedOut;
  }
  if (version->value("proto_major", 0) != ptzcal::daemon::kProtoMajor) {
    std::fprintf(stderr, "ptzctl: daemon speaks protocol %d, this ptzctl %d\n", version->value("proto_major", 0),
                 ptzcal::daemon::kProtoMajor);
    return kDaemonError;
  }
  if (!conn.Send(req.dump() + "\n")) {
    std::fprintf(stderr, "ptzctl: cannot send the request\n");
    return kNoDaemon;
  }
  const bool tty = isatty(STDERR_FILENO);
  int64_t job_id = -1;
  bool cancel_sent = false;
  if (cmd == "recalibrate" && opt.wait) CatchInterrupt();
  for (;;) {
    // With --wait or subscribe, events keep coming: no overall deadline once the reply is in.
    const int64_t dl = (job_id >= 0 || (!subscribe_events.empty() && job_id == -2)) ? NowMs() + 24LL * 3600 * 1000 : deadline;
    auto msg = conn.Next(dl);
    if (!msg && g_interrupted) {
      g_interrupted = 0;
      if (tty && !opt.json_out) std::fprintf(stderr, "\n");
      if (job_id < 0) {
        std::fprintf(stderr, "ptzctl: interrupted before the daemon answered; `ptzctl status` shows whether a job started\n");
        return kInterrupted;
      }
      const long long job = static_cast<long long>(job_id);
      if (!opt.cancel_on_interrupt || cancel_sent) {
        std::fprintf(stderr,
                     "ptzctl: interrupted; job %lld goes on in ptzcald (follow it with `ptzctl subscribe progress`, "
                     "cancel it with `ptzctl cancel %lld`)\n",
                     job, job);
        return kInterrupted;
      }
      // Cancel, then wait for the job's end as before; a second Ctrl-C stops waiting.
      std::fprintf(stderr, "ptzctl: interrupted; cancelling job %lld (Ctrl-C again to stop waiting)\n", job);
      if (!conn.Send(json{{"id", 2}, {"command", "cancel"}, {"job", job_id}}.dump() + "\n")) {
        std::fprintf(stderr, "ptzctl: cannot send the cancel request; job %lld goes on\n", job);
        return kNoDaemon;
      }
      cancel_sent = true;
      continue;
    }
    if (!msg) {
      if (tty && opt.wait) std::fprintf(stderr, "\n");
      std::fprintf(stderr, "ptzctl: %s\n", conn.eof() ? "the daemon closed the connection" : "timed out waiting for the daemon");
      return conn.eof() ? kNoDaemon : kTimedOut;
    }
    const std::string cls = msg->value("class", "");
    if (msg->contains("id") && (*msg)["id"] == 2) {
      // The answer to our cancel: the JOB event that follows says how the job ended.
      if (cls == "ERROR")
        std::fprintf(stderr, "ptzctl: cancel: %s: %s\n", msg->value("code", "error").c_str(), msg->value("message", "").c_str());
      continue;
    }
    if (cls == "ERROR" && (!msg->contains("id") || (*msg)["id"] == 1)) {
      if (opt.json_out) std::printf("%s\n", msg->dump().c_str());
      std::fprintf(stderr, "ptzctl: %s: %s\n", msg->value("code", "error").c_str(), msg->value("message", "").c_str());
      return ExitCodeFor(*msg);
    }
    if (cls == "REPLY" && msg->contains("id") && (*msg)["id"] == 1) {
      if (cmd == "recalibrate" && opt.wait) {
        job_id = msg->value("job", 0LL);
        if (opt.json_out) std::printf("%s\n", msg->dump().c_str());
        else if (!tty) std::printf("job %lld started\n", static_cast<long long>(job_id));
        continue;
      }
      if (cmd == "subscribe") {
        job_id = -2;
        continue;
      }
      // The Prometheus text as it is, for a pipe into promtool or a file (docs/telemetry.md).
      if (cmd == "metrics" && !opt.json_out && msg->contains("content") && (*msg)["content"].is_string()) {
        const std::string content = (*msg)["content"].get<std::string>();
        std::fwrite(content.data(), 1, content.size(), stdout);
        return kOk;
      }
      if (cmd == "export" && msg->contains("content")) {
        const std::string content = (*msg)["content"].get<std::string>();
        if (!opt.output.empty()) {
          const std::string tmp = opt.output + ".tmp";
          std::ofstream f(tmp, std::ios::binary);
          f << content;
          f.flush();
          if (!f || std::rename(tmp.c_str(), opt.output.c_str()) != 0) {
            std::fprintf(stderr, "ptzctl: cannot write %s\n", opt.output.c_str());
            return kDaemonError;
          }
        } else if (!opt.json_out) {
          std::fwrite(content.data(), 1, content.size(), stdout);
        }
        if (opt.json_out) std::printf("%s\n", msg->dump().c_str());
        return kOk;
      }
      if (opt.json_out) std::printf("%s\n", msg->dump().c_str());
      else PrintTable(*msg);
      return kOk;
    }
    if (cls == "PROGRESS" && job_id >= 0 && msg->value("job", -1LL) == job_id) {
      if (opt.json_out) std::printf("%s\n", msg->dump().c_str());
      else ShowProgress(*msg, tty);
      continue;
    }
    if (cls == "JOB" && job_id >= 0 && msg->value("job", -1LL) == job_id) {
      const std::string state = msg->value("state", "");
      if (state == "running") continue;
      if (tty && !opt.json_out) std::fprintf(stderr, "\n");
      if (opt.json_out) std::printf("%s\n", msg->dump().c_str());
      else if (state == "done") std::printf("job %lld done: calibration %lld committed\n", static_cast<long long>(job_id),
                                            static_cast<long long>(msg->value("sequence", 0LL)));
      else std::printf("job %lld %s: %s\n", static_cast<long long>(job_id), state.c_str(), msg->value("error", "").c_str());
      std::fflush(stdout);
      return state == "done" ? kOk : state == "cancelled" ? kJobCancelled : kJobFailed;
    }
    if (job_id == -2) {
      std::printf("%s\n", msg->dump().c_str());
      std::fflush(stdout);
    }
  }
}
