#include "calib/head/head_model.h"

#include <cmath>
#include <numbers>

#include "calib/core/distortion_inverse.h"

namespace ptzcal::calib {

std::array<double, kNumHeadTerms> HeadGeometry::ToBlock() const {
  return {pan_scale, tilt_scale, DegToRad(tilt_offset_deg), DegToRad(collimation_deg), DegToRad(trunnion_deg),
          DegToRad(camera_roll_deg)};
}

HeadGeometry HeadGeometry::FromBlock(const double* b) {
  return {b[0], b[1], RadToDeg(b[2]), RadToDeg(b[3]), RadToDeg(b[4]), RadToDeg(b[5])};
}

bool HeadGeometry::IsFinite() const {
  return std::isfinite(pan_scale) && std::isfinite(tilt_scale) && std::isfinite(tilt_offset_deg) &&
         std::isfinite(collimation_deg) && std::isfinite(trunnion_deg) && std::isfinite(camera_roll_deg);
}

Eigen::Matrix3d HeadGeometry::BaseFromCam(double reported_pan_deg, double reported_tilt_deg) const {
  const std::array<double, kNumHeadTerms> b = ToBlock();
  return HeadBaseFromCam(b.data(), DegToRad(reported_pan_deg), DegToRad(reported_tilt_deg));
}

namespace {

Result<void> CheckInputs(const HeadGeometry& head, const LensAt& lens) {
  if (!head.IsFinite() || !lens.intrinsics.IsFinite()) return MakeError(Errc::kNonFinite, "head or lens is not finite");
  if (!(lens.intrinsics.fx > 0.0) || !(lens.intrinsics.fy > 0.0))
    return MakeError(Errc::kInvalidArgument, "focal lengths must be positive");
  return {};
}

}  // namespace

Result<Eigen::Vector3d> DirectionOfPixel(const HeadGeometry& head, const LensAt& lens, const ReportedPose& pose,
                                         const Eigen::Vector2d& pixel) {
  if (auto ok = CheckInputs(head, lens); !ok) return std::unexpected(ok.error());
  if (!pixel.allFinite() || !std::isfinite(pose.pan_deg) || !std::isfinite(pose.tilt_deg))
    return MakeError(Errc::kNonFinite, "pixel or pose is not finite");
  const Intrinsics& k = lens.intrinsics;
  const double yd = (pixel.y() - k.cy) / k.fy;
  const double xd = (pixel.x() - k.cx - k.skew * yd) / k.fx;
  Eigen::Vector2d x(xd, yd);
  if (lens.distortion.model != DistortionModel::kNone) {
    auto u = UndistortNormalizedPoint(lens.distortion, x);
    if (!u) return std::unexpected(u.error());
    x = u->point;
  }
  return (head.BaseFromCam(pose.pan_deg, pose.tilt_deg) * Eigen::Vector3d(x.x(), x.y(), 1.0)).normalized();
}

std::optional<Eigen::Vector2d> PixelOfDirection(const HeadGeometry& head, const LensAt& lens, const ReportedPose& pose,
                                                const Eigen::Vector3d& direction) {
  const Eigen::Vector3d d = head.BaseFromCam(pose.pan_deg, pose.tilt_deg).transpose() * direction;
  if (!(d.z() > 1e-12 * d.norm())) return std::nullopt;
  const Eigen::Vector2d x(d.x() / d.z(), d.y() / d.z());
  const Eigen::Vector2d xd =
      lens.distortion.model == DistortionModel::kNone ? x : DistortNormalizedPoint(lens.distortion, x);
  const Intrinsics& k = lens.intrinsics;
  return Eigen::Vector2d(k.fx * xd.x() + k.skew * xd.y() + k.cx, k.fy * xd.y() + k.cy);
}

Result<ReportedPose> PoseCentring(const HeadGeometry& head, const Eigen::Vector3d& direction, double pan_hint_deg) {
  if (!head.IsFinite() || !direction.allFinite() || !std::isfinite(pan_hint_deg))
    return MakeError(Errc::kNonFinite, "head, direction or hint is not finite");
  if (head.pan_scale == 0.0 || head.tilt_scale == 0.0) return MakeError(Errc::kInvalidArgument, "a zero encoder scale");
  if (!(direction.norm() > 0.0)) return MakeError(Errc::kInvalidArgument, "zero direction");
  const Eigen::Vector3d d = direction.normalized();
  const double c = DegToRad(head.collimation_deg);
  const double tr = DegToRad(head.trunnion_deg);
  // The optical axis R_z(tr) R_x(T) R_y(c) e_z has y = sin tr sin c - cos tr cos c sin T, and R_y(P)
  // keeps y: the tilt follows from d.y alone.
  const double sin_t = (std::sin(tr) * std::sin(c) - d.y()) / (std::cos(tr) * std::cos(c));
  if (!(std::abs(sin_t) < 1.0))
    return MakeError(Errc::kInvalidArgument, "no tilt in (-90, 90) deg brings the optical axis to that direction");
  const double tilt_true = std::asin(sin_t);
  const double x = std::cos(tr) * std::sin(c) + std::sin(tr) * sin_t * std::cos(c);
  const double z = std::cos(tilt_true) * std::cos(c);
  const double pan_true = std::atan2(d.x(), d.z()) - std::atan2(x, z);
  ReportedPose pose;
  pose.tilt_deg = (RadToDeg(tilt_true) - head.tilt_offset_deg) / head.tilt_scale;
  const double period_deg = 360.0 / std::abs(head.pan_scale);
  const double pan = RadToDeg(pan_true) / head.pan_scale;
  pose.pan_deg = pan + period_deg * std::round((pan_hint_deg - pan) / period_deg);
  return pose;
}

Result<ReportedPose> PoseCentringPixel(const HeadGeometry& head, const LensAt& lens, const ReportedPose& current,
                                       const Eigen::Vector2d& pixel) {
  auto d = DirectionOfPixel(head, lens, current, pixel);
  if (!d) return std::unexpected(d.error());
  return PoseCentring(head, *d, current.pan_deg);
}

std::optional<Eigen::Vector2d> ProjectOpticalAxis(const HeadGeometry& head, const LensAt& lens,
                                                  const ReportedPose& current, const ReportedPose& other) {
  if (!head.IsFinite() || !std::isfinite(other.pan_deg) || !std::isfinite(other.tilt_deg)) return std::nullopt;
  const Eigen::Vector3d axis = head.BaseFromCam(other.pan_deg, other.tilt_deg).col(2);
  auto px = PixelOfDirection(head, lens, current, axis);
  if (!px || !px->allFinite()) return std::nullopt;
  // A direction far outside the field can land inside the image through a distortion polynomial
  // beyond its monotonic range; such a pixel must map back to the same direction.
  if (px->x() < 0.0 || px->y() < 0.0 || px->x() > lens.image_size.width || px->y() > lens.image_size.height)
    return std::nullopt;
  auto back = DirectionOfPixel(head, lens, current, *px);
  if (!back || (*back - axis).norm() > 1e-6) return std::nullopt;
  return px;
}

}  // namespace ptzcal::calib
