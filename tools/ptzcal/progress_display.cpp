#include "tools/ptzcal/progress_display.h"

#include <unistd.h>

#include <cstdio>

namespace ptzcal::tools {
namespace {

const char* UnitOf(const std::string& stage) {
  if (stage == "features") return "frame";
  if (stage == "match") return "pair";
  return "step";
}

}  // namespace

ProgressDisplay::ProgressDisplay(Mode mode) : start_(std::chrono::steady_clock::now()) {
  off_ = mode == Mode::kOff;
  terminal_ = mode == Mode::kAuto && ::isatty(STDERR_FILENO) == 1;
}

ProgressDisplay::~ProgressDisplay() { Finish(); }

void ProgressDisplay::Update(const std::string& stage, int step, int total) {
  if (off_) return;
  std::lock_guard lock(mutex_);
  const double elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  if (terminal_) {
    // Short runs stay silent: the line appears only once the run has taken a second.
    if (elapsed_s < 1.0) return;
    std::fprintf(stderr, "\r\033[Kptzcal: %s: %s %d/%d (%.1f s)", stage.c_str(), UnitOf(stage), step, total, elapsed_s);
    std::fflush(stderr);
    drawn_ = true;
    return;
  }
  if (stage == last_stage_) return;
  last_stage_ = stage;
  std::fprintf(stderr, "ptzcal: %s (%d %ss) at %.1f s\n", stage.c_str(), total, UnitOf(stage), elapsed_s);
}

void ProgressDisplay::Finish() {
  std::lock_guard lock(mutex_);
  if (drawn_) {
    std::fputs("\r\033[K", stderr);
    std::fflush(stderr);
    drawn_ = false;
  }
}

}  // namespace ptzcal::tools
