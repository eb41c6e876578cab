// Recalibration on mocks unlike the default lens, end to end through the real ptzcald with
// [recalibration] at its defaults: a 15 deg and a 90 deg wide end (the 30x zoom is in
// daemon_zoom_range_test.cpp, label long). Nothing in the daemon knows the lens: each setting is
// bootstrapped by measurement. The truth is the mock's own camera (drivers/mock SyntheticCamera
// built from the same [mock] keys), never the daemon's.
#include <gtest/gtest.h>

#include <cmath>

#include "tests/integration/daemon/daemon_lens_fixture.h"

namespace ptzcal::testing {
namespace {

// Each wide end calibrates at zoom 0 with nothing configured beyond the lens.
TEST_F(DaemonLens, FifteenDegreeWideEnd) {
  const auto truth = Start("[mock]\nfocal_wide_px = 2431\nfocal_tele_px = 7293\ndistortion_coeffs = [-0.02, 0.0]\n");
  const json done = RunJob(c_, 600000);
  ASSERT_EQ(done.value("state", ""), "done") << done.dump() << "\n" << daemon_->log();
  const json z = Calibration()["zooms"][0];
  EXPECT_NEAR(z["fx"].get<double>() / truth.FocalAt(0), 1.0, 0.01) << z.dump();
  EXPECT_NEAR(2 * std::atan(320.0 / z["fx"].get<double>()) * 180 / M_PI, 15.0, 0.2);
}

TEST_F(DaemonLens, NinetyDegreeWideEnd) {
  const auto truth = Start("[mock]\nfocal_wide_px = 320\ndistortion_coeffs = [-0.08, 0.0]\n");
  const json done = RunJob(c_, 600000);
  ASSERT_EQ(done.value("state", ""), "done") << done.dump() << "\n" << daemon_->log();
  const json z = Calibration()["zooms"][0];
  EXPECT_NEAR(z["fx"].get<double>() / truth.FocalAt(0), 1.0, 0.01) << z.dump();
}

}  // namespace
}  // namespace ptzcal::testing
