#include "calib/vision/undistort.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace ptzcal::calib::vision {
namespace {

constexpr int kTableSteps = 2048;       // grid points per max_distorted_radius of r
constexpr int kMaxTableEntries = 1 << 17;  // covers r up to 64x the distorted radius

}  // namespace

double RadialUndistorter::Forward(double r, double* derivative) const {
  const auto& c = distortion_.coeffs;
  switch (distortion_.model) {
    case DistortionModel::kNone:
      *derivative = 1.0;
      return r;
    case DistortionModel::kPoly: {
      const double rr = r * r;
      *derivative = 1.0 + 3.0 * c[0] * rr + 5.0 * c[1] * rr * rr;
      return r * (1.0 + c[0] * rr + c[1] * rr * rr);
    }
    case DistortionModel::kAnalytic:
      *derivative = 1.0 + 2.0 * c[0] * r + 3.0 * c[1] * r * r;
      return r * (1.0 + c[0] * r + c[1] * r * r);
    case DistortionModel::kPiecewise: {
      const PiecewiseSegments<double> s = PiecewiseFromKnots(c.data(), distortion_.r2);
      const bool first = r <= s.r1;
      const double p0 = first ? s.a0 : s.b0;
      const double p1 = first ? s.a1 : s.b1;
      const double p2 = first ? s.a2 : s.b2;
      *derivative = p0 + 2.0 * p1 * r + 3.0 * p2 * r * r;
      return r * (p0 + p1 * r + p2 * r * r);
    }
  }
  *derivative = 1.0;
  return r;
}

Result<RadialUndistorter> RadialUndistorter::Create(const Distortion& distortion,
                                                    double max_distorted_radius) {
  if (!std::isfinite(max_distorted_radius) || !std::isfinite(distortion.r2))
    return MakeError(Errc::kNonFinite, "undistortion: non-finite radius");
  for (double c : distortion.coeffs)
    if (!std::isfinite(c)) return MakeError(Errc::kNonFinite, "undistortion: non-finite coefficient");
  if (max_distorted_radius <= 0.0)
    return MakeError(Errc::kInvalidArgument, "undistortion: the radius to cover must be positive");
  if (distortion.model == DistortionModel::kPiecewise && distortion.r2 <= 0.0)
    return MakeError(Errc::kInvalidArgument, "undistortion: piecewise model needs r2 > 0");

  RadialUndistorter u;
  u.distortion_ = distortion;
  u.max_rd_ = max_distorted_radius;
  const double dr = max_distorted_radius / kTableSteps;
  double unused = 0.0;
  u.r_table_.push_back(0.0);
  u.rd_table_.push_back(0.0);
  while (u.rd_table_.back() < max_distorted_radius) {
    if (static_cast<int>(u.r_table_.size()) >= kMaxTableEntries)
      return MakeError(Errc::kNotInvertible,
                       "undistortion: r f(r) grows too slowly to reach the image corner");
    const double r = u.r_table_.back() + dr;
    const double rd = u.Forward(r, &unused);
    if (!(rd > u.rd_table_.back()))
      return MakeError(Errc::kNotInvertible,
                       "undistortion: r f(r) stops increasing at r = " + std::to_string(r) +
                           " (distorted radius " + std::to_string(u.rd_table_.back()) +
                           ") before the image corner at " + std::to_string(max_distorted_radius));
    u.r_table_.push_back(r);
    u.rd_table_.push_back(rd);
  }
  return u;
}

