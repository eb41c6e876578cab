// A user of the installed ptzcal: the Kim-Hong closed form (calib/pantilt) on an exact pan-tilt
// homography, and the mock head through the PtzDriver interface (drivers/). Prints what it finds
// and exits non-zero when a value is not what it should be, so that CI can run it.
#include <cmath>
#include <cstdio>

#include "calib/pantilt/pan_tilt_closed_form.h"
#include "drivers/mock/mock_ptz.h"

namespace {

bool Near(double a, double b, double tol) { return std::abs(a - b) <= tol; }

}  // namespace

int main() {
  namespace calib = ptzcal::calib;
  namespace drivers = ptzcal::drivers;
  int failures = 0;

  // A 30x zoom camera: f0 = 1480 px at the reference, fk = 2210 px after the move, and the
  // head turned by 4 and -3 degrees.
  const double f0_px = 1480.0, fk_px = 2210.0;
  const double alpha_rad = 4.0 * M_PI / 180.0, beta_rad = -3.0 * M_PI / 180.0;
  const Eigen::Matrix3d h = calib::KimHongHomography(f0_px, fk_px, alpha_rad, beta_rad);
  const auto cal = calib::PanTiltFromHomography(h);
  if (!cal) {
    std::fprintf(stderr, "closed form failed: %s\n", cal.error().message.c_str());
    return 1;
  }
  std::printf("closed form: f0 %.6f px, fk %.6f px, alpha %.6f deg, beta %.6f deg\n", cal->f0_px,
              cal->fk_px, cal->alpha_rad * 180.0 / M_PI, cal->beta_rad * 180.0 / M_PI);
  if (!Near(cal->f0_px, f0_px, 1e-6 * f0_px) || !Near(cal->fk_px, fk_px, 1e-6 * fk_px) ||
      !Near(cal->alpha_rad, alpha_rad, 1e-9) || !Near(cal->beta_rad, beta_rad, 1e-9)) {
    std::fprintf(stderr, "closed form: not the parameters the homography was made from\n");
    ++failures;
  }

  drivers::MockPtz head(drivers::MockPtzOptions{});
  if (auto r = head.Open(); !r) {
    std::fprintf(stderr, "mock head: %s\n", r.error().ToString().c_str());
    return 1;
  }
  drivers::AbsoluteMove move;
  move.pan_deg = 12.5;
  move.tilt_deg = -4.0;
  if (auto r = head.MoveAbsolute(move); !r) {
    std::fprintf(stderr, "mock head: %s\n", r.error().ToString().c_str());
    return 1;
  }
  if (auto r = head.WaitIdle(5000); !r) {
    std::fprintf(stderr, "mock head: %s\n", r.error().ToString().c_str());
    return 1;
  }
  const auto pos = head.Position();
  if (!pos) {
    std::fprintf(stderr, "mock head: %s\n", pos.error().ToString().c_str());
    return 1;
  }
  std::printf("%s head: pan %.2f deg, tilt %.2f deg\n", head.Name().c_str(), pos->pan_deg, pos->tilt_deg);
  // The mock reports positions quantised to its encoder step (0.01 deg by default).
  if (!Near(pos->pan_deg, 12.5, 0.011) || !Near(pos->tilt_deg, -4.0, 0.011)) {
    std::fprintf(stderr, "mock head: not where it was sent\n");
    ++failures;
  }
  head.Close();
  std::printf("%s\n", failures == 0 ? "consumer ok" : "consumer FAILED");
  return failures == 0 ? 0 : 1;
}
