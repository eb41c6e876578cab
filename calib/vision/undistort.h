// Per-pixel undistortion for the image front end: the inverse of the radial models of
// calib/core/distortion.h (Ma, Chen & Moore, models (6), (7) and (12)), found by a table of the
// monotonic map r -> r f(r) and a safeguarded Newton step, so that every output pixel of the
// frame renderer gets its exact undistorted ray and matched points can be undistorted before a
// homography is checked against the ground truth.
//
// This is the front end's own inverse, written while calib/core/distortion_inverse.h was not yet
// available (it appeared as this module was finished; moving the renderer onto it is a
// follow-up). It is tested against the forward model (round trip to 1e-9 px). Names differ from
// the core's (ApplyDistortion, UndistortPixels) so that argument-dependent lookup never makes a
// call ambiguous when both headers are included.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "calib/core/camera_model.h"
#include "calib/core/distortion.h"
#include "calib/core/error.h"

namespace ptzcal::calib::vision {

// Inverts rd = r f(r) for 0 <= rd <= max_distorted_radius (normalised units).
class RadialUndistorter {
 public:
  // Errors: kNonFinite (a coefficient or the radius), kInvalidArgument (negative radius, unknown
  // model, piecewise r2 <= 0), kNotInvertible (r f(r) stops increasing before it reaches
  // max_distorted_radius: the model folds the image over itself).
  static Result<RadialUndistorter> Create(const Distortion& distortion,
                                          double max_distorted_radius);

  // The undistorted radius r with r f(r) = rd. rd must be in [0, MaxDistortedRadius()];
  // kInvalidArgument otherwise (never NaN).
  Result<double> UndistortRadius(double rd) const;

  double MaxDistortedRadius() const { return max_rd_; }

 private:
  RadialUndistorter() = default;
  double Forward(double r, double* derivative) const;

  Distortion distortion_;
  double max_rd_ = 0.0;
  // g(r_i) = r_i f(r_i) on a uniform grid of r, strictly increasing, last entry >= max_rd_.
  std::vector<double> r_table_;
  std::vector<double> rd_table_;
};

// Distorted pixel of an undistorted pixel (both in the project's pixel convention).
Eigen::Vector2d ApplyDistortion(const Intrinsics& intrinsics, const Distortion& distortion,
                             const Eigen::Vector2d& undistorted_px);

// Undistorted pixel of a distorted one, for points anywhere within max_distorted_radius of the
// principal point (normalised units); use the radius of the farthest image corner. Same errors as
// RadialUndistorter::Create plus kInvalidArgument for a point beyond that radius.
Result<std::vector<Eigen::Vector2d>> UndistortPixels(const Intrinsics& intrinsics,
                                                     const Distortion& distortion,
                                                     const std::vector<Eigen::Vector2d>& pixels,
                                                     double max_distorted_radius);

// Radius (normalised units) of the farthest corner of an image from the principal point, with a
// margin of `margin_px` pixels: the range a RadialUndistorter for that image must cover.
double MaxNormalizedRadius(const Intrinsics& intrinsics, const ImageSize& size,
                           double margin_px = 2.0);

}  // namespace ptzcal::calib::vision
