#include "calib/mosaic/mosaic.h"

#include <opencv2/imgproc.hpp>

#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

#include "calib/core/camera_model.h"
#include "calib/core/distortion_inverse.h"

namespace ptzcal::calib {

std::string_view ToString(MosaicProjection p) {
  switch (p) {
    case MosaicProjection::kReference: return "reference";
    case MosaicProjection::kCylindrical: return "cylindrical";
    case MosaicProjection::kSpherical: return "spherical";
  }
  return "reference";
}

namespace {

// Projection coordinates (before scale and origin) of a ray in the reference camera's axes.
std::optional<Eigen::Vector2d> Project(MosaicProjection p, const Eigen::Vector3d& d) {
  switch (p) {
    case MosaicProjection::kReference:
      if (d.z() <= 1e-9 * d.norm()) return std::nullopt;
      return Eigen::Vector2d(d.x() / d.z(), d.y() / d.z());
    case MosaicProjection::kCylindrical: {
      const double rho = std::hypot(d.x(), d.z());
      if (rho <= 1e-9 * d.norm()) return std::nullopt;
      return Eigen::Vector2d(std::atan2(d.x(), d.z()), d.y() / rho);
    }
    case MosaicProjection::kSpherical:
      return Eigen::Vector2d(std::atan2(d.x(), d.z()), std::atan2(d.y(), std::hypot(d.x(), d.z())));
  }
  return std::nullopt;
}

Eigen::Vector3d Unproject(MosaicProjection p, const Eigen::Vector2d& q) {
  switch (p) {
    case MosaicProjection::kReference: return Eigen::Vector3d(q.x(), q.y(), 1.0).normalized();
    case MosaicProjection::kCylindrical:
      return Eigen::Vector3d(std::sin(q.x()), q.y(), std::cos(q.x())).normalized();
    case MosaicProjection::kSpherical:
      return Eigen::Vector3d(std::sin(q.x()) * std::cos(q.y()), std::sin(q.y()), std::cos(q.x()) * std::cos(q.y()));
  }
  return Eigen::Vector3d::UnitZ();
}

bool Finite(const MosaicFrame& f) {
  return f.intrinsics.IsFinite() && f.ref_from_cam.allFinite() && f.intrinsics.fx > 0 && f.intrinsics.fy > 0;
}

}  // namespace

std::optional<Eigen::Vector2d> MosaicPixelFromRay(const MosaicGeometry& g, const Eigen::Vector3d& ray_ref) {
  auto q = Project(g.projection, g.ref0_from_ref * ray_ref);
  if (!q) return std::nullopt;
  return Eigen::Vector2d(g.focal_px * *q + g.origin_px);
}

Eigen::Vector3d RayFromMosaicPixel(const MosaicGeometry& g, const Eigen::Vector2d& pixel) {
  return g.ref0_from_ref.transpose() * Unproject(g.projection, (pixel - g.origin_px) / g.focal_px);
}

Result<Eigen::Vector2d> MosaicPixelFromFramePixel(const MosaicGeometry& g, const MosaicFrame& frame,
                                                  const Eigen::Vector2d& pixel) {
  auto u = UndistortPixel(frame.intrinsics, frame.distortion, pixel);
  if (!u) return std::unexpected(u.error());
  const Eigen::Vector3d cam = frame.intrinsics.K().inverse() * Eigen::Vector3d(u->point.x(), u->point.y(), 1.0);
  auto m = MosaicPixelFromRay(g, frame.ref_from_cam * cam);
  if (!m) return MakeError(Errc::kInvalidArgument, "the pixel's ray has no place in this projection");
  return *m;
}

Result<Mosaic> BuildMosaic(std::span<const MosaicFrame> frames, const MosaicOptions& options) {
  if (frames.empty()) return MakeError(Errc::kInvalidArgument, "a mosaic needs at least one frame");
  const int type = frames[0].image.type();
  for (size_t k = 0; k < frames.size(); ++k) {
    const MosaicFrame& f = frames[k];
    if (f.image.empty() || (f.image.type() != CV_8UC1 && f.image.type() != CV_8UC3) || f.image.type() != type)
      return MakeError(Errc::kInvalidArgument, "frame " + std::to_string(k) + ": expected an 8-bit image of the reference's type");
    if (!Finite(f)) return MakeError(Errc::kInvalidArgument, "frame " + std::to_string(k) + ": non-finite or non-positive calibration");
    if (auto v = ValidateDistortion(f.distortion); !v) return std::unexpected(v.error());
  }
  if (!(std::isfinite(options.focal_px)) || options.max_side_px < 1)
    return MakeError(Errc::kInvalidArgument, "bad mosaic options");

  MosaicGeometry g;
  g.projection = options.projection;
  g.focal_px = options.focal_px > 0 ? options.focal_px : frames[0].intrinsics.fx;
  g.ref0_from_ref = frames[0].ref_from_cam.transpose();

  // Extent: the projections of each frame's border (undistorted), in projection units.
  double lo_x = std::numeric_limits<double>::infinity(), lo_y = lo_x, hi_x = -lo_x, hi_y = -lo_x;
  for (size_t k = 0; k < frames.size(); ++k) {
    const MosaicFrame& f = frames[k];
    const double w = f.image.cols, h = f.image.rows;
    for (int i = 0; i <= 32; ++i) {
      const double t = i / 32.0;
      for (const Eigen::Vector2d& p : {Eigen::Vector2d(t * w, 0), Eigen::Vector2d(t * w, h), Eigen::Vector2d(0, t * h),
                                       Eigen::Vector2d(w, t * h)}) {
        auto u = UndistortPixel(f.intrinsics, f.distortion, p);
        if (!u) return std::unexpected(u.error());
        const Eigen::Vector3d cam = f.intrinsics.K().inverse() * Eigen::Vector3d(u->point.x(), u->point.y(), 1.0);
        auto q = Project(g.projection, g.ref0_from_ref * f.ref_from_cam * cam);
        if (!q || (g.projection == MosaicProjection::kReference && (g.ref0_from_ref * f.ref_from_cam * cam).z() < 0.05 * cam.norm()))
          return MakeError(Errc::kInvalidArgument, "frame " + std::to_string(k) +
                                                       " reaches 90 degrees from the reference: use a cylindrical or spherical mosaic");
        lo_x = std::min(lo_x, q->x()), hi_x = std::max(hi_x, q->x());
        lo_y = std::min(lo_y, q->y()), hi_y = std::max(hi_y, q->y());
      }
    }
  }
  const double wx = std::ceil(g.focal_px * (hi_x - lo_x)) + 2, wy = std::ceil(g.focal_px * (hi_y - lo_y)) + 2;
  if (!(wx <= options.max_side_px && wy <= options.max_side_px))
    return MakeError(Errc::kInvalidArgument, "the mosaic would be " + std::to_string(static_cast<long>(wx)) + " x " +
                                                 std::to_string(static_cast<long>(wy)) + " px, over max_side_px");
  g.width = static_cast<int>(wx);
  g.height = static_cast<int>(wy);
  g.origin_px = Eigen::Vector2d(1.0 - g.focal_px * lo_x, 1.0 - g.focal_px * lo_y);

  const int channels = frames[0].image.channels();
  cv::Mat sum(g.height, g.width, CV_32FC(channels), cv::Scalar::all(0));
  cv::Mat count(g.height, g.width, CV_32FC1, cv::Scalar(0));
  // Rays of the mosaic pixels, once.
  std::vector<Eigen::Vector3d> rays(static_cast<size_t>(g.width) * g.height);
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x) rays[static_cast<size_t>(y) * g.width + x] = RayFromMosaicPixel(g, FromOpenCvPixel({x, y}));
  cv::Mat map_x(g.height, g.width, CV_32FC1), map_y(g.height, g.width, CV_32FC1);
  for (const MosaicFrame& f : frames) {
    const Eigen::Matrix3d cam_from_ref = f.ref_from_cam.transpose();
    const double w = f.image.cols, h = f.image.rows;
    // Rays beyond the undistorted radius of the frame's farthest corner are outside it; testing
    // that first keeps a folding model (k1 < 0 far out) from mapping them back inside.
    double r_max = 0.0;
    for (const Eigen::Vector2d& corner : {Eigen::Vector2d(0, 0), Eigen::Vector2d(w, 0), Eigen::Vector2d(0, h), Eigen::Vector2d(w, h)}) {
      auto u = UndistortPixel(f.intrinsics, f.distortion, corner);
      if (!u) return std::unexpected(u.error());
      r_max = std::max(r_max, (f.intrinsics.K().inverse() * Eigen::Vector3d(u->point.x(), u->point.y(), 1.0)).head<2>().norm());
    }
    cv::Mat valid(g.height, g.width, CV_8UC1, cv::Scalar(0));
    for (int y = 0; y < g.height; ++y) {
      float* mx = map_x.ptr<float>(y);
      float* my = map_y.ptr<float>(y);
      uint8_t* ok = valid.ptr<uint8_t>(y);
      for (int x = 0; x < g.width; ++x) {
        const Eigen::Vector3d c = cam_from_ref * rays[static_cast<size_t>(y) * g.width + x];
        mx[x] = my[x] = -1e6f;
        if (c.z() <= 1e-6 || std::hypot(c.x() / c.z(), c.y() / c.z()) > r_max * 1.001) continue;
        const Eigen::Vector2d d = DistortPixel(f.intrinsics, f.distortion,
                                               (f.intrinsics.K() * (c / c.z())).head<2>());
        // cv::remap samples at OpenCV's pixel positions (centres at integers); a position outside
        // the outermost centres would be extrapolated.
        const Eigen::Vector2d s = ToOpenCvPixel(d);
        if (s.x() < 0.0 || s.y() < 0.0 || s.x() > w - 1.0 || s.y() > h - 1.0) continue;
        mx[x] = static_cast<float>(s.x());
        my[x] = static_cast<float>(s.y());
        ok[x] = 1;
      }
    }
    cv::Mat src, warped;
    f.image.convertTo(src, CV_32F);
    cv::remap(src, warped, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar::all(0));
    cv::add(sum, warped, sum, valid);
    cv::add(count, cv::Scalar(1.0), count, valid);
  }
  Mosaic out;
  out.geometry = g;
  cv::Mat denom;
  cv::max(count, 1.0, denom);
  if (channels == 3) cv::merge(std::vector<cv::Mat>{denom, denom, denom}, denom);
  cv::Mat avg;
  cv::divide(sum, denom, avg);
  avg.convertTo(out.image, type);
  count.convertTo(out.coverage, CV_8UC1);
  return out;
}

}  // namespace ptzcal::calib
