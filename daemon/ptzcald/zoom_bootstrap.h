// Measurements that bootstrap each zoom setting of a recalibration job before its ring of poses is
// planned, so that nothing in the plan assumes a zoom law or a field of view:
//  - a probe: one pure pan or tilt move of a reported angle from a reference frame; the image
//    motion of the principal point under the registered homography, over what the reported angles
//    predict for a unit focal length, is the focal length ("image shift over reported angle",
//    which is what pins the focal length at narrow fields); Kim & Hong's closed form (Section 2.3,
//    eqs 12-15, calib/pantilt/pan_tilt_closed_form.h) on the same matches is reported beside it;
//  - a zoom step: two frames at the same pose and different zoom; the pure-zoom fit x1 = s x0 + t
//    gives the focal ratio s and the zoom centre t / (1 - s), its fixed point, which is the
//    principal point (Kim & Hong Section 2.2: with zero rotation only the ratio is observable).
#pragma once

#include <Eigen/Core>

#include <optional>
#include <string>

#include <opencv2/core/mat.hpp>

#include "calib/core/camera_model.h"
#include "calib/core/distortion.h"
#include "calib/vision/features.h"

namespace ptzcal::daemon {

// The features every bootstrap measurement uses (those of the self-calibration front end).
calib::Result<calib::vision::Features> BootstrapFeatures(const cv::Mat& grey);

struct ProbeMeasurement {
  bool registered = false;
  std::string reason;            // why not, when !registered
  int inliers = 0;
  Eigen::Vector2d motion_px = Eigen::Vector2d::Zero();  // image motion of the principal point
  double motion_fraction = 0.0;  // |motion| over the frame's extent along it
  std::optional<double> focal_px;              // motion over the reported angles' prediction
  std::optional<double> closed_form_focal_px;  // Kim-Hong f0, when the rotation reveals it
};

// `from` at reported pose (pan0, tilt0), `to` at (pan1, tilt1), same zoom. principal_point is the
// current estimate (the image centre at the first setting). Orientation: calib/core/rotation.h.
ProbeMeasurement MeasureProbe(const calib::vision::Features& from, const calib::vision::Features& to,
                              calib::ImageSize size, const Eigen::Vector2d& principal_point, double pan0_deg,
                              double tilt0_deg, double pan1_deg, double tilt1_deg);

struct ZoomStepMeasurement {
  bool registered = false;
  std::string reason;
  int inliers = 0;
  double focal_ratio = 1.0;                                    // s = f(to) / f(from)
  // The fit's translation t: x_to = s x_from + t with x_from undistorted, t = c_to - s c_from for
  // principal points c. map_sd_px: the per-axis sd of the fitted map's value s p + t at a point p
  // near the principal point, i.e. what the step adds to the uncertainty of the principal point it
  // carries from `from` to `to` (from the fit's residuals, see MeasureZoomStep).
  Eigen::Vector2d translation_px = Eigen::Vector2d::Zero();
  Eigen::Vector2d map_sd_px = Eigen::Vector2d::Zero();
  // The zoom centre t / (1 - s), the map's fixed point: the principal point of a lens whose
  // principal point does not move with zoom. nullopt when s is too close to 1 to locate it.
  std::optional<Eigen::Vector2d> zoom_centre_px;
  // t + s c_from: the principal point at `to` given the one at `from` (exact whatever the lens
  // does with its centre; an error e at `from` becomes s e here).
  Eigen::Vector2d principal_point = Eigen::Vector2d::Zero();
  double rms_px = 0.0;                                          // of the pure-zoom fit
};

// `from` is at a calibrated setting (its intrinsics and distortion), `to` at the next zoom, the
// head still. Registration failures (too large a step for the frames to match) are reported, not
// errors: the caller inserts an intermediate step.
ZoomStepMeasurement MeasureZoomStep(const calib::vision::Features& from, const calib::vision::Features& to,
                                    calib::ImageSize size, const calib::Intrinsics& from_intrinsics,
                                    const calib::Distortion& from_distortion);

}  // namespace ptzcal::daemon
