#include "daemon/ptzcald/device_worker.h"

#include "base/log.h"

#include <chrono>

namespace ptzcal::daemon {
namespace {

// Forwards to the real frame source, starting its stream at the first Grab() after Start() was
// asked for, and stopping it on Pause().
class OnDemandStream final : public drivers::FrameSource {
 public:
  explicit OnDemandStream(std::unique_ptr<drivers::FrameSource> inner) : inner_(std::move(inner)) {}
  std::string Name() const override { return inner_->Name(); }
  drivers::Result<void> Open() override { return inner_->Open(); }
  void Close() override {
    Pause();
    inner_->Close();
  }
  bool IsOpen() const override { return inner_->IsOpen(); }
  drivers::Result<void> Start() override {
    wanted_ = true;
    return {};
  }
  drivers::Result<void> Stop() override {
    wanted_ = false;
    Pause();
    return {};
  }
  drivers::Result<drivers::Frame> Grab(int timeout_ms) override {
    if (!wanted_) return drivers::MakeError(drivers::Errc::kNotOpen, "the frame source was not started");
    if (!streaming_) {
      if (auto r = inner_->Start(); !r) return std::unexpected(r.error());
      streaming_ = true;
    }
    return inner_->Grab(timeout_ms);
  }
  int Width() const override { return inner_->Width(); }
  int Height() const override { return inner_->Height(); }
  drivers::FrameSourceStats Stats() const override { return inner_->Stats(); }
  std::string CurrentFault() const override { return inner_->CurrentFault(); }

  void Pause() {
    if (streaming_) (void)inner_->Stop();
    streaming_ = false;
  }

 private:
  std::unique_ptr<drivers::FrameSource> inner_;
  bool wanted_ = false;
  bool streaming_ = false;
};

}  // namespace

DeviceWorker::DeviceWorker(std::unique_ptr<drivers::PtzDriver> ptz, std::unique_ptr<drivers::FrameSource> frames)
    : ptz_(std::move(ptz)) {
  if (frames) frames_ = std::make_unique<OnDemandStream>(std::move(frames));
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
      const bool woken = cv_.wait_for(lock, std::chrono::milliseconds(kStreamIdleMs),
                                      [this] { return stopping_ || !tasks_.empty(); });
      if (!woken) {
        // Nothing asked of the devices for a while: let the camera rest until the next grab.
        lock.unlock();
        if (frames_) static_cast<OnDemandStream&>(*frames_).Pause();
        lock.lock();
        cv_.wait(lock, [this] { return stopping_ || !tasks_.empty(); });
      }
      if (stopping_) return;
      task = std::move(tasks_.front());
      tasks_.pop_front();
    }
    task(devices);
  }
}

}  // namespace ptzcal::daemon
