// The 30x zoom end to end through the real ptzcald, [recalibration] at its defaults except
// zoom_settings: a focal table from 700 to 21000 px (a 1.7 deg field at tele), a principal point
// that moves 10 px over the zoom, distortion that fades with zoom, eight settings. Each setting is
// bootstrapped by measurement (the zoom chain from the one before, then probes); at the tele end
// the rotations barely pin the principal point and the zoom chain carries it from the wide end.
// The truth is the mock's camera for the same keys and the focal table itself, never the daemon's
// model. About 9 minutes on the loaded 2-core machine: label long (docs/contributing.md).
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <vector>

#include "tests/integration/daemon/daemon_lens_fixture.h"

namespace ptzcal::testing {
namespace {

// The focal table of the [mock] keys below, interpolated linearly in log focal (docs/config.md's
// contract for zoom_focal_table), computed here rather than asked of the mock or the daemon.
double TableFocal(double zoom) {
  constexpr std::array<std::array<double, 2>, 4> kTable{{{0, 700}, {0.3, 2000}, {0.6, 7000}, {1, 21000}}};
  for (size_t i = 0; i + 1 < kTable.size(); ++i) {
    const auto [z0, f0] = kTable[i];
    const auto [z1, f1] = kTable[i + 1];
    if (zoom <= z1) return std::exp(std::log(f0) + (zoom - z0) / (z1 - z0) * (std::log(f1) - std::log(f0)));
  }
  return kTable.back()[1];
}

TEST_F(DaemonLens, ThirtyTimesZoomAtEightSettings) {
  const auto truth = Start(
      "[recalibration]\nzoom_settings = [0, 0.15, 0.3, 0.45, 0.6, 0.75, 0.9, 1]\n"
      "[mock]\nzoom_focal_table = [[0, 700], [0.3, 2000], [0.6, 7000], [1, 21000]]\n"
      "cx = 322\ncy = 238\nprincipal_point_shift_px = [8, -6]\n"
      "distortion = \"poly\"\ndistortion_coeffs = [-0.10, 0.0]\ndistortion_tele_coeffs = [0.0, 0.0]\n");
  const json done = RunJob(c_, 1500000);
  ASSERT_EQ(done.value("state", ""), "done") << done.dump() << "\n" << daemon_->log();
  const json cal = Calibration();
  ASSERT_EQ(cal["zooms"].size(), 8u);
  std::printf("%6s %9s %8s %8s %8s %8s %8s\n", "zoom", "fx err %", "cx err", "cx sd", "cy err", "cy sd", "fx sd %");
  for (const json& z : cal["zooms"]) {
    const double zoom = z["zoom"];
    const calib::Intrinsics k = truth.IntrinsicsAt(zoom);
    EXPECT_NEAR(k.fx, TableFocal(zoom), 1e-6 * k.fx) << "the mock's focal law at " << zoom;
    const double fx = z["fx"], cx = z["cx"], cy = z["cy"];
    const double sx = z["stddev"]["cx"], sy = z["stddev"]["cy"];
    std::printf("%6.3f %+9.3f %+8.2f %8.2f %+8.2f %8.2f %8.3f\n", zoom, 100 * (fx / k.fx - 1), cx - k.cx, sx, cy - k.cy, sy,
                100 * z["stddev"]["fx"].get<double>() / fx);
    EXPECT_NEAR(fx / k.fx, 1.0, 0.01) << z.dump();
    const double tol_x = zoom <= 0.5 ? 2.0 : std::max(5.0, 3 * sx);
    const double tol_y = zoom <= 0.5 ? 2.0 : std::max(5.0, 3 * sy);
    EXPECT_NEAR(cx, k.cx, tol_x) << z.dump();
    EXPECT_NEAR(cy, k.cy, tol_y) << z.dump();
  }
  // The zoom model midway between consecutive settings, against the table.
  const std::vector<double> settings{0, 0.15, 0.3, 0.45, 0.6, 0.75, 0.9, 1};
  for (size_t i = 0; i + 1 < settings.size(); ++i) {
    const double zoom = 0.5 * (settings[i] + settings[i + 1]);
    auto q = c_.Call({{"command", "calibration"}, {"zoom", zoom}});
    ASSERT_TRUE(q && (*q)["class"] == "REPLY") << (q ? q->dump() : "no reply");
    const double fx = (*q)["at"]["fx"];
    std::printf("midway %.3f: fx %.1f, table %.1f, error %+.3f %%\n", zoom, fx, TableFocal(zoom), 100 * (fx / TableFocal(zoom) - 1));
    EXPECT_NEAR(fx / TableFocal(zoom), 1.0, 0.03) << zoom;
  }
}

}  // namespace
}  // namespace ptzcal::testing
