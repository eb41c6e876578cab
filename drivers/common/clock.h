// The clock the drivers and the daemon read, sleep and wait on. It is injected (MockPtz, the serial
// port, the Pelco-D and VISCA drivers, the CAN port, CANopen and CiA 402 all take one), so that a
// test of a long timeout runs on simulated time (FakeClock) and takes no wall time, while the same
// code waits on the real monotonic clock (MonotonicClock()) in service.
//
// Deadlines are TimePoints on one clock: clock.After(ms), clock.MsUntil(deadline). A wait on a file
// descriptor goes through PollUntil, which on simulated time polls without blocking and, when
// nothing is ready, moves the clock to the deadline: exactly the time the real wait would have
// taken.
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <mutex>

namespace ptzcal::drivers {

// A point on a Clock's time line (nanoseconds since its epoch), compared only with points of the
// same clock.
using TimePoint = std::chrono::time_point<std::chrono::steady_clock, std::chrono::nanoseconds>;

class Clock {
 public:
  virtual ~Clock() = default;
  virtual int64_t NowNs() const = 0;  // monotonic
  virtual void SleepForNs(int64_t ns) = 0;
  // True for simulated time: waits do not block (PollUntil).
  virtual bool simulated() const { return false; }

  int64_t NowMs() const { return NowNs() / 1000000; }
  TimePoint Now() const { return TimePoint(std::chrono::nanoseconds(NowNs())); }
  TimePoint After(int64_t ms) const { return Now() + std::chrono::milliseconds(std::max<int64_t>(0, ms)); }
  // Whole milliseconds left until `deadline`, rounded up, never negative.
  int MsUntil(TimePoint deadline) const {
    const int64_t ns = (deadline - Now()).count();
    if (ns <= 0) return 0;
    return static_cast<int>(std::min<int64_t>((ns + 999999) / 1000000, 1 << 30));
  }
  void SleepForMs(int64_t ms) { SleepForNs(ms * 1000000); }
};

// CLOCK_MONOTONIC and nanosleep.
Clock& MonotonicClock();

// Simulated time: SleepForNs advances the clock at once. Thread-safe.
class FakeClock final : public Clock {
 public:
  explicit FakeClock(int64_t start_ns = 0) : now_ns_(start_ns) {}
  int64_t NowNs() const override {
    std::lock_guard lock(mutex_);
    return now_ns_;
  }
  void SleepForNs(int64_t ns) override { Advance(ns); }
  bool simulated() const override { return true; }
  void Advance(int64_t ns) {
    std::lock_guard lock(mutex_);
    if (ns > 0) now_ns_ += ns;
  }

 private:
  mutable std::mutex mutex_;
  int64_t now_ns_;
};

// Runs `poll_ms(timeout_ms)`, a poll(2)-like call (> 0: ready, 0: nothing before the timeout,
// < 0: -errno), bounded by `deadline` on `clock`. On simulated time it polls with timeout 0 and,
// when nothing is ready, advances the clock to the deadline.
template <typename PollFn>
int PollUntil(Clock& clock, TimePoint deadline, PollFn&& poll_ms) {
  if (!clock.simulated()) return poll_ms(clock.MsUntil(deadline));
  const int r = poll_ms(0);
  if (r == 0) clock.SleepForNs(std::max<int64_t>(0, (deadline - clock.Now()).count()));
  return r;
}

}  // namespace ptzcal::drivers
