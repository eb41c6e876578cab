// Progress of a long `ptzcal` run on stderr: on a terminal, one line redrawn in place once the run
// has taken a second (stage, frame or pair, elapsed time), erased at the end; elsewhere, plain
// lines, one per stage; nothing at all when off (--quiet).
#pragma once

#include <chrono>
#include <mutex>
#include <string>

namespace ptzcal::tools {

class ProgressDisplay {
 public:
  enum class Mode { kOff, kAuto, kLines };
  // kAuto: a redrawn line when stderr is a terminal, plain lines otherwise.
  explicit ProgressDisplay(Mode mode);
  ~ProgressDisplay();
  ProgressDisplay(const ProgressDisplay&) = delete;
  ProgressDisplay& operator=(const ProgressDisplay&) = delete;

  // stage: "features" (step counts frames), "match" (pairs), "solve"; thread-safe.
  void Update(const std::string& stage, int step, int total);
  // Erases the redrawn line (idempotent).
  void Finish();

 private:
  bool terminal_ = false;
  bool off_ = false;
  bool drawn_ = false;
  std::string last_stage_;
  std::chrono::steady_clock::time_point start_;
  std::mutex mutex_;
};

}  // namespace ptzcal::tools
