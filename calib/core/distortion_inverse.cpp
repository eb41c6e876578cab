#include "calib/core/distortion_inverse.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

namespace ptzcal::calib {
namespace {

// g(r) = c1 r + c2 r^2 + c3 r^3 on one piece of the model: what r f(r) is for models (7) and
// (12) (and (6) in r^2, which is handled separately).
struct RadialCubic {
  double c1 = 1.0, c2 = 0.0, c3 = 0.0;
  double Value(double r) const { return r * (c1 + r * (c2 + r * c3)); }
  double Derivative(double r) const { return c1 + r * (2.0 * c2 + r * 3.0 * c3); }
};

// The roots of c0 + c1 x + c2 x^2 in (lo, hi], smallest first; the stable form of the quadratic
// formula so that a tiny c2 does not cancel.
std::optional<double> SmallestQuadraticRootIn(double c0, double c1, double c2, double lo,
                                              double hi) {
  std::array<double, 2> roots{};
  int n = 0;
  if (c2 == 0.0) {
    if (c1 != 0.0) roots[n++] = -c0 / c1;
  } else {
    const double disc = c1 * c1 - 4.0 * c2 * c0;
    if (disc < 0.0) return std::nullopt;
    const double q = -0.5 * (c1 + std::copysign(std::sqrt(disc), c1));
    if (q != 0.0) {
      roots[n++] = q / c2;
      roots[n++] = c0 / q;
    } else {
      roots[n++] = 0.0;  // c1 = 0 and c0 = 0
    }
  }
  std::optional<double> best;
  for (int i = 0; i < n; ++i) {
    if (roots[i] > lo && roots[i] <= hi && (!best || roots[i] < *best)) best = roots[i];
  }
  return best;
}

// Real roots of t^3 + a t^2 + b t + c (Cardano with the cancellation-free choice of cube root
// for one real root, the trigonometric form for three), each polished by one Newton step.
int RealCubicRoots(double a, double b, double c, std::array<double, 3>* roots) {
  const double p = b - a * a / 3.0;
  const double q = 2.0 * a * a * a / 27.0 - a * b / 3.0 + c;
  const double delta = 0.25 * q * q + p * p * p / 27.0;
  int n = 0;
  if (delta > 0.0) {
    const double big = -std::copysign(std::cbrt(0.5 * std::abs(q) + std::sqrt(delta)), q);
    const double small = big != 0.0 ? -p / (3.0 * big) : 0.0;
    (*roots)[n++] = big + small;
  } else if (p == 0.0) {
    (*roots)[n++] = 0.0;  // triple root (q = 0 too)
  } else {
    const double m = 2.0 * std::sqrt(-p / 3.0);
    const double arg = std::clamp(3.0 * q / (p * m), -1.0, 1.0);
    const double theta = std::acos(arg) / 3.0;
    for (int k = 0; k < 3; ++k)
      (*roots)[n++] = m * std::cos(theta - 2.0 * std::numbers::pi * k / 3.0);
  }
  for (int i = 0; i < n; ++i) {
    double t = (*roots)[i] - a / 3.0;
    const double f = t * (t * (t + a) + b) + c;
    const double df = t * (3.0 * t + 2.0 * a) + b;
    if (df != 0.0) t -= f / df;
    (*roots)[i] = t;
  }
  return n;
}

// The smallest root of g(r) = rd in [lo, hi] (hi may be infinite). With r = rd / t the equation
// c3 r^3 + c2 r^2 + c1 r = rd becomes the monic t^3 - c1 t^2 - c2 rd t - c3 rd^2 = 0, whose
// coefficients stay bounded when c3 -> 0 (where the cubic in r degenerates to a quadratic and
// Cardano in r loses every digit); the smallest r is the largest admissible t > 0. The root is
// polished by Newton steps in r, which only removes rounding.
std::optional<double> SolveRadialCubic(const RadialCubic& g, double rd, double lo, double hi) {
  std::array<double, 3> t{};
  const int n = RealCubicRoots(-g.c1, -g.c2 * rd, -g.c3 * rd * rd, &t);
  // Rounding can put the root of a segment a hair outside its own interval.
  const double slack = 1e-9 * std::max(1.0, rd);
  std::optional<double> best;
  for (int i = 0; i < n; ++i) {
    if (!(t[i] > 0.0)) continue;
    const double r = rd / t[i];
    if (!std::isfinite(r) || r < lo - slack || r > hi + slack) continue;
    if (!best || r < *best) best = r;
  }
  if (!best) return std::nullopt;
  double r = *best;
  for (int i = 0; i < 3; ++i) {
    const double dg = g.Derivative(r);
    if (!(dg > 0.0)) break;
    const double next = r - (g.Value(r) - rd) / dg;
    if (!std::isfinite(next) || next == r) break;
    r = next;
  }
  return r;
}

// The two cubic pieces of the piecewise model, from (f1, d1, f2) by eq (14).
void PiecewiseCubics(const Distortion& d, RadialCubic* first, RadialCubic* second, double* r1) {
  const PiecewiseSegments<double> s = PiecewiseFromKnots(d.coeffs.data(), d.r2);
  *first = {s.a0, s.a1, s.a2};
  *second = {s.b0, s.b1, s.b2};
  *r1 = s.r1;
}

// Safeguarded Newton for model (6): g(r) = r + k1 r^3 + k2 r^5 is increasing on [0, hi] and
// g(hi) >= rd, so the bracket [lo, hi] always holds the root and a Newton step that leaves it is
// replaced by bisection.
Result<double> SolvePoly(const Distortion& d, double rd, double hi, const UndistortOptions& options) {
  double lo = 0.0;
  double r = std::clamp(rd, lo, hi);
  for (int it = 0; it < options.max_iterations; ++it) {
    const double residual = DistortedRadius(d, r) - rd;
    if (residual == 0.0) return r;
    if (residual > 0.0) {
      hi = r;
    } else {
      lo = r;
    }
    const double dg = DistortedRadiusDerivative(d, r);
    double next = dg > 0.0 ? r - residual / dg : lo - 1.0;
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    if (std::abs(next - r) <= options.tolerance) return next;
    r = next;
  }
  return MakeError(Errc::kNoConvergence,
                   "model (6) undistortion of r_d = " + std::to_string(rd) + " did not reach " +
                       std::to_string(options.tolerance) + " in " +
                       std::to_string(options.max_iterations) + " iterations");
}

}  // namespace

Result<void> ValidateDistortion(const Distortion& distortion) {
  switch (distortion.model) {
    case DistortionModel::kNone:
    case DistortionModel::kPoly:
    case DistortionModel::kAnalytic:
    case DistortionModel::kPiecewise:
      break;
    default:
      return MakeError(Errc::kInvalidArgument, "unknown distortion model");
  }
  for (int i = 0; i < NumDistortionCoeffs(distortion.model); ++i) {
    if (!std::isfinite(distortion.coeffs[i]))
      return MakeError(Errc::kNonFinite, "distortion coefficient " + std::to_string(i) +
                                             " of model " +
                                             std::string(ToString(distortion.model)) +
                                             " is not finite");
  }
  if (distortion.model == DistortionModel::kPiecewise &&
      !(std::isfinite(distortion.r2) && distortion.r2 > 0.0))
    return MakeError(Errc::kInvalidArgument,
                     "piecewise model needs a finite r2 > 0, got " + std::to_string(distortion.r2));
  return {};
}

double DistortedRadius(const Distortion& distortion, double r) {
  return r * RadialFactor(distortion.model, distortion.coeffs.data(), r, distortion.r2);
}

double DistortedRadiusDerivative(const Distortion& distortion, double r) {
  const auto& c = distortion.coeffs;
  switch (distortion.model) {
    case DistortionModel::kNone:
      return 1.0;
    case DistortionModel::kPoly: {
      const double rr = r * r;
      return 1.0 + 3.0 * c[0] * rr + 5.0 * c[1] * rr * rr;
    }
    case DistortionModel::kAnalytic:
      return RadialCubic{1.0, c[0], c[1]}.Derivative(r);
    case DistortionModel::kPiecewise: {
      RadialCubic first, second;
      double r1 = 0.0;
      PiecewiseCubics(distortion, &first, &second, &r1);
      return r <= r1 ? first.Derivative(r) : second.Derivative(r);
    }
  }
  return 1.0;
}

std::optional<double> FirstTurningRadius(const Distortion& distortion) {
  const auto& c = distortion.coeffs;
  constexpr double kInf = std::numeric_limits<double>::infinity();
  switch (distortion.model) {
    case DistortionModel::kNone:
      return std::nullopt;
    case DistortionModel::kPoly: {
      // g'(r) = 1 + 3 k1 s + 5 k2 s^2 with s = r^2.
      const auto s = SmallestQuadraticRootIn(1.0, 3.0 * c[0], 5.0 * c[1], 0.0, kInf);
      if (!s) return std::nullopt;
      return std::sqrt(*s);
    }
    case DistortionModel::kAnalytic:
      return SmallestQuadraticRootIn(1.0, 2.0 * c[0], 3.0 * c[1], 0.0, kInf);
    case DistortionModel::kPiecewise: {
      RadialCubic first, second;
      double r1 = 0.0;
      PiecewiseCubics(distortion, &first, &second, &r1);
      if (auto r = SmallestQuadraticRootIn(first.c1, 2.0 * first.c2, 3.0 * first.c3, 0.0, r1))
        return r;
      return SmallestQuadraticRootIn(second.c1, 2.0 * second.c2, 3.0 * second.c3, r1, kInf);
    }
  }
  return std::nullopt;
}

Result<UndistortedRadius> UndistortRadius(const Distortion& distortion, double rd,
                                          const UndistortOptions& options) {
  if (auto ok = ValidateDistortion(distortion); !ok) return std::unexpected(ok.error());
  if (!std::isfinite(rd)) return MakeError(Errc::kNonFinite, "distorted radius is not finite");
  if (rd < 0.0) return MakeError(Errc::kInvalidArgument, "distorted radius is negative");
  if (distortion.model == DistortionModel::kPoly &&
      (!(options.max_iterations > 0) || !(options.tolerance > 0.0)))
    return MakeError(Errc::kInvalidArgument,
                     "undistortion needs max_iterations > 0 and a tolerance > 0");
  if (rd == 0.0 || distortion.model == DistortionModel::kNone) return UndistortedRadius{rd, false};

  const std::optional<double> turning = FirstTurningRadius(distortion);
  if (turning && rd >= DistortedRadius(distortion, *turning)) {
    return MakeError(Errc::kNotInvertible,
                     "r f(r) of model " + std::string(ToString(distortion.model)) +
                         " reaches at most " +
                         std::to_string(DistortedRadius(distortion, *turning)) + " (at r = " +
                         std::to_string(*turning) + "), below the distorted radius " +
                         std::to_string(rd));
  }
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const double hi = turning.value_or(kInf);
  const auto& c = distortion.coeffs;

  switch (distortion.model) {
    case DistortionModel::kNone:
      break;
    case DistortionModel::kPoly: {
      double bracket_hi = hi;
      if (!turning) {
        // Increasing everywhere: grow the bracket until it holds the root.
        bracket_hi = std::max(rd, 1e-300);
        for (int i = 0; i < 64 && DistortedRadius(distortion, bracket_hi) < rd; ++i)
          bracket_hi *= 2.0;
        if (!(DistortedRadius(distortion, bracket_hi) >= rd))
          return MakeError(Errc::kNotInvertible, "no radius of model (6) reaches r_d");
      }
      auto r = SolvePoly(distortion, rd, bracket_hi, options);
      if (!r) return std::unexpected(r.error());
      return UndistortedRadius{*r, false};
    }
    case DistortionModel::kAnalytic: {
      const auto r = SolveRadialCubic(RadialCubic{1.0, c[0], c[1]}, rd, 0.0, hi);
      if (!r) break;
      return UndistortedRadius{*r, false};
    }
    case DistortionModel::kPiecewise: {
      RadialCubic first, second;
      double r1 = 0.0;
      PiecewiseCubics(distortion, &first, &second, &r1);
      std::optional<double> r;
      if (rd <= first.Value(r1)) {
        r = SolveRadialCubic(first, rd, 0.0, std::min(r1, hi));
      } else {
        r = SolveRadialCubic(second, rd, r1, hi);
      }
      if (!r) break;
      return UndistortedRadius{*r, *r > distortion.r2};
    }
  }
  return MakeError(Errc::kNotInvertible, "no root of r f(r) = r_d on the first increasing branch");
}

Eigen::Vector2d DistortNormalizedPoint(const Distortion& distortion, const Eigen::Vector2d& x) {
  Eigen::Vector2d xd;
  DistortNormalized(distortion.model, distortion.coeffs.data(), distortion.r2, x.x(), x.y(),
                    &xd.x(), &xd.y());
  return xd;
}

Result<UndistortedPoint> UndistortNormalizedPoint(const Distortion& distortion,
                                                  const Eigen::Vector2d& xd,
                                                  const UndistortOptions& options) {
  if (!xd.allFinite()) return MakeError(Errc::kNonFinite, "distorted point is not finite");
  const double rd = xd.norm();
  auto r = UndistortRadius(distortion, rd, options);
  if (!r) return std::unexpected(r.error());
  if (rd == 0.0) return UndistortedPoint{Eigen::Vector2d::Zero(), false};
  return UndistortedPoint{xd * (r->r / rd), r->extrapolated};
}

namespace {

Result<void> ValidateIntrinsics(const Intrinsics& k) {
  if (!k.IsFinite()) return MakeError(Errc::kNonFinite, "intrinsics are not finite");
  if (k.fx == 0.0 || k.fy == 0.0)
    return MakeError(Errc::kInvalidArgument, "intrinsics have a zero focal length");
  return {};
}

Eigen::Vector2d PixelToNormalized(const Intrinsics& k, const Eigen::Vector2d& px) {
  const double y = (px.y() - k.cy) / k.fy;
  const double x = (px.x() - k.cx - k.skew * y) / k.fx;
  return {x, y};
}

Eigen::Vector2d NormalizedToPixel(const Intrinsics& k, const Eigen::Vector2d& x) {
  return {k.fx * x.x() + k.skew * x.y() + k.cx, k.fy * x.y() + k.cy};
}

}  // namespace

Eigen::Vector2d DistortPixel(const Intrinsics& intrinsics, const Distortion& distortion,
                             const Eigen::Vector2d& pixel) {
  return NormalizedToPixel(intrinsics,
                           DistortNormalizedPoint(distortion, PixelToNormalized(intrinsics, pixel)));
}

Result<UndistortedPoint> UndistortPixel(const Intrinsics& intrinsics, const Distortion& distortion,
                                        const Eigen::Vector2d& distorted_pixel,
                                        const UndistortOptions& options) {
  if (auto ok = ValidateIntrinsics(intrinsics); !ok) return std::unexpected(ok.error());
  auto x = UndistortNormalizedPoint(distortion, PixelToNormalized(intrinsics, distorted_pixel),
                                    options);
  if (!x) return std::unexpected(x.error());
  return UndistortedPoint{NormalizedToPixel(intrinsics, x->point), x->extrapolated};
}

Result<InvertibilityReport> CheckInvertible(const Distortion& distortion,
                                            const Intrinsics& intrinsics,
                                            const ImageSize& image_size) {
  if (auto ok = ValidateDistortion(distortion); !ok) return std::unexpected(ok.error());
  if (auto ok = ValidateIntrinsics(intrinsics); !ok) return std::unexpected(ok.error());
  if (image_size.width <= 0 || image_size.height <= 0)
    return MakeError(Errc::kInvalidArgument, "image size must be positive");
  InvertibilityReport report;
  const double w = image_size.width, h = image_size.height;
  for (const Eigen::Vector2d& corner : {Eigen::Vector2d(0, 0), Eigen::Vector2d(w, 0),
                                       Eigen::Vector2d(0, h), Eigen::Vector2d(w, h)}) {
    report.max_distorted_radius =
        std::max(report.max_distorted_radius, PixelToNormalized(intrinsics, corner).norm());
  }
  report.turning_radius = FirstTurningRadius(distortion);
  if (report.turning_radius &&
      DistortedRadius(distortion, *report.turning_radius) <= report.max_distorted_radius) {
    return MakeError(
        Errc::kNotInvertible,
        "r f(r) of model " + std::string(ToString(distortion.model)) + " turns at r = " +
            std::to_string(*report.turning_radius) + " where it reaches " +
            std::to_string(DistortedRadius(distortion, *report.turning_radius)) +
            ", short of the image corner's distorted radius " +
            std::to_string(report.max_distorted_radius));
  }
  auto r = UndistortRadius(distortion, report.max_distorted_radius);
  if (!r) return std::unexpected(r.error());
  report.max_undistorted_radius = r->r;
  return report;
}

}  // namespace ptzcal::calib
