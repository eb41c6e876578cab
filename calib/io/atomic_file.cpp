#include "calib/io/atomic_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

namespace ptzcal::calib::io {
namespace {

std::unexpected<Error> IoError(const std::string& what, const std::string& path, int err) {
  return MakeError(Errc::kIo, what + " '" + path + "': " + std::strerror(err));
}

// Closes an fd on every path out of WriteFileAtomic.
class FdCloser {
 public:
  explicit FdCloser(int fd) : fd_(fd) {}
  FdCloser(const FdCloser&) = delete;
  FdCloser& operator=(const FdCloser&) = delete;
  ~FdCloser() {
    if (fd_ >= 0) ::close(fd_);
  }
  int Release() {
    const int fd = fd_;
    fd_ = -1;
    return fd;
  }

 private:
  int fd_;
};

}  // namespace

Result<void> WriteFileAtomic(const std::string& path, std::string_view contents) {
  if (path.empty()) return MakeError(Errc::kInvalidArgument, "empty output path");
  const std::filesystem::path target(path);
  const std::filesystem::path parent = target.parent_path();
  const std::string dir = parent.empty() ? std::string(".") : parent.string();

  std::string tmpl = path + ".tmp.XXXXXX";
  std::vector<char> name(tmpl.begin(), tmpl.end());
  name.push_back('\0');
  const int fd = ::mkstemp(name.data());
  if (fd < 0) return IoError("cannot create a temporary file beside", path, errno);
  const std::string tmp_path(name.data());
  FdCloser closer(fd);
  auto fail = [&](const std::string& what, int err) {
    ::unlink(tmp_path.c_str());
    return IoError(what, path, err);
  };

  // mkstemp creates 0600; results are ordinary files, so give them the usual umask'ed 0666.
  const mode_t mask = ::umask(0);
  ::umask(mask);
  if (::fchmod(fd, 0666 & ~mask) != 0) return fail("cannot set the mode of the temporary for", errno);

  size_t done = 0;
  while (done < contents.size()) {
    const ssize_t n = ::write(fd, contents.data() + done, contents.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      return fail("cannot write the temporary for", errno);
    }
    done += static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0) return fail("cannot fsync the temporary for", errno);
  if (::close(closer.Release()) != 0) return fail("cannot close the temporary for", errno);
  if (::rename(tmp_path.c_str(), path.c_str()) != 0) return fail("cannot rename the temporary onto", errno);

  const int dir_fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir_fd < 0) return IoError("cannot open the directory of", path, errno);
  FdCloser dir_closer(dir_fd);
  if (::fsync(dir_fd) != 0) return IoError("cannot fsync the directory of", path, errno);
  return {};
}

Result<std::string> ReadFile(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) return IoError("cannot read", path, EISDIR);
  std::ifstream in(path, std::ios::binary);
  if (!in) return IoError("cannot open", path, errno);
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) return IoError("cannot read", path, errno);
  return ss.str();
}

}  // namespace ptzcal::calib::io
