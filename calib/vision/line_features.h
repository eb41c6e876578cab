// Line features for Kim & Hong, "Practical self-calibration of pan-tilt cameras", eqs 19-20
// (the refinement's lines): segments from OpenCV's line segment detector (cv::createLineSegmentDetector,
// available again in Debian's OpenCV 4.6), matched by proximity after the point homography, then
// least median of squares over the line matches with Hartley's quadrant sampling (Section 9 of
// "Self-calibration of stationary cameras", applied to segment midpoints), so that a refinement can
// use points and lines together.
//
// The matching error of a line pair under H is eq 19's term
//      e = ( d(l_1, H^-T l_0) + d(l_0, H^T l_1) ) / 2,
//      d(l_a, l_b) = sqrt( (l_b . e_a1)^2 + (l_b . e_a2)^2 ) / sqrt(l_b1^2 + l_b2^2)
// where e_a1, e_a2 are the endpoints of segment a. The converted text of eq 20 divides by
// (l_b1^2 + l_b2^2) without the square root; that is not invariant to the scale of l_b, so we read
// it as a conversion slip and use the point-to-line distance in pixels.
// All coordinates are in the project's pixel convention (OpenCV's + 0.5).
#pragma once

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include <vector>

#include "calib/core/error.h"
#include "calib/vision/robust_homography.h"

namespace ptzcal::calib::vision {

struct LineSegment {
  Eigen::Vector2d p0 = Eigen::Vector2d::Zero();
  Eigen::Vector2d p1 = Eigen::Vector2d::Zero();
  double Length() const { return (p1 - p0).norm(); }
  Eigen::Vector2d Midpoint() const { return 0.5 * (p0 + p1); }
  // Homogeneous line through both endpoints, scaled so that a^2 + b^2 = 1.
  Eigen::Vector3d Line() const;
};

struct LineDetectOptions {
  // Shorter segments are dropped: their direction is poorly localised, and minimal sets of
  // short lines fit loose homographies (on rendered frames 25 px gave a 3x larger grid error).
  double min_length_px = 40.0;
  int max_segments = 1000;      // longest kept
  // Gaussian pre-smoothing (symmetric, so edges do not move): LSD groups pixels by gradient
  // direction, which fine texture next to an edge scatters; 0 disables.
  double blur_sigma_px = 1.2;
};

// Errors: kInvalidArgument for an empty or non-8-bit image.
Result<std::vector<LineSegment>> DetectLineSegments(const cv::Mat& image, const LineDetectOptions& options);

struct LineMatchOptions {
  double max_distance_px = 3.0;  // eq 19 error under the point homography
  double max_angle_deg = 3.0;    // between the mapped segment 0 and segment 1
  double min_overlap = 0.5;      // overlap along the line / shorter segment length
};

struct LineMatch {
  int index0 = 0;
  int index1 = 0;
  double error_px = 0.0;  // eq 19 term under the homography used for matching
};

// Kim-Hong's proximity rule: segment 0 mapped by h_1_from_0 is paired with the nearest segment 1
// of similar direction that overlaps it, both ways (mutual nearest). Errors: kNonFinite for a
// non-finite h.
Result<std::vector<LineMatch>> MatchLinesByProximity(const std::vector<LineSegment>& segments0,
                                                     const std::vector<LineSegment>& segments1,
                                                     const Eigen::Matrix3d& h_1_from_0,
                                                     const LineMatchOptions& options);

// Eq 19's term for one pair under h (px); +infinity when h is singular or maps to infinity.
double LineMatchError(const Eigen::Matrix3d& h_1_from_0, const LineSegment& s0, const LineSegment& s1);

// LMedS over line matches: minimal sets of four line pairs, one from each quadrant set of the
// segment midpoints in image 0, least median of LineMatchError, rejection over
// lmeds_reject_factor times the median, final DLT over the inlier lines (homography_fit.h). The
// verdict fields mean what they mean for points (robust_homography.h); inlier_rms_px is the RMS of
// LineMatchError over the inliers, coverage uses the midpoints. Uses the LMedS fields of options
// (the method field is ignored). Errors: kNonFinite, kInvalidArgument (an index out of range).
Result<RobustHomography> EstimateLineHomographyLmeds(const std::vector<LineSegment>& segments0,
                                                     const std::vector<LineSegment>& segments1,
                                                     const std::vector<LineMatch>& matches,
                                                     const RobustHomographyOptions& options);

}  // namespace ptzcal::calib::vision
