#include "daemon/ptzcald/device_worker.h"

#include "base/log.h"

namespace ptzcal::daemon {

DeviceWorker::DeviceWorker(std::unique_ptr<drivers::PtzDriver> ptz, std::unique_ptr<drivers::FrameSource> frames)
    : ptz_(std::move(ptz)), frames_(std::move(frames)) {
  ptz_name_ = ptz_ ? ptz_->Name() : "none";
  frames_name_ = frames_ ? frames_->Name() : "none";
}

DeviceWorker::~DeviceWorker() { Shutdown(); }

void DeviceWorker::Start() {
  if (thread_.joinable()) return;
  thread_ = std::thread([this] { Run(); });
}

void DeviceWorker::Shutdown() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
  // Tasks never run are destroyed here; a packaged_task's future then reports broken_promise.
  tasks_.clear();
  if (frames_ && frames_->IsOpen()) {
    (void)frames_->Stop();
    frames_->Close();
  }
  if (ptz_ && ptz_->IsOpen()) ptz_->Close();
}

void DeviceWorker::Post(std::function<void(Devices&)> fn) {
  {
    std::lock_guard lock(mutex_);
    if (stopping_) return;
    tasks_.push_back(std::move(fn));
  }
  cv_.notify_one();
}

void DeviceWorker::Run() {
  // Every message of this thread concerns the head (PTZCAL_DEVICE in the journal).
  ScopedLogContext log_context(0, ptz_name_);
  Devices devices{ptz_.get(), frames_.get()};
  for (;;) {
    std::function<void(Devices&)> task;
    {
      std::unique_lock lock(mutex_);
      cv_.wait(lock, [this] { return stopping_ || !tasks_.empty(); });
      if (stopping_) return;
      task = std::move(tasks_.front());
      tasks_.pop_front();
    }
    task(devices);
  }
}

}  // namespace ptzcal::daemon
