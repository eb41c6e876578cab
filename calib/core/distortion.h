// Radial distortion models of Ma, Chen & Moore, "An analytical piecewise radial distortion model
// for precision camera calibration": model (6) r(1 + k1 r^2 + k2 r^4), model (7)
// r(1 + k1 r + k2 r^2), and the two-segment C1 piecewise model (12)-(14).
//
// r is the radius of the *undistorted* point in normalised camera coordinates
// (x, y, 1) = K^-1 (u, v, 1); the distorted normalised point is (x f(r), y f(r)), so the distorted
// pixel is (u - cx) f(r) + cx, (v - cy) f(r) + cy (math notes, "Distortion models").
//
// Names on every command line and in every file: none, poly (6), analytic (7), piecewise (12).
// Coefficient order: poly and analytic (k1, k2); piecewise (f1, d1, f2) with r1 = r2 / 2, where r2
// (the outer radius, normalised units) is stored with the coefficients.
//
// This header holds the forward model, templated on the scalar so Ceres Jets pass through.
// Undistortion and the invertibility check live in distortion_inverse.h.
#pragma once

#include <array>
#include <cmath>
#include <optional>
#include <string_view>

namespace ptzcal::calib {

enum class DistortionModel { kNone, kPoly, kAnalytic, kPiecewise };

constexpr std::string_view ToString(DistortionModel m) {
  switch (m) {
    case DistortionModel::kNone: return "none";
    case DistortionModel::kPoly: return "poly";
    case DistortionModel::kAnalytic: return "analytic";
    case DistortionModel::kPiecewise: return "piecewise";
  }
  return "none";
}

inline std::optional<DistortionModel> ParseDistortionModel(std::string_view name) {
  if (name == "none") return DistortionModel::kNone;
  if (name == "poly") return DistortionModel::kPoly;
  if (name == "analytic") return DistortionModel::kAnalytic;
  if (name == "piecewise") return DistortionModel::kPiecewise;
  return std::nullopt;
}

constexpr int NumDistortionCoeffs(DistortionModel m) {
  switch (m) {
    case DistortionModel::kNone: return 0;
    case DistortionModel::kPoly: return 2;
    case DistortionModel::kAnalytic: return 2;
    case DistortionModel::kPiecewise: return 3;
  }
  return 0;
}

constexpr int kMaxDistortionCoeffs = 3;

struct Distortion {
  DistortionModel model = DistortionModel::kNone;
  // Unused trailing entries are zero. The identity is (0, 0) for poly/analytic and (1, 0, 1) for
  // piecewise (Ma et al. Section III's initial values).
  std::array<double, kMaxDistortionCoeffs> coeffs{0.0, 0.0, 0.0};
  double r2 = 0.0;  // piecewise only: outer radius of the second segment, normalised units

  static Distortion Identity(DistortionModel m, double r2 = 1.0) {
    Distortion d;
    d.model = m;
    if (m == DistortionModel::kPiecewise) d.coeffs = {1.0, 0.0, 1.0};
    d.r2 = (m == DistortionModel::kPiecewise) ? r2 : 0.0;
    return d;
  }
};

// Polynomial coefficients of the two segments of model (12), from (f1, d1, f2) by eq (14):
// segment 1 is a0 + a1 r + a2 r^2 on [0, r1], segment 2 is b0 + b1 r + b2 r^2 on (r1, r2].
template <typename T>
struct PiecewiseSegments {
  T a0, a1, a2, b0, b1, b2;
  double r1;
};

template <typename T>
PiecewiseSegments<T> PiecewiseFromKnots(const T* c, double r2) {
  const T& f1 = c[0];
  const T& d1 = c[1];
  const T& f2 = c[2];
  const double r1 = 0.5 * r2;
  PiecewiseSegments<T> s;
  s.r1 = r1;
  s.a0 = T(1.0);
  s.a1 = (T(-2.0) - T(r1) * d1 + T(2.0) * f1) / T(r1);
  s.a2 = (T(1.0) + T(r1) * d1 - f1) / T(r1 * r1);
  s.b2 = (f2 - f1 + T(r1) * d1 - T(r2) * d1) / T((r1 - r2) * (r1 - r2));
  s.b1 = d1 - T(2.0 * r1) * s.b2;
  s.b0 = f1 - d1 * T(r1) + s.b2 * T(r1 * r1);
  return s;
}

// f(r), the radial factor, for an undistorted normalised radius r >= 0. c points at
// NumDistortionCoeffs(model) coefficients. Beyond r2 the piecewise model extrapolates its second
// segment (callers that care flag such points, see distortion_inverse.h).
template <typename T>
T RadialFactor(DistortionModel model, const T* c, const T& r, double r2) {
  switch (model) {
    case DistortionModel::kNone:
      return T(1.0);
    case DistortionModel::kPoly: {
      const T rr = r * r;
      return T(1.0) + c[0] * rr + c[1] * rr * rr;
    }
    case DistortionModel::kAnalytic:
      return T(1.0) + c[0] * r + c[1] * r * r;
    case DistortionModel::kPiecewise: {
      const PiecewiseSegments<T> s = PiecewiseFromKnots(c, r2);
      if (r <= T(s.r1)) return s.a0 + s.a1 * r + s.a2 * r * r;
      return s.b0 + s.b1 * r + s.b2 * r * r;
    }
  }
  return T(1.0);
}

// Distorts a normalised point (x, y) in place of (xd, yd). Safe at r = 0 for Jets (no sqrt of 0).
template <typename T>
void DistortNormalized(DistortionModel model, const T* c, double r2, const T& x, const T& y,
                       T* xd, T* yd) {
  using std::sqrt;
  T f(1.0);
  if (model == DistortionModel::kPoly) {
    const T rr = x * x + y * y;
    f = T(1.0) + c[0] * rr + c[1] * rr * rr;
  } else if (model != DistortionModel::kNone) {
    const T rr = x * x + y * y;
    const T r = rr > T(0.0) ? T(sqrt(rr)) : T(0.0);
    f = RadialFactor(model, c, r, r2);
  }
  *xd = x * f;
  *yd = y * f;
}

}  // namespace ptzcal::calib
