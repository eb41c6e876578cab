#include "calib/vision/homography_fit.h"

#include <cmath>
#include <limits>
#include <vector>

#include "calib/geometry/homography.h"

namespace ptzcal::calib::vision {

Result<Eigen::Matrix3d> FitHomography(std::span<const Eigen::Vector4d> pairs) {
  return HomographyFromPoints(pairs);
}

Result<Eigen::Matrix3d> FitHomographyFromLines(std::span<const LineCorrespondence> lines) {
  if (lines.size() < 4) return MakeError(Errc::kTooFewPoints, "homography: needs at least 4 lines");
  for (const auto& l : lines)
    if (!l.l0.allFinite() || !l.l1.allFinite()) return MakeError(Errc::kNonFinite, "homography: non-finite line");
  std::vector<LinePair> lp;
  for (const auto& l : lines) lp.push_back({l.l0, l.l1});
  return HomographyFromLines(lp);
}

double TransferError(const Eigen::Matrix3d& h, const Eigen::Vector4d& pair) {
  const Eigen::Vector3d x = h * Eigen::Vector3d(pair(0), pair(1), 1.0);
  if (std::abs(x.z()) < 1e-300) return std::numeric_limits<double>::infinity();
  const double du = x.x() / x.z() - pair(2);
  const double dv = x.y() / x.z() - pair(3);
  const double e = std::hypot(du, dv);
  return std::isfinite(e) ? e : std::numeric_limits<double>::infinity();
}

}  // namespace ptzcal::calib::vision
