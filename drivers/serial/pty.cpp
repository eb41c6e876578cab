#include "drivers/serial/pty.h"

#include <fcntl.h>
#include <pty.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>

namespace ptzcal::drivers {

Result<Pty> Pty::Create() {
  int master = -1;
  int slave = -1;
  char name[256] = {};
  if (::openpty(&master, &slave, name, nullptr, nullptr) != 0) return MakeError(Errc::kIo, "openpty", errno);
  Pty pty;
  pty.master_.reset(master);
  pty.slave_.reset(slave);
  pty.slave_path_ = name;
  termios tio{};
  if (::tcgetattr(slave, &tio) != 0) return MakeError(Errc::kIo, "tcgetattr on new pty", errno);
  cfmakeraw(&tio);
  if (::tcsetattr(slave, TCSANOW, &tio) != 0) return MakeError(Errc::kIo, "tcsetattr on new pty", errno);
  int flags = ::fcntl(master, F_GETFL);
  if (flags < 0 || ::fcntl(master, F_SETFL, flags | O_NONBLOCK) != 0) return MakeError(Errc::kIo, "fcntl", errno);
  ::fcntl(master, F_SETFD, FD_CLOEXEC);
  ::fcntl(slave, F_SETFD, FD_CLOEXEC);
  return pty;
}

void Pty::HangUp() {
  master_.reset();
  slave_.reset();
}

Result<void> PointSymlink(const std::string& link_path, const std::string& target) {
  std::string tmp = link_path + ".tmp" + std::to_string(::getpid());
  ::unlink(tmp.c_str());
  if (::symlink(target.c_str(), tmp.c_str()) != 0) return MakeError(Errc::kIo, "symlink " + tmp, errno);
  if (::rename(tmp.c_str(), link_path.c_str()) != 0) {
    int err = errno;
    ::unlink(tmp.c_str());
    return MakeError(Errc::kIo, "rename to " + link_path, err);
  }
  return {};
}

}  // namespace ptzcal::drivers
