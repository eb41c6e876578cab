#include "drivers/common/clock.h"

#include <time.h>

namespace ptzcal::drivers {
namespace {

class PosixMonotonicClock final : public Clock {
 public:
  int64_t NowNs() const override {
    timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
  }
  void SleepForNs(int64_t ns) override {
    if (ns <= 0) return;
    timespec ts{static_cast<time_t>(ns / 1000000000), static_cast<long>(ns % 1000000000)};
    while (nanosleep(&ts, &ts) != 0) {
    }
  }
};

}  // namespace

Clock& MonotonicClock() {
  static PosixMonotonicClock clock;
  return clock;
}

}  // namespace ptzcal::drivers
