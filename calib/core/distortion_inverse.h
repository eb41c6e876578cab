// Undistortion for the radial models of calib/core/distortion.h (Ma, Chen & Moore, "An analytical
// piecewise radial distortion model for precision camera calibration"): model (6) by a safeguarded
// Newton iteration (the paper's Section I: it has no closed-form inverse), model (7) in closed form
// by the cubic of Section II-B, the piecewise model (12)-(14) in closed form per segment (Section
// III: each segment is a model-(7)-like quadratic). Also the invertibility check (is r f(r)
// monotonic over the radii an image needs) and pixel-level helpers.
//
// Radii: r is the undistorted normalised radius, r_d = r f(r) the distorted one. Pixels:
// x = K^-1 (u, v, 1), the distorted pixel is K (x f(r), y f(r), 1) (math notes, "Distortion
// models"), which is (u - cx) f(r) + cx, (v - cy) f(r) + cy also with skew.
//
// Root choice: r f(r) = r_d has in general several real roots. The one wanted is the smallest
// non-negative r on the first increasing branch of r f(r) (the paper's "middle" root when the
// cubic has three: the first is at a negative radius, the third beyond the turning point). A r_d
// that no point before the first turning point reaches is not invertible (Errc::kNotInvertible),
// never answered with a root of a later branch.
#pragma once

#include <Eigen/Core>
#include <optional>

#include "calib/core/camera_model.h"
#include "calib/core/distortion.h"
#include "calib/core/error.h"

namespace ptzcal::calib {

struct UndistortOptions {
  // Model (6) only: Newton steps before Errc::kNoConvergence, and the step size (normalised
  // units) below which the iteration has converged.
  int max_iterations = 50;
  double tolerance = 1e-12;
};

// An undistorted radius and whether it lies beyond r2 of a piecewise model (where the second
// segment is extrapolated, Ma Section III defines the model on [0, r2] only).
struct UndistortedRadius {
  double r = 0.0;
  bool extrapolated = false;
};

struct UndistortedPoint {
  Eigen::Vector2d point = Eigen::Vector2d::Zero();  // normalised or pixel, as the function says
  bool extrapolated = false;
};

// Checks that a distortion is usable: finite coefficients, a known model, r2 > 0 for piecewise.
// Errc::kNonFinite or kInvalidArgument.
Result<void> ValidateDistortion(const Distortion& distortion);

// g(r) = r f(r), and its derivative g'(r), for r >= 0 (doubles; RadialFactor is the templated f).
double DistortedRadius(const Distortion& distortion, double r);
double DistortedRadiusDerivative(const Distortion& distortion, double r);

// The smallest r > 0 at which g'(r) = 0 (where r f(r) stops increasing), or nullopt when g is
// increasing on the whole half-line. The piecewise model is taken with its second segment
// extrapolated beyond r2.
std::optional<double> FirstTurningRadius(const Distortion& distortion);

// Solves r f(r) = rd for the undistorted radius on the first increasing branch. rd >= 0.
// Errors: kNonFinite/kInvalidArgument (bad input), kNotInvertible (rd beyond the maximum of the
// first branch), kNoConvergence (model (6) only: options.max_iterations reached).
Result<UndistortedRadius> UndistortRadius(const Distortion& distortion, double rd,
                                          const UndistortOptions& options = {});

// Normalised coordinates: (x, y) with f(r) applied / removed.
Eigen::Vector2d DistortNormalizedPoint(const Distortion& distortion, const Eigen::Vector2d& x);
Result<UndistortedPoint> UndistortNormalizedPoint(const Distortion& distortion,
                                                  const Eigen::Vector2d& xd,
                                                  const UndistortOptions& options = {});

// Pixel coordinates, through the intrinsics (with skew). The intrinsics must be finite with
// fx, fy != 0 (kInvalidArgument otherwise) for undistortion; distortion of a pixel assumes the same.
Eigen::Vector2d DistortPixel(const Intrinsics& intrinsics, const Distortion& distortion,
                             const Eigen::Vector2d& pixel);
Result<UndistortedPoint> UndistortPixel(const Intrinsics& intrinsics, const Distortion& distortion,
                                        const Eigen::Vector2d& distorted_pixel,
                                        const UndistortOptions& options = {});

// What the invertibility check found: the largest distorted normalised radius of the image (its
// farthest corner), the undistorted radius that maps onto it, and the first turning radius.
struct InvertibilityReport {
  double max_distorted_radius = 0.0;
  double max_undistorted_radius = 0.0;
  std::optional<double> turning_radius;
};

// Is r f(r) increasing over every radius the image needs, i.e. from 0 to the undistorted radius of
// the image corner farthest from the principal point (corners (0,0), (w,0), (0,h), (w,h))?
// kNotInvertible, with the turning radius in the message, when not; kInvalidArgument for a bad
// image size or intrinsics.
Result<InvertibilityReport> CheckInvertible(const Distortion& distortion,
                                            const Intrinsics& intrinsics,
                                            const ImageSize& image_size);

}  // namespace ptzcal::calib
