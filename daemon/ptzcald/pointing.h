// Pointing with a committed calibration: `center` (which reported pose brings the scene point seen
// at a distorted pixel of the current view to the principal point) and `project` (where the
// optical axis of another reported pose appears in the current view). The head's geometry comes
// from the record's head (docs/head.md; unpinned terms at their ideal values), the lens from the
// zoom model at the current raw zoom; the mathematics is calib/head/head_model.h.
#pragma once

#include <Eigen/Core>

#include <expected>
#include <optional>
#include <string>

#include "calib/head/head_model.h"
#include "daemon/core/calibration_record.h"
#include "drivers/ptz_driver.h"

namespace ptzcal::daemon {

struct PointingModel {
  calib::HeadGeometry head;
  calib::LensAt lens;
};

// The model at a raw zoom. Errors: no zoom settings, a zoom model that cannot be fitted.
std::expected<PointingModel, std::string> PointingModelAt(const CalibrationRecord& record, double zoom_raw);

struct CenterTarget {
  calib::ReportedPose target;
  // Distance (px) from the principal point at which the scene point is predicted to land once the
  // head is at the target rounded to its encoder step: what the head's resolution leaves.
  double predicted_residual_px = 0.0;
};

enum class CenterError { kPixelOutsideFrame, kNoSolution };

// pixel: distorted, ptzcal's convention (inside the frame means 0 <= u <= width, 0 <= v <= height).
std::expected<CenterTarget, std::pair<CenterError, std::string>> PlanCenter(const PointingModel& model,
                                                                          const drivers::PtzPosition& current,
                                                                          const Eigen::Vector2d& pixel,
                                                                          double pan_step_deg, double tilt_step_deg);

// Where the optical axis of reported pose `other` appears in the current view; nullopt outside it.
std::optional<Eigen::Vector2d> ProjectPose(const PointingModel& model, const drivers::PtzPosition& current,
                                           const calib::ReportedPose& other);

}  // namespace ptzcal::daemon
