// A stand-in for journald's native socket, for tests of what ptzcald sends to the journal.
// libsystemd's sd_journal_send() writes to the fixed path /run/systemd/journal/socket, so the
// fake runs in a child process with a private mount namespace in which a tmpfs covers
// /run/systemd/journal: the real journal (if any) never sees the test's messages, and nothing of
// the host changes. Needs CAP_SYS_ADMIN (root, as CI runs); FakeJournalAvailable() says whether
// it can be set up here, so that a test can skip rather than fail.
//
// The datagrams are parsed as journald reads them (systemd's "Native Journal Protocol"):
// "KEY=value\n" per field, or "KEY\n" + 64-bit little-endian length + value + "\n" for a value
// that holds a newline. Large entries sent through a memfd (SCM_RIGHTS) are read too.
#pragma once

#include <sched.h>
#include <sys/mount.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace ptzcal::testing {

using JournalEntry = std::map<std::string, std::string>;

// Parses one native-protocol datagram; nullopt when it is malformed.
inline std::optional<JournalEntry> ParseJournalDatagram(const std::string& d) {
  JournalEntry e;
  size_t pos = 0;
  while (pos < d.size()) {
    size_t nl = d.find('\n', pos);
    if (nl == std::string::npos) return std::nullopt;
    std::string line = d.substr(pos, nl - pos);
    size_t eq = line.find('=');
    if (eq != std::string::npos) {
      e[line.substr(0, eq)] = line.substr(eq + 1);
      pos = nl + 1;
      continue;
    }
    // Binary-safe form: KEY\n <le64 size> <value> \n
    if (nl + 1 + 8 > d.size()) return std::nullopt;
    uint64_t size = 0;
    for (int i = 7; i >= 0; --i) size = (size << 8) | static_cast<unsigned char>(d[nl + 1 + static_cast<size_t>(i)]);
    size_t start = nl + 1 + 8;
    if (start + size + 1 > d.size() || d[start + size] != '\n') return std::nullopt;
    e[line] = d.substr(start, size);
    pos = start + size + 1;
  }
  return e;
}

// Runs `log` in a child process whose /run/systemd/journal is a private tmpfs with a datagram
// socket bound at /run/systemd/journal/socket, then collects what arrived there. Returns the
// entries, or an error message (including "unavailable: ..." when the namespace cannot be made).
struct FakeJournalResult {
  std::vector<JournalEntry> entries;
  std::string error;
};

inline FakeJournalResult RunWithFakeJournal(const std::function<void()>& log) {
  FakeJournalResult result;
  int pipe_fds[2];
  if (pipe(pipe_fds) != 0) return {{}, std::string("pipe: ") + std::strerror(errno)};
  pid_t pid = fork();
  if (pid < 0) return {{}, std::string("fork: ") + std::strerror(errno)};
  if (pid == 0) {
    close(pipe_fds[0]);
    const int out = pipe_fds[1];
    auto report = [&](const std::string& s) {
      uint32_t n = static_cast<uint32_t>(s.size());
      (void)!write(out, &n, sizeof n);
      (void)!write(out, s.data(), s.size());
    };
    auto die = [&](const std::string& why) {
      report("!" + why + ": " + std::strerror(errno));
      _exit(1);
    };
    if (unshare(CLONE_NEWNS) != 0) die("unavailable: unshare(CLONE_NEWNS)");
    if (mount(nullptr, "/", nullptr, MS_REC | MS_PRIVATE, nullptr) != 0) die("unavailable: make / private");
    // /run may lack systemd/ entirely (no systemd here): cover /run itself then.
    const char* dir = "/run/systemd/journal";
    struct stat st;
    if (stat(dir, &st) == 0) {
      if (mount("tmpfs", dir, "tmpfs", 0, "mode=0755") != 0) die("unavailable: tmpfs on /run/systemd/journal");
    } else {
      if (mount("tmpfs", "/run", "tmpfs", 0, "mode=0755") != 0) die("unavailable: tmpfs on /run");
      if (mkdir("/run/systemd", 0755) != 0 || mkdir(dir, 0755) != 0) die("mkdir /run/systemd/journal");
    }
    int sock = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (sock < 0) die("socket");
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::strncpy(addr.sun_path, "/run/systemd/journal/socket", sizeof addr.sun_path - 1);
    if (bind(sock, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) die("bind");
    log();
    // Drain whatever arrived (the sender writes synchronously, so it is all queued now).
    for (;;) {
      char buf[65536];
      char control[CMSG_SPACE(sizeof(int))];
      iovec iov{buf, sizeof buf};
      msghdr msg{};
      msg.msg_iov = &iov;
      msg.msg_iovlen = 1;
      msg.msg_control = control;
      msg.msg_controllen = sizeof control;
      ssize_t n = recvmsg(sock, &msg, MSG_DONTWAIT);
      if (n < 0) break;
      std::string datagram(buf, static_cast<size_t>(n));
      // An entry too large for a datagram comes as a memfd.
      for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c; c = CMSG_NXTHDR(&msg, c)) {
        if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_RIGHTS) {
          int fd;
          std::memcpy(&fd, CMSG_DATA(c), sizeof fd);
          datagram.clear();
          char chunk[65536];
          ssize_t r;
          lseek(fd, 0, SEEK_SET);
          while ((r = read(fd, chunk, sizeof chunk)) > 0) datagram.append(chunk, static_cast<size_t>(r));
          close(fd);
        }
      }
      report(datagram);
    }
    _exit(0);
  }
  close(pipe_fds[1]);
  std::vector<std::string> datagrams;
  for (;;) {
    uint32_t n;
    if (read(pipe_fds[0], &n, sizeof n) != sizeof n) break;
    std::string s(n, '\0');
    size_t got = 0;
    while (got < n) {
      ssize_t r = read(pipe_fds[0], s.data() + got, n - got);
      if (r <= 0) break;
      got += static_cast<size_t>(r);
    }
    datagrams.push_back(std::move(s));
  }
  close(pipe_fds[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  for (const auto& d : datagrams) {
    if (!d.empty() && d[0] == '!') {
      result.error = d.substr(1);
      return result;
    }
    auto e = ParseJournalDatagram(d);
    if (!e) {
      result.error = "malformed datagram";
      return result;
    }
    result.entries.push_back(std::move(*e));
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) result.error = "child failed";
  return result;
}

}  // namespace ptzcal::testing
