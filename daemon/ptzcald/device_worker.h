// The device thread: the one thread that calls the PTZ driver and the frame source (drivers are
// not thread-safe, drivers/ptz_driver.h). The event loop and the recalibration job hand it tasks;
// each task is one short driver interaction, so a position query from a client interleaves with
// the steps of a running job instead of waiting for the whole job.
//
// The camera streams only while frames are wanted: the frame source's Start() is deferred to the
// first Grab(), and the stream is stopped once the thread has had no task for kStreamIdleMs, so an
// idle daemon neither wakes for frames nor converts them.
#pragma once

#include <condition_variable>
#include <deque>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <thread>

#include "drivers/frame_source.h"
#include "drivers/ptz_driver.h"

namespace ptzcal::daemon {

struct Devices {
  drivers::PtzDriver* ptz = nullptr;
  drivers::FrameSource* frames = nullptr;
};

class DeviceWorker {
 public:
  static constexpr int kStreamIdleMs = 3000;

  DeviceWorker(std::unique_ptr<drivers::PtzDriver> ptz, std::unique_ptr<drivers::FrameSource> frames);
  ~DeviceWorker();
  DeviceWorker(const DeviceWorker&) = delete;
  DeviceWorker& operator=(const DeviceWorker&) = delete;

  void Start();
  void Shutdown();  // finishes the task running now, drops the rest, joins

  // Queues fn to run on the device thread. Never blocks.
  void Post(std::function<void(Devices&)> fn);

  // Queues fn and returns a future of its result (for the job thread, which may block).
  template <typename F>
  auto Call(F fn) -> std::future<decltype(fn(std::declval<Devices&>()))> {
    using R = decltype(fn(std::declval<Devices&>()));
    auto task = std::make_shared<std::packaged_task<R(Devices&)>>(std::move(fn));
    auto future = task->get_future();
    Post([task](Devices& d) { (*task)(d); });
    return future;
  }

  std::string ptz_name() const { return ptz_name_; }
  std::string frames_name() const { return frames_name_; }
  // The frame source's fault now (a stream reconnecting), empty when none; from any thread.
  std::string frames_fault() const { return frames_ ? frames_->CurrentFault() : std::string(); }

 private:
  void Run();

  std::unique_ptr<drivers::PtzDriver> ptz_;
  std::unique_ptr<drivers::FrameSource> frames_;
  std::string ptz_name_, frames_name_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<std::function<void(Devices&)>> tasks_;
  bool stopping_ = false;
  std::thread thread_;
};

}  // namespace ptzcal::daemon
