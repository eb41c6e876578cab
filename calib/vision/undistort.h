// Per-pixel undistortion for the image front end: the inverse of the radial models of
// calib/core/distortion.h (Ma, Chen & Moore, models (6), (7) and (12)), found by a table of the
// monotonic map r -> r f(r) and a safeguarded Newton step, so that matched points can be
// undistorted exactly before a homography is checked against the ground truth, and the frame
// renderer's rays come from a dense table of that inverse (RadialScaleTable, within 1e-9).
//
// This is the front end's own inverse, written while calib/core/distortion_inverse.h was not yet
// available (it appeared as this module was finished; moving the renderer onto it is a
// follow-up). It is tested against the forward model (round trip to 1e-9 px). Names differ from
// the core's (ApplyDistortion, UndistortPixels) so that argument-dependent lookup never makes a
// call ambiguous when both headers are included.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cstddef>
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

  // The limit of r / rd at the centre, 1 / f(0): the slope of the inverse there.
  double CentreScale() const {
    double slope = 1.0;
    Forward(0.0, &slope);
    return 1.0 / slope;
  }

 private:
  RadialUndistorter() = default;
  double Forward(double r, double* derivative) const;

  Distortion distortion_;
  double max_rd_ = 0.0;
  // g(r_i) = r_i f(r_i) on a uniform grid of r, strictly increasing, last entry >= max_rd_.
  std::vector<double> r_table_;
  std::vector<double> rd_table_;
};

// The ratio r / rd of the undistorted to the distorted radius, tabulated on a uniform grid of rd
// and interpolated linearly: the frame renderer's per-sample undistortion, which the Newton step
// of RadialUndistorter would make most of a render's cost. Nodes come from
// RadialUndistorter::UndistortRadius; the ratio is smooth in rd for every model (its second
// derivative is of the order of the coefficients), so with kNodes nodes the interpolation error
// is below 1e-9 of the ratio (tested against the exact inverse): 1e-6 px at 1000 px from the
// principal point.
class RadialScaleTable {
 public:
  static constexpr int kNodes = 16384;
  // Same errors as RadialUndistorter::UndistortRadius at any node.
  static Result<RadialScaleTable> Create(const RadialUndistorter& undistorter);

  // r / rd at the distorted radius rd; kInvalidArgument outside [0, MaxDistortedRadius()].
  Result<double> Scale(double rd) const {
    if (!(rd >= 0.0 && rd <= max_rd_))
      return MakeError(Errc::kInvalidArgument,
                       "undistortion: distorted radius outside the range of the table");
    return ScaleInRange(rd);
  }
  // Scale for an rd the caller has checked is in [0, MaxDistortedRadius()] (the renderer checks
  // the ends of a row of sample points, where rd is largest, then reads the whole row).
  double ScaleInRange(double rd) const {
    const double x = rd * inv_step_;
    const size_t i = std::min(static_cast<size_t>(x), scale_.size() - 2);
    const double t = x - static_cast<double>(i);
    return scale_[i] + t * (scale_[i + 1] - scale_[i]);
  }
  double MaxDistortedRadius() const { return max_rd_; }

 private:
  RadialScaleTable() = default;
  double max_rd_ = 0.0;
  double inv_step_ = 0.0;
  std::vector<double> scale_;  // kNodes + 1 entries, rd = i * max_rd_ / kNodes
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
