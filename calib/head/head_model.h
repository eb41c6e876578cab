// The pan-tilt head's own geometry, in the surveyor's model of a two-axis instrument (the
// theodolite), and pointing with it: which direction of the head's base frame a distorted pixel of
// a reported pose sees, where a base direction appears, which reported pose brings a scene point
// to the principal point, and where the optical axis of another reported pose appears.
//
// Model (docs/head.md). The head reports pan p and tilt t (degrees, calib/core/rotation.h's
// convention). The true axis angles are
//      pan_true  = pan_scale  * p                    (encoder scale; pan has no offset: the base
//      tilt_true = tilt_scale * t + tilt_offset       frame's zero pan is the encoder's zero)
// and the camera's orientation in the base frame (y down along the pan axis, OpenCV axes) is
//      base_from_cam = R_y(pan_true) R_z(trunnion) R_x(tilt_true) R_y(collimation) R_z(camera_roll)
// with the rotations of calib/core/rotation.h:
//   - tilt_offset is the theodolite's vertical index error;
//   - collimation is the angle by which the optical axis misses the perpendicular to the tilt axis
//     (the horizontal collimation error);
//   - trunnion is the angle by which the tilt (trunnion) axis misses the perpendicular to the pan
//     axis (the trunnion-axis error);
//   - camera_roll turns the sensor about the optical axis.
// All terms at their ideal values (1, 1, 0, 0, 0, 0) give ref_from_cam = R_y(p) R_x(t), the
// bundle's physical head. A pixel is ptzcal's (origin at the top-left pixel corner, pixel centres
// at half-integers), distorted, through calib/core/camera_model.h and distortion.h.
#pragma once

#include <Eigen/Core>

#include <array>
#include <optional>
#include <string>

#include "calib/core/camera_model.h"
#include "calib/core/distortion.h"
#include "calib/core/error.h"
#include "calib/core/rotation.h"

namespace ptzcal::calib {

// Parameter order wherever the terms are packed (the Ceres block of calib/head/head_costs.h,
// HeadStddev, files): [pan_scale, tilt_scale, tilt_offset, collimation, trunnion, camera_roll];
// in a Ceres block the four angles are in radians.
inline constexpr int kNumHeadTerms = 6;
inline constexpr std::array<const char*, kNumHeadTerms> kHeadTermNames{
    "pan_scale", "tilt_scale", "tilt_offset_deg", "collimation_deg", "trunnion_deg", "camera_roll_deg"};

struct HeadGeometry {
  double pan_scale = 1.0;        // true pan = pan_scale * reported pan
  double tilt_scale = 1.0;       // true tilt = tilt_scale * reported tilt + tilt_offset_deg
  double tilt_offset_deg = 0.0;
  double collimation_deg = 0.0;
  double trunnion_deg = 0.0;
  double camera_roll_deg = 0.0;

  std::array<double, kNumHeadTerms> ToBlock() const;  // the Ceres block (angles in radians)
  static HeadGeometry FromBlock(const double* block);
  bool IsFinite() const;
  // The orientation of the camera in the base frame at a reported pose.
  Eigen::Matrix3d BaseFromCam(double reported_pan_deg, double reported_tilt_deg) const;
};

// base_from_cam at a reported pose (radians) for the Ceres block `head` (see kHeadTermNames).
// Templated so that Ceres Jets pass through.
template <typename T>
Eigen::Matrix<T, 3, 3> HeadBaseFromCam(const T* head, const T& reported_pan_rad, const T& reported_tilt_rad) {
  return RotY(T(head[0] * reported_pan_rad)) * RotZ(head[4]) * RotX(T(head[1] * reported_tilt_rad + head[2])) *
         RotY(head[3]) * RotZ(head[5]);
}

// The lens at one zoom position (e.g. a calib/zoom ZoomModel query, or one calibrated setting).
struct LensAt {
  ImageSize image_size;
  Intrinsics intrinsics;
  Distortion distortion;
};

struct ReportedPose {
  double pan_deg = 0.0;
  double tilt_deg = 0.0;
};

// Unit direction in the base frame seen at a distorted pixel of a reported pose. Errors:
// kNonFinite, kInvalidArgument (intrinsics), kNotInvertible (the pixel is beyond where the
// distortion can be undone).
Result<Eigen::Vector3d> DirectionOfPixel(const HeadGeometry& head, const LensAt& lens, const ReportedPose& pose,
                                         const Eigen::Vector2d& pixel);

// The distorted pixel at which a base-frame direction appears at a reported pose; nullopt when the
// direction is behind the camera. The pixel may lie outside the image (the caller decides).
std::optional<Eigen::Vector2d> PixelOfDirection(const HeadGeometry& head, const LensAt& lens, const ReportedPose& pose,
                                                const Eigen::Vector3d& direction);

// The reported pose whose optical axis (the ray through the principal point) is `direction`, in
// closed form: tilt from the direction's component along the pan axis, then pan. Of the pans that
// do it (360 deg apart), the one nearest `pan_hint_deg` (e.g. the current pan). Errors:
// kNonFinite; kInvalidArgument when no tilt in (-90, 90) deg reaches the direction (only possible
// within collimation/trunnion of the pan axis's poles); kInvalidArgument for a zero scale.
Result<ReportedPose> PoseCentring(const HeadGeometry& head, const Eigen::Vector3d& direction,
                                  double pan_hint_deg = 0.0);

// "Which reported pan/tilt brings the scene point seen at this distorted pixel of the current pose
// to the principal point": DirectionOfPixel then PoseCentring (pan nearest the current pan).
Result<ReportedPose> PoseCentringPixel(const HeadGeometry& head, const LensAt& lens, const ReportedPose& current,
                                       const Eigen::Vector2d& pixel);

// "Where does the optical axis of reported pose `other` appear in the current view": the distorted
// pixel of that axis seen from `current`; nullopt when it is behind the camera or outside the image
// (pixel centres at half-integers: inside means 0 <= u <= width and 0 <= v <= height).
std::optional<Eigen::Vector2d> ProjectOpticalAxis(const HeadGeometry& head, const LensAt& lens,
                                                  const ReportedPose& current, const ReportedPose& other);

// One standard deviation per head term (same units as HeadGeometry: scales unitless, angles in
// degrees), or nullopt with the reason when the data cannot pin it (held terms: "held at its
// configured value"). reason is empty when the term has a stddev.
struct HeadTermUncertainty {
  std::optional<double> stddev;
  std::string reason;
};
using HeadUncertainty = std::array<HeadTermUncertainty, kNumHeadTerms>;

}  // namespace ptzcal::calib
