#include "daemon/ptzcald/zoom_bootstrap.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <vector>

#include "calib/core/distortion_inverse.h"
#include "calib/core/rotation.h"
#include "calib/imagecal/image_selfcal.h"
#include "calib/pantilt/pan_tilt_closed_form.h"
#include "calib/vision/robust_homography.h"

namespace ptzcal::daemon {
namespace {

namespace v = calib::vision;

struct Registered {
  bool ok = false;
  std::string reason;
  Eigen::Matrix3d h = Eigen::Matrix3d::Identity();
  std::vector<Eigen::Vector4d> inliers;
};

Registered Register(const v::Features& from, const v::Features& to, calib::ImageSize size) {
  Registered out;
  v::RobustHomographyOptions ro;
  ro.image_size = size;
  ro.near_identity_px = 0.0;  // a probe of 0.1 deg may move the image by a pixel: still a measurement
  // Two-stage, as the solve matches its pairs: the strongest features first, then all of them
  // guided by that homography (a fraction of the brute-force cost of 2000 x 2000 descriptors).
  const calib::ImageSelfCalOptions solve_options;
  auto reg = v::RegisterPairTwoStage(from, to, solve_options.coarse_features, solve_options.guided_radius_px,
                                     solve_options.match, ro);
  if (!reg) {
    out.reason = reg.error().ToString();
    return out;
  }
  if (!reg->homography.IsUsable()) {
    out.reason = reg->homography.reason.empty() ? std::string(v::ToString(reg->homography.status)) : reg->homography.reason;
    return out;
  }
  out.ok = true;
  out.h = reg->homography.h_1_from_0;
  for (size_t i = 0; i < reg->matches.size(); ++i)
    if (reg->homography.inlier_mask[i]) out.inliers.push_back(reg->matches[i]);
  return out;
}

}  // namespace

calib::Result<v::Features> BootstrapFeatures(const cv::Mat& grey) {
  // The solve's own options: a ring frame's features, detected here while the head moves on, are
  // then exactly those the solve would detect.
  return v::DetectFeatures(grey, calib::ImageSelfCalOptions{}.features);
}

ProbeMeasurement MeasureProbe(const v::Features& from, const v::Features& to, calib::ImageSize size,
                              const Eigen::Vector2d& principal_point, double pan0_deg, double tilt0_deg, double pan1_deg,
                              double tilt1_deg) {
  ProbeMeasurement m;
  Registered r = Register(from, to, size);
  if (!r.ok) {
    m.reason = r.reason;
    return m;
  }
  m.registered = true;
  m.inliers = static_cast<int>(r.inliers.size());
  const Eigen::Vector2d moved = (r.h * principal_point.homogeneous()).hnormalized();
  m.motion_px = moved - principal_point;
  // Where the reference's optical axis appears in the moved camera, in normalised coordinates:
  // hnormalized(R1^T R0 e_z); times the focal length, that is the pixel motion of the principal
  // point (rotation about the centre, distortion negligible near the axis).
  const Eigen::Matrix3d r0 = calib::OrientationFromPanTiltRoll(calib::DegToRad(pan0_deg), calib::DegToRad(tilt0_deg), 0.0);
  const Eigen::Matrix3d r1 = calib::OrientationFromPanTiltRoll(calib::DegToRad(pan1_deg), calib::DegToRad(tilt1_deg), 0.0);
  const Eigen::Vector3d axis = r1.transpose() * r0 * Eigen::Vector3d::UnitZ();
  if (axis.z() > 0) {
    const Eigen::Vector2d g = axis.hnormalized();
    if (g.squaredNorm() > 0) {
      const double f = m.motion_px.dot(g) / g.squaredNorm();
      if (f > 0 && std::isfinite(f)) m.focal_px = f;
      const Eigen::Vector2d dir = g.normalized();
      m.motion_fraction = m.motion_px.norm() / (std::abs(dir.x()) * size.width + std::abs(dir.y()) * size.height);
    }
  }
  calib::PanTiltPointsOptions po;
  if (auto kh = calib::PanTiltFromPoints(r.inliers, size, po); kh && kh->calibration.focal_observable)
    m.closed_form_focal_px = kh->calibration.f0_px;
  return m;
}

ZoomStepMeasurement MeasureZoomStep(const v::Features& from, const v::Features& to, calib::ImageSize size,
                                    const calib::Intrinsics& from_intrinsics, const calib::Distortion& from_distortion) {
  ZoomStepMeasurement m;
  Registered r = Register(from, to, size);
  if (!r.ok) {
    m.reason = r.reason;
    return m;
  }
  // x1 = s x0u + t over the inliers, x0u the undistorted `from` pixel: a least-squares fit, then
  // once more without the matches beyond three times the median residual (the `to` frame's own
  // distortion, still unknown, bends the edge of the frame).
  std::vector<Eigen::Vector2d> p0, p1;
  for (const Eigen::Vector4d& row : r.inliers) {
    auto u = calib::UndistortPixel(from_intrinsics, from_distortion, row.head<2>());
    if (!u) continue;
    p0.push_back(u->point);
    p1.push_back(row.tail<2>());
  }
  std::vector<uint8_t> use(p0.size(), 1);
  double s = 1.0;
  Eigen::Vector2d t = Eigen::Vector2d::Zero();
  Eigen::Vector2d mean0 = Eigen::Vector2d::Zero();
  double spread = 0.0;
  for (int pass = 0; pass < 2; ++pass) {
    Eigen::Vector2d m0 = Eigen::Vector2d::Zero(), m1 = Eigen::Vector2d::Zero();
    int n = 0;
    for (size_t i = 0; i < p0.size(); ++i)
      if (use[i]) m0 += p0[i], m1 += p1[i], ++n;
    if (n < 8) {
      m.reason = "too few matches for a pure-zoom fit (" + std::to_string(n) + ")";
      return m;
    }
    m0 /= n;
    m1 /= n;
    double sxy = 0, sxx = 0;
    for (size_t i = 0; i < p0.size(); ++i)
      if (use[i]) sxy += (p0[i] - m0).dot(p1[i] - m1), sxx += (p0[i] - m0).squaredNorm();
    if (!(sxx > 0)) {
      m.reason = "the matches do not spread";
      return m;
    }
    s = sxy / sxx;
    t = m1 - s * m0;
    mean0 = m0;
    spread = sxx;
    std::vector<double> res;
    for (size_t i = 0; i < p0.size(); ++i) res.push_back((p1[i] - s * p0[i] - t).norm());
    std::vector<double> sorted = res;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double thr = std::max(3.0 * sorted[sorted.size() / 2], 0.5);
    double ss = 0;
    int k = 0;
    for (size_t i = 0; i < p0.size(); ++i) {
      use[i] = res[i] <= thr;
      if (use[i]) ss += res[i] * res[i], ++k;
    }
    m.rms_px = k ? std::sqrt(ss / k) : 0.0;
    m.inliers = k;
  }
  if (!(s > 0) || !std::isfinite(s)) {
    m.reason = "the pure-zoom fit gives a scale of " + std::to_string(s);
    return m;
  }
  m.registered = true;
  m.focal_ratio = s;
  m.translation_px = t;
  // The zoom centre, the fixed point of x -> s x + t, is the principal point only when it does not
  // move with zoom: a lens whose centre moves by d between the settings puts it d s / (s - 1) away
  // from the new one. t + s c0 holds for any lens, c0 being the earlier setting's calibrated
  // principal point.
  const Eigen::Vector2d c0(from_intrinsics.cx, from_intrinsics.cy);
  if (std::abs(s - 1.0) > 0.02) m.zoom_centre_px = t / (1.0 - s);
  m.principal_point = t + s * c0;
  // The sd of s p + t = m1 + s (p - m0) under independent residuals of sd sigma per coordinate:
  // sigma^2 (1/n + (p - m0)^2 / sxx), p the point carried. Neighbouring matches share the `to`
  // frame's own distortion, still unmodelled, so the residuals count as at most 16 independent ones
  // (a 4x4 grid over the frame).
  const int n = std::max(m.inliers, 1);
  const double sigma = m.rms_px / std::sqrt(2.0);
  const double n_independent = std::min<double>(n, 16.0);
  const Eigen::Vector2d p = m.zoom_centre_px.value_or(c0);
  for (int a = 0; a < 2; ++a) {
    const double dp = p[a] - mean0[a];
    m.map_sd_px[a] = sigma * std::sqrt((1.0 + dp * dp * n / spread) / n_independent);
  }
  return m;
}

}  // namespace ptzcal::daemon
