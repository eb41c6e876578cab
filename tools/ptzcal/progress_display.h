// Progress of a long `ptzcal` run on stderr: on a terminal, one line redrawn in place once the run
// has taken a second (stage, frame or pair, elapsed time), kept current by a ticker while a long
// step (the bundle) runs without reporting, erased at the end; elsewhere, plain lines, one per
// stage; nothing at all when off (--quiet).
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <mutex>
#include <string>
#include <thread>

namespace ptzcal::tools {

class ProgressDisplay {
 public:
  enum class Mode { kOff, kAuto, kLines };
  // kAuto: a redrawn line when stderr is a terminal, plain lines otherwise.
  explicit ProgressDisplay(Mode mode);
  // The same on `out`, a terminal when isatty(fd); the redrawn line appears after `delay`
  // (tests use a shorter one).
  ProgressDisplay(Mode mode, std::FILE* out, int fd, std::chrono::milliseconds delay);
  ~ProgressDisplay();
  ProgressDisplay(const ProgressDisplay&) = delete;
  ProgressDisplay& operator=(const ProgressDisplay&) = delete;

  // stage: "features" (step counts frames), "match" and "overlaps" (pairs), "solve"; thread-safe.
  void Update(const std::string& stage, int step, int total);
  // Erases the redrawn line and stops the ticker (idempotent).
  void Finish();

 private:
  void DrawLocked();
  void Tick();

  std::FILE* out_ = stderr;
  bool terminal_ = false;
  bool off_ = false;
  bool drawn_ = false;
  bool finished_ = false;
  bool have_state_ = false;
  std::string stage_, last_stage_;
  int step_ = 0, total_ = 0;
  std::chrono::milliseconds delay_{1000};
  std::chrono::steady_clock::time_point start_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::thread ticker_;
};

}  // namespace ptzcal::tools