Result<double> RadialUndistorter::UndistortRadius(double rd) const {
  if (!std::isfinite(rd) || rd < 0.0 || rd > max_rd_)
    return MakeError(Errc::kInvalidArgument,
                     "undistortion: distorted radius outside the range of the table");
  if (distortion_.model == DistortionModel::kNone) return rd;
  const auto it = std::upper_bound(rd_table_.begin(), rd_table_.end(), rd);
  const size_t hi = std::min<size_t>(static_cast<size_t>(it - rd_table_.begin()), rd_table_.size() - 1);
  const size_t lo = hi == 0 ? 0 : hi - 1;
  double a = r_table_[lo];
  double b = r_table_[hi];
  const double span = rd_table_[hi] - rd_table_[lo];
  double r = span > 0.0 ? a + (b - a) * (rd - rd_table_[lo]) / span : a;
  // Newton inside the bracket [a, b], falling back to bisection when a step leaves it. It
  // converges quadratically from the table's linear guess; the cap only guards round-off cycles.
  for (int iter = 0; iter < 30; ++iter) {
    double deriv = 0.0;
    const double g = Forward(r, &deriv) - rd;
    if (std::abs(g) <= 1e-16 * std::max(rd, 1e-3)) break;
    if (g > 0.0) b = r; else a = r;
    double next = (deriv > 0.0) ? r - g / deriv : 0.5 * (a + b);
    if (!(next >= a && next <= b)) next = 0.5 * (a + b);
    const bool converged = std::abs(next - r) <= 1e-15 * std::max(r, 1e-3);
    r = next;
    if (converged) break;
  }
  return r;
}

Result<RadialScaleTable> RadialScaleTable::Create(const RadialUndistorter& undistorter) {
  RadialScaleTable t;
  t.max_rd_ = undistorter.MaxDistortedRadius();
  t.inv_step_ = kNodes / t.max_rd_;
  t.scale_.resize(kNodes + 1);
  t.scale_[0] = undistorter.CentreScale();
  for (int i = 1; i <= kNodes; ++i) {
    const double rd = std::min(t.max_rd_, i * (t.max_rd_ / kNodes));
    auto r = undistorter.UndistortRadius(rd);
    if (!r) return std::unexpected(r.error());
    t.scale_[static_cast<size_t>(i)] = *r / rd;
  }
  return t;
}

Eigen::Vector2d ApplyDistortion(const Intrinsics& k, const Distortion& d, const Eigen::Vector2d& px) {
  const double y = (px.y() - k.cy) / k.fy;
  const double x = (px.x() - k.cx - k.skew * y) / k.fx;
  double xd = x;
  double yd = y;
  DistortNormalized(d.model, d.coeffs.data(), d.r2, x, y, &xd, &yd);
  return {k.fx * xd + k.skew * yd + k.cx, k.fy * yd + k.cy};
}

Result<std::vector<Eigen::Vector2d>> UndistortPixels(const Intrinsics& k, const Distortion& d,
                                                     const std::vector<Eigen::Vector2d>& pixels,
                                                     double max_distorted_radius) {
  if (!k.IsFinite() || k.fx == 0.0 || k.fy == 0.0)
    return MakeError(Errc::kInvalidArgument, "undistortion: intrinsics must be finite, fx, fy != 0");
  auto undistorter = RadialUndistorter::Create(d, max_distorted_radius);
  if (!undistorter) return std::unexpected(undistorter.error());
  std::vector<Eigen::Vector2d> out;
  out.reserve(pixels.size());
  for (const Eigen::Vector2d& px : pixels) {
    if (!px.allFinite()) return MakeError(Errc::kNonFinite, "undistortion: non-finite pixel");
    const double yd = (px.y() - k.cy) / k.fy;
    const double xd = (px.x() - k.cx - k.skew * yd) / k.fx;
    const double rd = std::hypot(xd, yd);
    auto r = undistorter->UndistortRadius(rd);
    if (!r) return std::unexpected(r.error());
    const double scale = rd > 0.0 ? *r / rd : 1.0;
    const double x = xd * scale;
    const double y = yd * scale;
    out.emplace_back(k.fx * x + k.skew * y + k.cx, k.fy * y + k.cy);
  }
  return out;
}

double MaxNormalizedRadius(const Intrinsics& k, const ImageSize& size, double margin_px) {
  double best = 0.0;
  for (double u : {-margin_px, size.width + margin_px})
    for (double v : {-margin_px, size.height + margin_px}) {
      const double y = (v - k.cy) / k.fy;
      const double x = (u - k.cx - k.skew * y) / k.fx;
      best = std::max(best, std::hypot(x, y));
    }
  return best;
}

}  // namespace ptzcal::calib::vision
