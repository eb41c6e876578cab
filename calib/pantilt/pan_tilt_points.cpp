#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "calib/geometry/homography.h"
#include "calib/pantilt/pan_tilt_closed_form.h"
#include "calib/pantilt/pan_tilt_internal.h"

namespace ptzcal::calib {

Result<PanTiltPointsResult> PanTiltFromPoints(std::span<const Eigen::Vector4d> pixel_pairs,
                                              const ImageSize& image_size,
                                              const PanTiltPointsOptions& options) {
  if (image_size.width <= 0 || image_size.height <= 0)
    return MakeError(Errc::kInvalidArgument, "image size must be positive");
  if (pixel_pairs.size() < 5)
    return MakeError(Errc::kTooFewPoints, "the pan-tilt closed form needs at least 5 point pairs, got " +
                                              std::to_string(pixel_pairs.size()));
  const Eigen::Vector2d c = image_size.Centre();
  std::vector<Eigen::Vector4d> centred;
  centred.reserve(pixel_pairs.size());
  for (const Eigen::Vector4d& p : pixel_pairs) {
    if (!p.allFinite()) return MakeError(Errc::kNonFinite, "a point pair has NaN or infinity");
    centred.emplace_back(p(0) - c.x(), p(1) - c.y(), p(2) - c.x(), p(3) - c.y());
  }
  Result<Eigen::Matrix3d> h = HomographyFromPoints(centred);
  if (!h) return std::unexpected(h.error());

  PanTiltPointsResult out;
  out.k_from_0_centred = *h;
  const double n = static_cast<double>(centred.size());
  const double rms_h = RmsTransferError(*h, centred);
  const double rss_h = rms_h * rms_h * n;
  out.rms_px = rms_h;

  // Pure zoom about the principal point: u_k = s u_0, least squares in s.
  double suu = 0.0;
  double suk = 0.0;
  for (const Eigen::Vector4d& p : centred) {
    suu += p(0) * p(0) + p(1) * p(1);
    suk += p(0) * p(2) + p(1) * p(3);
  }
  double rss_zoom = 0.0;
  if (suu > 0.0) {
    const double s = suk / suu;
    for (const Eigen::Vector4d& p : centred)
      rss_zoom += (p.tail<2>() - s * p.head<2>()).squaredNorm();
  }
  const double dof = 2.0 * n - 8.0;
  const double gain = rss_zoom - rss_h;
  // Noise-free data: any gain above rounding is a rotation.
  const double rounding = 1e-18 * (suu + 1.0);
  if (gain <= rounding) {
    out.pure_zoom_chi2 = 0.0;
  } else if (rss_h <= rounding) {
    out.pure_zoom_chi2 = std::numeric_limits<double>::infinity();
  } else {
    out.pure_zoom_chi2 = gain / (rss_h / dof);
  }
  const bool zoom = !(out.pure_zoom_chi2 > options.pure_zoom_chi2_threshold);
  Result<PanTiltCalibration> cal = internal::PanTiltClosedFormImpl(*h, options.closed_form, zoom);
  if (!cal) return std::unexpected(cal.error());
  out.calibration = *cal;
  return out;
}

}  // namespace ptzcal::calib
