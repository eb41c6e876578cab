// What the handler tests run the daemon's state on, without a socket or an event loop: an Outbox
// that records every line, a fake head whose answers a test sets, and a loop stand-in that runs
// the work the device thread posts back.
#pragma once

#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <deque>
#include <filesystem>
#include <functional>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "daemon/ptzcald/commands.h"
#include "daemon/ptzcald/server_state.h"

namespace ptzcal::daemon::testing {

// A head that moves instantly unless told to stay moving, and fails when told to.
class FakeHead final : public drivers::PtzDriver {
 public:
  struct Script {
    drivers::PtzPosition position;
    drivers::PtzCapabilities caps;
    std::optional<drivers::Error> move_error, position_error, stop_error;
    int idle_after_polls = 0;  // WaitIdle answers kTimeout this many times after a move
  };
  explicit FakeHead(std::shared_ptr<std::mutex> mu, std::shared_ptr<Script> script) : mu_(mu), s_(script) {}

  std::string Name() const override { return "fake"; }
  drivers::Result<void> Open() override { return {}; }
  void Close() override {}
  bool IsOpen() const override { return true; }
  drivers::PtzCapabilities Capabilities() const override {
    std::lock_guard l(*mu_);
    return s_->caps;
  }
  drivers::Result<void> MoveAbsolute(const drivers::AbsoluteMove& m) override {
    std::lock_guard l(*mu_);
    if (s_->move_error) return std::unexpected(*s_->move_error);
    if (m.pan_deg) s_->position.pan_deg = *m.pan_deg;
    if (m.tilt_deg) s_->position.tilt_deg = *m.tilt_deg;
    if (m.zoom) s_->position.zoom = *m.zoom;
    if (m.zoom_raw) s_->position.zoom_raw = *m.zoom_raw;
    polls_left_ = s_->idle_after_polls;
    ++moves;
    return {};
  }
  drivers::Result<void> MoveRelative(const drivers::RelativeMove& m) override {
    drivers::AbsoluteMove a;
    {
      std::lock_guard l(*mu_);
      a.pan_deg = s_->position.pan_deg + m.pan_deg;
      a.tilt_deg = s_->position.tilt_deg + m.tilt_deg;
    }
    return MoveAbsolute(a);
  }
  drivers::Result<void> MoveContinuous(const drivers::ContinuousMove&) override { return {}; }
  drivers::Result<void> Stop() override {
    std::lock_guard l(*mu_);
    if (s_->stop_error) return std::unexpected(*s_->stop_error);
    return {};
  }
  drivers::Result<void> Home() override { return {}; }
  drivers::Result<drivers::PtzPosition> Position() override {
    std::lock_guard l(*mu_);
    if (s_->position_error) return std::unexpected(*s_->position_error);
    drivers::PtzPosition p = s_->position;
    p.moving = polls_left_ > 0;
    return p;
  }
  drivers::Result<void> WaitIdle(int) override {
    std::lock_guard l(*mu_);
    if (polls_left_ > 0) {
      --polls_left_;
      return drivers::MakeError(drivers::Errc::kTimeout, "still moving");
    }
    return {};
  }
  int moves = 0;

