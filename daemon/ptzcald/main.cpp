// ptzcald: the PTZ calibration daemon. Owns the PTZ head and the camera, serves the protocol of
// docs/protocol.md on a Unix socket, recalibrates on demand and when the monitor sees drift.
// Runs in the foreground (systemd Type=notify); docs/config.md describes its configuration.
#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <cstdio>
#include <string>
#include <vector>

#include "daemon/core/config.h"
#include "daemon/core/log.h"
#include "daemon/ptzcald/calibration_store.h"
#include "daemon/ptzcald/hardware.h"
#include "daemon/ptzcald/journal_sink.h"
#include "daemon/ptzcald/server.h"
#include "ptzcal_version.h"

namespace {

PTZCAL_LOG_CATEGORY(kLog, "Main");

constexpr const char* kRelease = PTZCAL_VERSION_STRING;

void Usage() {
  std::fprintf(stderr,
               "usage: ptzcald [--config FILE] [--socket PATH] [--state-dir DIR] [--log-levels SPEC]\n"
               "               [--check-config] [--version]\n"
               "  --config FILE      TOML configuration (default: none, the mock camera)\n"
               "  --socket PATH      override [daemon] socket\n"
               "  --state-dir DIR    override [daemon] state_directory\n"
               "  --log-levels SPEC  e.g. 'Server:debug,*:info' (also PTZCAL_LOG_LEVELS)\n"
               "  --check-config     validate the configuration and exit\n");
}

}  // namespace

// The whole daemon but for its devices' system calls, which `context` may replace with fakes
// (tests/integration/daemon/ptzcald_fakes.cpp runs the daemon on the CAN and V4L2 fakes).
int PtzcaldMain(int argc, char** argv, const ptzcal::daemon::HardwareContext& context) {
  using namespace ptzcal::daemon;
  std::vector<std::string> args(argv + 1, argv + argc);
  std::string config_path, socket_path, state_dir, log_levels;
  bool check_only = false;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&](std::string* out) {
      if (i + 1 >= args.size()) {
        std::fprintf(stderr, "ptzcald: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      *out = args[++i];
    };
    if (a == "--config") value(&config_path);
    else if (a == "--socket") value(&socket_path);
    else if (a == "--state-dir") value(&state_dir);
    else if (a == "--log-levels") value(&log_levels);
    else if (a == "--check-config") check_only = true;
    else if (a == "--foreground") continue;  // always in the foreground
    else if (a == "--version") {
      std::printf("ptzcald %s (protocol %d.%d)\n", kRelease, kProtoMajor, kProtoMinor);
      return 0;
    } else if (a == "--help" || a == "-h") {
      Usage();
      return 0;
    } else {
      std::fprintf(stderr, "ptzcald: unknown argument '%s'\n", a.c_str());
      Usage();
      return 2;
    }
  }
  // SIGTERM, SIGINT and SIGHUP are read from a signalfd by the event loop, so they must be blocked
  // in every thread: block them before any thread exists (the simulated cameras and the device
  // thread inherit the mask).
  const sigset_t mask = ShutdownSignals();
  pthread_sigmask(SIG_BLOCK, &mask, nullptr);

  // Severity words on a terminal, "<N>" prefixes for journald.
  SetLogPriorityPrefix(!isatty(STDERR_FILENO));
  // Under systemd, messages go to the journal with their fields (docs/telemetry.md); the sink
  // lives as long as the process.
  static JournalSink journal_sink("ptzcald");
  if (StderrIsJournal()) SetLogSink(&journal_sink);

  auto config = config_path.empty() ? ParseConfig("", "(defaults)") : LoadConfig(config_path);
  if (!config) {
    std::fprintf(stderr, "ptzcald: %s\n", config.error().c_str());
    return 2;
  }
  if (!socket_path.empty()) config->daemon.socket_path = socket_path;
  if (!state_dir.empty()) config->daemon.state_directory = state_dir;
  if (!log_levels.empty()) config->daemon.log_levels = log_levels;
  std::string err;
  if (!ApplyLogLevels(config->daemon.log_levels, &err)) {
    std::fprintf(stderr, "ptzcald: daemon.log_levels: %s\n", err.c_str());
    return 2;
  }
  if (check_only) {
    // Everything start-up does but opening devices and the state directory: ParseConfig has
    // checked every key against the driver table and the rules between sections; building the
    // hardware (which never opens a device) shows a configuration start-up would still refuse.
    auto hw = MakeHardware(*config, context);
    if (!hw) {
      std::fprintf(stderr, "ptzcald: %s: %s\n", config_path.empty() ? "(defaults)" : config_path.c_str(),
                   hw.error().ToString().c_str());
      return 2;
    }
    std::printf("configuration ok\n");
    return 0;
  }

  auto store = CalibrationStore::Open(config->daemon.state_directory);
  if (!store) {
    PTZCAL_LOG(kLog, kError) << store.error().message;
    return 1;
  }
  auto hw = MakeHardware(*config, context);
  if (!hw) {
    PTZCAL_LOG(kLog, kError) << hw.error().ToString();
    return 1;
  }
  ServerOptions options;
  options.config = *config;
  options.config_path = config_path;
  options.release = kRelease;
  Server server(std::move(options), std::move(hw->worker), std::move(*store), MakeModuleSolver());
  return server.Run();
}

#ifndef PTZCALD_NO_MAIN
int main(int argc, char** argv) { return PtzcaldMain(argc, argv, ptzcal::daemon::HardwareContext{}); }
#endif
