#include "daemon/ptzcald/drift_monitor.h"

#include <cmath>

#include "calib/core/distortion_inverse.h"
#include "calib/core/rotation.h"
#include "calib/vision/features.h"
#include "calib/vision/robust_homography.h"
#include "drivers/common/image_cv.h"

namespace ptzcal::daemon {

std::expected<DriftMeasurement, std::string> MeasureDrift(const DriftInput& in) {
  if (std::abs(in.position_before.zoom_raw - in.position_after.zoom_raw) > 0.5)
    return std::unexpected(std::string("zoom changed during the move"));
  namespace v = calib::vision;
  v::FeatureOptions fo;
  fo.max_features = 1500;
  auto f0 = v::DetectFeatures(drivers::AsMat(in.before), fo);
  auto f1 = v::DetectFeatures(drivers::AsMat(in.after), fo);
  if (!f0 || !f1) return std::unexpected("features: " + (f0 ? f1.error() : f0.error()).ToString());
  v::RobustHomographyOptions ro;
  ro.image_size = {in.before.width, in.before.height};
  // A drifted calibration must not be hidden by the robust fit itself: the homography only selects
  // consistent matches (movers, mismatches); the prediction is compared on those.
  ro.max_median_px = 10.0;
  ro.near_identity_px = 0.0;
  auto reg = v::RegisterPair(*f0, *f1, {}, ro);
  if (!reg) return std::unexpected("registration: " + reg.error().ToString());
  if (!reg->homography.IsUsable()) return std::unexpected("registration: " + reg->homography.reason);

  const ZoomCalibration& c = in.calibration;
  const Eigen::Matrix3d k = c.intrinsics.K();
  // The record's encoder terms mean true = scale * reported + offset (docs/bundle.md).
  auto orientation = [&](const drivers::PtzPosition& p) -> Eigen::Matrix3d {
    if (in.head) return in.head->BaseFromCam(p.pan_deg, p.tilt_deg);
    return calib::OrientationFromPanTiltRoll(calib::DegToRad(c.pan_scale * p.pan_deg),
                                             calib::DegToRad(c.tilt_scale * p.tilt_deg), 0.0);
  };
  const Eigen::Matrix3d h_pred =
      k * orientation(in.position_after).transpose() * orientation(in.position_before) * k.inverse();
  double sum = 0.0;
  int n = 0;
  for (size_t i = 0; i < reg->matches.size(); ++i) {
    if (!reg->homography.inlier_mask[i]) continue;
    const Eigen::Vector4d& m = reg->matches[i];
    auto u0 = calib::UndistortPixel(c.intrinsics, c.distortion, m.head<2>());
    auto u1 = calib::UndistortPixel(c.intrinsics, c.distortion, m.tail<2>());
    if (!u0 || !u1) continue;
    const Eigen::Vector3d p = h_pred * u0->point.homogeneous();
    sum += (p.hnormalized() - u1->point).squaredNorm();
    ++n;
  }
  if (n < 12) return std::unexpected(std::string("too few consistent matches to measure drift"));
  return DriftMeasurement{std::sqrt(sum / n), n};
}

}  // namespace ptzcal::daemon
