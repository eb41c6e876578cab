// SIGKILL at random points of 50 recalibrations: the state directory never holds a missing,
// partial or unreadable calibration, and after a restart the daemon serves the last committed one.
// A small mock camera keeps each job to seconds. Label `fault`: run by .ci/run, not by the
// README's quick test command.
#include <signal.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <thread>

#include "tests/integration/daemon/daemon_fixture.h"

namespace ptzcal::testing {
namespace {

using nlohmann::json;

constexpr const char* kSmallMock =
    "[mock]\nwidth = 320\nheight = 240\nfocal_wide_px = 350\nfocal_tele_px = 1050\ncx = 163\ncy = 118\n"
    "panorama_width = 2048\n"
    "[recalibration]\nposes_per_zoom = 5\nzoom_settings = [0.0]\nmax_focal_change = 0.5\n"
    "[monitor]\nenabled = false\n";

json ReadJsonFile(const std::string& path, bool* ok) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  json j = json::parse(s.str(), nullptr, false);
  *ok = f.good() || f.eof();
  *ok = *ok && !j.is_discarded() && j.is_object();
  return j;
}

TEST(DaemonFault, SigkillDuringRecalibrationsNeverCorruptsTheCalibration) {
  const std::string dir = MakeTempDir("ptzcald-fault-");
  DaemonProcess d(dir, kSmallMock);
  const std::string current = d.state_dir() + "/calibration.json";

  // One job to completion first: its duration sizes the random kill points.
  ASSERT_TRUE(d.Start()) << d.log();
  auto t0 = std::chrono::steady_clock::now();
  {
    JsonClient c;
    ASSERT_TRUE(c.Connect(d.socket_path()));
    auto r = c.Call({{"command", "recalibrate"}});
    ASSERT_TRUE(r && (*r)["class"] == "REPLY");
    for (;;) {
      auto e = c.Next(300000);
      ASSERT_TRUE(e) << d.log();
      if ((*e)["class"] == "JOB" && (*e)["state"] != "running") {
        ASSERT_EQ((*e)["state"], "done") << e->dump() << d.log();
        break;
      }
    }
  }
  const double job_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  int64_t last_committed = 1;

  std::mt19937_64 rng(20261212);
  std::uniform_real_distribution<double> when(0.0, 1.3 * job_s);
  int killed_mid_job = 0, commits_seen = 0;
  for (int round = 0; round < 50; ++round) {
    JsonClient c;
    ASSERT_TRUE(c.Connect(d.socket_path())) << "round " << round << "\n" << d.log();
    // The daemon serves the last committed calibration, whole.
    auto cal = c.Call({{"command", "calibration"}});
    ASSERT_TRUE(cal) << "round " << round;
    ASSERT_EQ((*cal)["class"], "REPLY") << cal->dump();
    const int64_t served = (*cal)["calibration"]["sequence"];
    // A commit may land just before the kill, unseen by the client: at most one ahead.
    EXPECT_TRUE(served == last_committed || served == last_committed + 1)
        << "round " << round << ": served " << served << ", last committed " << last_committed;
    if (served == last_committed + 1) ++commits_seen;
    last_committed = served;
    bool ok = false;
    const json on_disk = ReadJsonFile(current, &ok);
    ASSERT_TRUE(ok) << "round " << round << ": calibration.json unreadable";
    EXPECT_EQ(on_disk["sequence"], served);

    auto r = c.Call({{"command", "recalibrate"}});
    ASSERT_TRUE(r && (*r)["class"] == "REPLY");
    // Every fifth round the kill comes right after the commit (the JOB event); the others at a
    // random point of the job: capture, solve, or the commit itself.
    const bool after_commit = round % 5 == 4;
    const auto deadline = std::chrono::steady_clock::now() +
                          std::chrono::duration<double>(after_commit ? 20.0 * job_s + 60.0 : when(rng));
    bool finished = false;
    while (!finished && std::chrono::steady_clock::now() < deadline) {
      const int left = static_cast<int>(std::chrono::duration_cast<std::chrono::milliseconds>(
                                            deadline - std::chrono::steady_clock::now())
                                            .count());
      auto e = c.Next(std::max(left, 1));
      if (e && (*e)["class"] == "JOB" && (*e)["state"] == "done") {
        last_committed = (*e)["sequence"];
        ++commits_seen;
        finished = true;
      }
    }
    if (!finished) ++killed_mid_job;
    d.Kill(SIGKILL);
    // Nothing half-written is left where it would be served.
    bool ok2 = false;
    ReadJsonFile(current, &ok2);
    EXPECT_TRUE(ok2) << "round " << round << ": calibration.json unreadable right after SIGKILL";
    ASSERT_TRUE(d.Start()) << d.log();
  }
  // The series must really have killed jobs in flight and let some commit.
  EXPECT_GT(killed_mid_job, 10);
  EXPECT_GE(commits_seen, 10);
  std::cout << "killed mid-job " << killed_mid_job << " of 50, commits " << commits_seen << ", job " << job_s
            << " s\n";
  EXPECT_TRUE(d.Stop());
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace ptzcal::testing
