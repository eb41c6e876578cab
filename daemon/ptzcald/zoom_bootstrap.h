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
// Inside the vision module (vision.h): the daemon reaches these through VisionModule.
#pragma once

#include <Eigen/Core>

#include <optional>
#include <string>

#include <opencv2/core/mat.hpp>

#include "calib/core/camera_model.h"
#include "calib/core/distortion.h"
#include "calib/vision/features.h"
#include "daemon/ptzcald/vision.h"

namespace ptzcal::daemon {

// The features every bootstrap measurement uses (those of the self-calibration front end).
calib::Result<calib::vision::Features> BootstrapFeatures(const cv::Mat& grey);

// `from` at reported pose (pan0, tilt0), `to` at (pan1, tilt1), same zoom. principal_point is the
// current estimate (the image centre at the first setting). Orientation: calib/core/rotation.h.
ProbeMeasurement MeasureProbe(const calib::vision::Features& from, const calib::vision::Features& to,
                              calib::ImageSize size, const Eigen::Vector2d& principal_point, double pan0_deg,
                              double tilt0_deg, double pan1_deg, double tilt1_deg);

// `from` is at a calibrated setting (its intrinsics and distortion), `to` at the next zoom, the
// head still. Registration failures (too large a step for the frames to match) are reported, not
// errors: the caller inserts an intermediate step.
ZoomStepMeasurement MeasureZoomStep(const calib::vision::Features& from, const calib::vision::Features& to,
                                    calib::ImageSize size, const calib::Intrinsics& from_intrinsics,
                                    const calib::Distortion& from_distortion);

}  // namespace ptzcal::daemon
