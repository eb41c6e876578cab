// The device thread: tasks run in order on one thread, and the camera streams only while frames
// are wanted (started at the first grab, stopped after kStreamIdleMs without device work).
#include "daemon/ptzcald/device_worker.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <thread>

namespace ptzcal::daemon {
namespace {

struct StreamLog {
  std::atomic<int> starts{0}, stops{0}, grabs{0};
  std::atomic<bool> streaming{false};
};

class CountingFrames final : public drivers::FrameSource {
 public:
  explicit CountingFrames(StreamLog* log) : log_(log) {}
  std::string Name() const override { return "counting"; }
  drivers::Result<void> Open() override {
    open_ = true;
    return {};
  }
  void Close() override { open_ = false; }
  bool IsOpen() const override { return open_; }
  drivers::Result<void> Start() override {
    ++log_->starts;
    log_->streaming = true;
    return {};
  }
  drivers::Result<void> Stop() override {
    ++log_->stops;
    log_->streaming = false;
    return {};
  }
  drivers::Result<drivers::Frame> Grab(int) override {
    if (!log_->streaming) return drivers::MakeError(drivers::Errc::kNotOpen, "not streaming");
    ++log_->grabs;
    drivers::Frame f;
    f.grey = drivers::Image::Make(4, 4, 1);
    std::fill(f.grey.pixels.begin(), f.grey.pixels.end(), uint8_t{7});
    return f;
  }
  int Width() const override { return 4; }
  int Height() const override { return 4; }
  drivers::FrameSourceStats Stats() const override { return {}; }

 private:
  StreamLog* log_;
  bool open_ = false;
};

TEST(DeviceWorker, TheCameraStreamsOnlyWhileFramesAreWanted) {
  StreamLog log;
  DeviceWorker worker(nullptr, std::make_unique<CountingFrames>(&log));
  worker.Start();
  auto opened = worker.Call([](Devices& d) {
    if (auto r = d.frames->Open(); !r) return r;
    return d.frames->Start();
  });
  ASSERT_TRUE(opened.get());
  EXPECT_EQ(log.starts, 0) << "streaming before anything asked for a frame";
  auto frame = worker.Call([](Devices& d) { return d.frames->Grab(100); }).get();
  ASSERT_TRUE(frame) << frame.error().ToString();
  EXPECT_EQ(frame->grey.at(0, 0), 7);
  EXPECT_EQ(log.starts, 1);
  ASSERT_TRUE(worker.Call([](Devices& d) { return d.frames->Grab(100); }).get());
  EXPECT_EQ(log.starts, 1) << "restarted while streaming";
  // No device work for longer than the idle period: the stream stops.
  for (int i = 0; i < 100 && log.streaming; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(DeviceWorker::kStreamIdleMs / 20));
  EXPECT_FALSE(log.streaming);
  EXPECT_EQ(log.stops, 1);
  // The next grab starts it again.
  ASSERT_TRUE(worker.Call([](Devices& d) { return d.frames->Grab(100); }).get());
  EXPECT_EQ(log.starts, 2);
  EXPECT_EQ(log.grabs, 3);
  worker.Shutdown();
  EXPECT_FALSE(log.streaming);
}

TEST(DeviceWorker, AGrabBeforeStartIsRefused) {
  StreamLog log;
  DeviceWorker worker(nullptr, std::make_unique<CountingFrames>(&log));
  worker.Start();
  auto frame = worker.Call([](Devices& d) { return d.frames->Grab(100); }).get();
  EXPECT_FALSE(frame);
  EXPECT_EQ(log.starts, 0);
}

}  // namespace
}  // namespace ptzcal::daemon
