// A single background thread running queued tasks in order: where ptzcald does computations that
// must not stall the event loop (drift measurements), apart from the device thread so that a long
// computation never delays a command to the head.
#pragma once

#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>

namespace ptzcal::daemon {

class WorkQueue {
 public:
  WorkQueue() = default;
  ~WorkQueue() { Shutdown(); }
  WorkQueue(const WorkQueue&) = delete;
  WorkQueue& operator=(const WorkQueue&) = delete;

  void Post(std::function<void()> fn) {
    {
      std::lock_guard lock(mutex_);
      if (stopping_) return;
      if (!thread_.joinable()) thread_ = std::thread([this] { Run(); });
      tasks_.push_back(std::move(fn));
    }
    cv_.notify_one();
  }

  // Lets the running task finish, drops the rest.
  void Shutdown() {
    {
      std::lock_guard lock(mutex_);
      stopping_ = true;
      tasks_.clear();
    }
    cv_.notify_all();
    if (thread_.joinable()) thread_.join();
  }

  size_t pending() {
    std::lock_guard lock(mutex_);
    return tasks_.size();
  }

 private:
  void Run() {
    for (;;) {
      std::function<void()> task;
      {
        std::unique_lock lock(mutex_);
        cv_.wait(lock, [this] { return stopping_ || !tasks_.empty(); });
        if (stopping_) return;
        task = std::move(tasks_.front());
        tasks_.pop_front();
      }
      task();
    }
  }

  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> tasks_;
  bool stopping_ = false;
  std::thread thread_;
};

}  // namespace ptzcal::daemon