 private:
  std::shared_ptr<std::mutex> mu_;
  std::shared_ptr<Script> s_;
  int polls_left_ = 0;
};

class RecordingOutbox final : public Outbox {
 public:
  struct Line {
    int client;
    bool reply;  // false: an event
    nlohmann::json json;
  };
  void Reply(int client, const std::string& line) override {
    Record(client, true, line);
    if (after_reply) after_reply(client);
  }
  void Event(int client, const std::string& line) override { Record(client, false, line); }
  void Broadcast(std::string_view topic, const std::string& line, int except_client) override {
    for (const auto& [client, topics] : subs)
      if (client != except_client && topics.count(std::string(topic))) Record(client, false, line);
  }
  void SetSubscriptions(int client, std::set<std::string> topics) override { subs[client] = std::move(topics); }
  bool AnySubscriber(std::string_view topic) const override {
    for (const auto& [client, topics] : subs)
      if (topics.count(std::string(topic))) return true;
    return false;
  }
  size_t ClientCount() const override { return 1; }
  void Post(std::function<void()> fn) override {
    std::lock_guard l(mu_);
    posted_.push_back(std::move(fn));
  }
  // Runs posted work until `done` holds or the timeout passes; returns done().
  bool RunUntil(const std::function<bool()>& done, int timeout_ms = 5000) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    while (!done()) {
      if (std::chrono::steady_clock::now() > deadline) return false;
      std::deque<std::function<void()>> fns;
      {
        std::lock_guard l(mu_);
        fns.swap(posted_);
      }
      if (fns.empty()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
      for (auto& f : fns) f();
    }
    return true;
  }
  std::vector<Line> lines;
  std::map<int, std::set<std::string>> subs;
  // Runs after each reply: a test makes it close the connection, as a half-closed client's last
  // owed reply does.
  std::function<void(int client)> after_reply;

 private:
  void Record(int client, bool reply, const std::string& line) {
    ASSERT_FALSE(line.empty());
    ASSERT_EQ(line.back(), '\n');
    lines.push_back({client, reply, nlohmann::json::parse(line)});
  }
  std::mutex mu_;
  std::deque<std::function<void()>> posted_;
};

inline std::string MakeTempDir() {
  std::string tmpl = (std::filesystem::temp_directory_path() / "ptzcald-unit-XXXXXX").string();
  if (!mkdtemp(tmpl.data())) std::abort();
  return tmpl;
}

// The daemon's state on a fake head, a recording outbox and a temporary state directory.
class HandlerTest : public ::testing::Test {
 protected:
  // The loop's clock stands still unless a test moves it, so the settle interval is off unless a
  // test sets it (a settled wait then needs the clock moved by it).
  HandlerTest() : dir_(MakeTempDir()) { options_.config.recalibration.settle_interval_ms = 0; }
  ~HandlerTest() override {
    if (worker_) worker_->Shutdown();
    state_.reset();
    std::filesystem::remove_all(dir_);
  }

  // Builds the state; a test may edit script_, options_ and the state directory first.
  void Build() {
    auto store = CalibrationStore::Open(dir_);
    ASSERT_TRUE(store) << store.error().message;
    auto head = std::make_unique<FakeHead>(mu_, script_);
    head_ = head.get();
    worker_ = std::make_unique<DeviceWorker>(std::move(head), nullptr);
    worker_->Start();
    state_ = std::make_unique<ServerState>(options_, *worker_, std::move(*store), SolveFn{}, out_);
    state_->now_ms = [this] { return now_ms_; };
  }

  // Sends one request line as client 1 and returns the answer to it (running posted work, and the
  // timer's polls, until it comes).
  nlohmann::json Ask(const std::string& line, int client = 1) {
    const size_t before = Replies(client);
    Dispatch(*state_, client, line);
    const bool ok = out_.RunUntil([&] {
      PollMoveWaiters(*state_);
      return Replies(client) > before;
    });
    EXPECT_TRUE(ok) << "no answer to " << line;
    if (!ok) return nullptr;
    for (auto it = out_.lines.rbegin(); it != out_.lines.rend(); ++it)
      if (it->client == client && it->reply) return it->json;
    return nullptr;
  }
  size_t Replies(int client) const {
    size_t n = 0;
    for (const auto& l : out_.lines) n += (l.client == client && l.reply);
    return n;
  }

  std::string dir_;
  std::shared_ptr<std::mutex> mu_ = std::make_shared<std::mutex>();
  std::shared_ptr<FakeHead::Script> script_ = std::make_shared<FakeHead::Script>();
  ServerOptions options_;
  RecordingOutbox out_;
  std::unique_ptr<DeviceWorker> worker_;
  std::unique_ptr<ServerState> state_;
  int64_t now_ms_ = 1000;
  FakeHead* head_ = nullptr;  // owned by the worker; its move count is read after the answers
};

}  // namespace ptzcal::daemon::testing
