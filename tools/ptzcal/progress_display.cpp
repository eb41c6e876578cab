#include "tools/ptzcal/progress_display.h"

#include <unistd.h>

namespace ptzcal::tools {
namespace {

const char* UnitOf(const std::string& stage) {
  if (stage == "features") return "frame";
  if (stage == "match" || stage == "overlaps") return "pair";
  return "step";
}

constexpr std::chrono::milliseconds kTickPeriod{200};

}  // namespace

ProgressDisplay::ProgressDisplay(Mode mode) : ProgressDisplay(mode, stderr, STDERR_FILENO, std::chrono::milliseconds(1000)) {}

ProgressDisplay::ProgressDisplay(Mode mode, std::FILE* out, int fd, std::chrono::milliseconds delay)
    : out_(out), delay_(delay), start_(std::chrono::steady_clock::now()) {
  off_ = mode == Mode::kOff;
  terminal_ = mode == Mode::kAuto && ::isatty(fd) == 1;
  // A step can run for seconds without a report (the bundle): the ticker keeps the elapsed time
  // moving, and shows the line at all when the first report came before the delay.
  if (terminal_) ticker_ = std::thread([this] { Tick(); });
}

ProgressDisplay::~ProgressDisplay() { Finish(); }

void ProgressDisplay::DrawLocked() {
  const double elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  if (!have_state_ || elapsed_s * 1000.0 < static_cast<double>(delay_.count())) return;
  std::fprintf(out_, "\r\033[Kptzcal: %s: %s %d/%d (%.1f s)", stage_.c_str(), UnitOf(stage_), step_, total_, elapsed_s);
  std::fflush(out_);
  drawn_ = true;
}

void ProgressDisplay::Tick() {
  std::unique_lock lock(mutex_);
  while (!finished_) {
    wake_.wait_for(lock, kTickPeriod);
    if (!finished_) DrawLocked();
  }
}

void ProgressDisplay::Update(const std::string& stage, int step, int total) {
  if (off_) return;
  std::lock_guard lock(mutex_);
  if (finished_) return;
  if (terminal_) {
    stage_ = stage, step_ = step, total_ = total, have_state_ = true;
    DrawLocked();
    return;
  }
  if (stage == last_stage_) return;
  last_stage_ = stage;
  const double elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  std::fprintf(out_, "ptzcal: %s (%d %ss) at %.1f s\n", stage.c_str(), total, UnitOf(stage), elapsed_s);
  std::fflush(out_);
}

void ProgressDisplay::Finish() {
  {
    std::lock_guard lock(mutex_);
    if (finished_) return;
    finished_ = true;
    if (drawn_) {
      std::fputs("\r\033[K", out_);
      std::fflush(out_);
      drawn_ = false;
    }
  }
  wake_.notify_all();
  if (ticker_.joinable()) ticker_.join();
}

}  // namespace ptzcal::tools
