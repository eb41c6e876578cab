#include "tests/integration/daemon/daemon_fixture.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace ptzcal::testing {
namespace {

int64_t NowMs() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000 + ts.tv_nsec / 1000000;
}

}  // namespace

std::string PtzcaldPath() { return std::string(PTZCAL_BINARY_DIR) + "/daemon/ptzcald/ptzcald"; }
std::string PtzcaldFakesPath() { return std::string(PTZCAL_BINARY_DIR) + "/tests/integration/daemon/ptzcald_fakes"; }
std::string PtzctlPath() { return std::string(PTZCAL_BINARY_DIR) + "/daemon/ptzctl/ptzctl"; }

std::string MakeTempDir(const std::string& prefix) {
  std::string t = (std::filesystem::temp_directory_path() / (prefix + "XXXXXX")).string();
  if (!mkdtemp(t.data())) return "";
  return t;
}

JsonClient::~JsonClient() { Close(); }

JsonClient::JsonClient(JsonClient&& o) noexcept
    : fd_(std::exchange(o.fd_, -1)), buf_(std::move(o.buf_)), greeting_(std::move(o.greeting_)), next_id_(o.next_id_) {}

void JsonClient::Close() {
  if (fd_ >= 0) close(fd_);
  fd_ = -1;
}

bool JsonClient::Connect(const std::string& socket_path, int timeout_ms) {
  const int64_t deadline = NowMs() + timeout_ms;
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, socket_path.c_str(), sizeof addr.sun_path - 1);
  for (;;) {
    Close();
    fd_ = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (connect(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0) break;
    if (NowMs() > deadline) {
      Close();
      return false;
    }
    usleep(10000);  // polling for the socket to appear, bounded by the deadline
  }
  auto v = Next(std::max<int64_t>(deadline - NowMs(), 100));
  if (!v || v->value("class", "") != "VERSION") return false;
  greeting_ = *v;
  return true;
}

bool JsonClient::SendRaw(const std::string& bytes) {
  size_t off = 0;
  while (off < bytes.size()) {
    const ssize_t n = send(fd_, bytes.data() + off, bytes.size() - off, MSG_NOSIGNAL);
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    off += static_cast<size_t>(n);
  }
  return true;
}

void JsonClient::ShutdownWrite() { shutdown(fd_, SHUT_WR); }

std::optional<nlohmann::json> JsonClient::Next(int timeout_ms) {
  const int64_t deadline = NowMs() + timeout_ms;
  for (;;) {
    const size_t nl = buf_.find('\n');
    if (nl != std::string::npos) {
      std::string line = buf_.substr(0, nl);
      buf_.erase(0, nl + 1);
      nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
      if (!j.is_discarded()) return j;
      continue;
    }
    const int64_t left = deadline - NowMs();
    if (left <= 0 || fd_ < 0) return std::nullopt;
    pollfd p{fd_, POLLIN, 0};
    if (poll(&p, 1, static_cast<int>(left)) <= 0) continue;
    char b[8192];
    const ssize_t n = recv(fd_, b, sizeof b, 0);
    if (n <= 0) return std::nullopt;
    buf_.append(b, static_cast<size_t>(n));
  }
}

std::optional<nlohmann::json> JsonClient::Call(nlohmann::json request, int timeout_ms) {
  const int id = next_id_++;
  request["id"] = id;
  if (!Send(request)) return std::nullopt;
  const int64_t deadline = NowMs() + timeout_ms;
  for (;;) {
    auto m = Next(static_cast<int>(std::max<int64_t>(deadline - NowMs(), 1)));
    if (!m) return std::nullopt;
    const std::string cls = m->value("class", "");
    if ((cls == "REPLY" || cls == "ERROR") && m->contains("id") && (*m)["id"] == id) return m;
  }
}

DaemonProcess::DaemonProcess(std::string dir, std::string extra_toml, std::string binary)
    : dir_(std::move(dir)), binary_(binary.empty() ? PtzcaldPath() : std::move(binary)) {
  socket_ = dir_ + "/ptzcald.sock";
  state_ = dir_ + "/state";
  config_ = dir_ + "/ptzcald.toml";
  log_ = dir_ + "/ptzcald.log";
  std::ofstream f(config_);
  f << "[daemon]\nsocket = \"" << socket_ << "\"\nstate_directory = \"" << state_ << "\"\n" << extra_toml << "\n";
}

DaemonProcess::~DaemonProcess() {
  if (pid_ > 0) Kill(SIGKILL);
}

bool DaemonProcess::Start(int ready_timeout_ms) {
  pid_ = fork();
  if (pid_ == 0) {
    const int fd = open(log_.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    dup2(fd, 2);
    dup2(fd, 1);
    execl(binary_.c_str(), "ptzcald", "--config", config_.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  JsonClient c;
  return c.Connect(socket_, ready_timeout_ms);
}

void DaemonProcess::Kill(int sig) {
  if (pid_ <= 0) return;
  kill(pid_, sig);
  int status;
  waitpid(pid_, &status, 0);
  pid_ = -1;
}

bool DaemonProcess::Stop(int timeout_ms) {
  if (pid_ <= 0) return true;
  kill(pid_, SIGTERM);
  const int64_t deadline = NowMs() + timeout_ms;
  int status;
  while (NowMs() < deadline) {
    if (waitpid(pid_, &status, WNOHANG) == pid_) {
      pid_ = -1;
      return WIFEXITED(status) && WEXITSTATUS(status) == 0;
    }
    usleep(10000);
  }
  Kill(SIGKILL);
  return false;
}

std::string DaemonProcess::log() const {
  std::ifstream f(log_);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

long DaemonProcess::RssKb() const {
  std::ifstream f("/proc/" + std::to_string(pid_) + "/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  return -1;
}

int DaemonProcess::OpenFds() const {
  int n = 0;
  std::error_code ec;
  for (auto it = std::filesystem::directory_iterator("/proc/" + std::to_string(pid_) + "/fd", ec);
       it != std::filesystem::directory_iterator(); ++it)
    ++n;
  return n;
}

int RunPtzctl(const std::string& socket, const std::vector<std::string>& args, std::string* out, int timeout_s) {
  int pipefd[2];
  if (pipe(pipefd) != 0) return -1;
  const pid_t pid = fork();
  if (pid == 0) {
    dup2(pipefd[1], 1);
    close(pipefd[0]);
    std::vector<std::string> a{"ptzctl", "--socket", socket};
    a.insert(a.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& s : a) argv.push_back(s.data());
    argv.push_back(nullptr);
    alarm(static_cast<unsigned>(timeout_s));  // a hung client fails the test instead of hanging it
    execv(PtzctlPath().c_str(), argv.data());
    _exit(127);
  }
  close(pipefd[1]);
  std::string data;
  char b[4096];
  ssize_t n;
  while ((n = read(pipefd[0], b, sizeof b)) > 0) data.append(b, static_cast<size_t>(n));
  close(pipefd[0]);
  int status;
  waitpid(pid, &status, 0);
  if (out) *out = data;
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return WEXITSTATUS(status);
}

}  // namespace ptzcal::testing
