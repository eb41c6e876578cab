// The fixture of the lens tests: ptzcald started on a [mock] lens, and the mock's hidden camera
// for the same keys (drivers/mock SyntheticCamera), the truth the tests compare against.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <memory>
#include <string>

#include "daemon/core/config.h"
#include "daemon/ptzcald/hardware.h"
#include "tests/integration/daemon/daemon_fixture.h"

namespace ptzcal::testing {

using nlohmann::json;

// Starts a recalibration and waits (up to timeout_ms between events) for its final JOB event.
inline json RunJob(JsonClient& c, int timeout_ms) {
  auto r = c.Call({{"command", "recalibrate"}});
  EXPECT_TRUE(r && (*r)["class"] == "REPLY") << (r ? r->dump() : "no reply");
  if (!r || (*r)["class"] != "REPLY") return {};
  const int64_t job = (*r)["job"];
  for (;;) {
    auto e = c.Next(timeout_ms);
    if (!e) return {};
    if ((*e)["class"] == "JOB" && (*e)["job"] == job && (*e)["state"] != "running") return *e;
  }
}

class DaemonLens : public ::testing::Test {
 protected:
  // Starts ptzcald with `toml` and returns the mock's hidden camera for the same keys.
  drivers::SyntheticCamera Start(const std::string& toml) {
    dir_ = MakeTempDir("ptzcald-lens-");
    daemon_ = std::make_unique<DaemonProcess>(dir_, toml);
    EXPECT_TRUE(daemon_->Start()) << daemon_->log();
    EXPECT_TRUE(c_.Connect(daemon_->socket_path()));
    auto cfg = daemon::ParseConfig(toml, "test");
    EXPECT_TRUE(cfg) << cfg.error();
    return daemon::MockCameraFromConfig(cfg->mock);
  }
  void TearDown() override {
    c_.Close();
    if (daemon_) {
      EXPECT_TRUE(daemon_->Stop()) << daemon_->log();
    }
    std::filesystem::remove_all(dir_);
  }
  json Calibration() {
    auto cal = c_.Call({{"command", "calibration"}});
    EXPECT_TRUE(cal && (*cal)["class"] == "REPLY");
    return cal ? (*cal)["calibration"] : json();
  }

  std::string dir_;
  std::unique_ptr<DaemonProcess> daemon_;
  JsonClient c_;
};

}  // namespace ptzcal::testing
