// A clock that drivers and the daemon read and sleep on, so that tests of motion models and
// timeouts can run on simulated time instead of waiting (an injectable clock, as issue 7 asks).
#pragma once

#include <cstdint>
#include <mutex>

namespace ptzcal::drivers {

class Clock {
 public:
  virtual ~Clock() = default;
  virtual int64_t NowNs() const = 0;  // monotonic
  virtual void SleepForNs(int64_t ns) = 0;
  int64_t NowMs() const { return NowNs() / 1000000; }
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
  void Advance(int64_t ns) {
    std::lock_guard lock(mutex_);
    if (ns > 0) now_ns_ += ns;
  }

 private:
  mutable std::mutex mutex_;
  int64_t now_ns_;
};

}  // namespace ptzcal::drivers
