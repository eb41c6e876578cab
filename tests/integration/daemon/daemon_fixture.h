// Runs the real ptzcald binary for a test, as gpsfake runs gpsd: in the foreground, with its own
// socket and state directory in a temporary folder, readiness awaited by connecting (never a fixed
// sleep), and a raw JSON-lines client to talk to it.
#pragma once

#include <sys/types.h>

#include <nlohmann/json.hpp>

#include <optional>
#include <string>
#include <vector>

namespace ptzcal::testing {

class JsonClient {
 public:
  JsonClient() = default;
  ~JsonClient();
  JsonClient(const JsonClient&) = delete;
  JsonClient& operator=(const JsonClient&) = delete;
  JsonClient(JsonClient&& o) noexcept;

  bool Connect(const std::string& socket_path, int timeout_ms = 5000);
  bool SendRaw(const std::string& bytes);
  bool Send(const nlohmann::json& request) { return SendRaw(request.dump() + "\n"); }
  void ShutdownWrite();
  void Close();
  // Next JSON line within timeout_ms; nullopt on timeout or EOF.
  std::optional<nlohmann::json> Next(int timeout_ms = 5000);
  // Sends {"id": id, "command": ...} and returns the REPLY or ERROR carrying that id, skipping
  // events.
  std::optional<nlohmann::json> Call(nlohmann::json request, int timeout_ms = 10000);
  int fd() const { return fd_; }
  const nlohmann::json& greeting() const { return greeting_; }

 private:
  int fd_ = -1;
  std::string buf_;
  nlohmann::json greeting_;
  int next_id_ = 1000;
};

class DaemonProcess {
 public:
  // extra_toml is appended to a configuration that puts socket and state in `dir`. `binary` is the
  // daemon to run (PtzcaldPath() when empty; PtzcaldFakesPath() for the one on device fakes).
  DaemonProcess(std::string dir, std::string extra_toml = "", std::string binary = "");
  ~DaemonProcess();

  bool Start(int ready_timeout_ms = 10000);
  void Kill(int sig);  // and reap
  bool Stop(int timeout_ms = 5000);  // SIGTERM, wait
  pid_t pid() const { return pid_; }
  const std::string& socket_path() const { return socket_; }
  const std::string& state_dir() const { return state_; }
  const std::string& dir() const { return dir_; }
  std::string log() const;

  long RssKb() const;    // from /proc/PID/status
  int OpenFds() const;   // entries of /proc/PID/fd

 private:
  std::string dir_, socket_, state_, config_, log_, binary_;
  pid_t pid_ = -1;
};

std::string MakeTempDir(const std::string& prefix);
std::string PtzcaldPath();
std::string PtzcaldFakesPath();  // tests/integration/daemon/ptzcald_fakes.cpp
std::string PtzctlPath();

// Runs ptzctl with args (socket set), returns exit code; stdout in *out.
int RunPtzctl(const std::string& socket, const std::vector<std::string>& args, std::string* out, int timeout_s = 120);

}  // namespace ptzcal::testing
