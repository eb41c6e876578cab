// Exporters of one camera's calibration to the formats other tools load: OpenCV FileStorage YAML
// (cv::FileStorage, as written by OpenCV's calibration samples) and ROS camera_info YAML (the
// camera_calibration_parsers layout). The distortion models are Ma, Chen & Moore's (see
// calib/core/distortion.h); model (6) "poly" is OpenCV's and ROS's plumb_bob radial part exactly.
// For "analytic" (7) and "piecewise" (12), which neither tool has, the exporters write a
// least-squares fit of OpenCV's (k1, k2, k3) radial polynomial over the image, say so in a comment,
// and (OpenCV YAML only) keep the exact model under our own keys beside it. docs/output-formats.md
// describes every key.
//
// Both formats speak their consumer's pixel convention: pixel centres at integers, so the camera
// matrix (and ROS's projection matrix) carry cx - 0.5 and cy - 0.5 of ptzcal's intrinsics
// (calib/core/camera_model.h, ToOpenCvIntrinsics); the calibration given here is in ptzcal's.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "calib/core/camera_model.h"
#include "calib/core/distortion.h"
#include "calib/core/error.h"
#include "calib/io/atomic_file.h"

namespace ptzcal::calib::io {

// One standard deviation per intrinsic; a parameter that was held fixed (or is unobservable) has
// none.
struct IntrinsicsStddev {
  std::optional<double> fx, fy, skew, cx, cy;
};

struct CameraCalibrationExport {
  std::string camera_name = "camera";
  ImageSize image_size;
  Intrinsics intrinsics;
  Distortion distortion;                   // model kNone when there is no distortion estimate
  std::optional<IntrinsicsStddev> stddev;  // written as our own keys when present
  std::optional<double> rms_px;            // reprojection RMS, written as our own key when present
  // Written as "# warning: ..." comments at the top (e.g. a distortion that could not be
  // estimated and is written as the model's identity).
  std::vector<std::string> warnings;
};

// OpenCV's five-coefficient vector (k1, k2, p1, p2, k3) for a distortion. Exact for none and poly;
// for analytic and piecewise a linear least-squares fit of k1 r^2 + k2 r^4 + k3 r^6 to f(r) - 1 over
// undistorted radii from 0 to the image corner farthest from the principal point (200 samples).
// *max_fit_error_px (optional) receives the largest radial pixel error of the fit over those radii
// (0 for exact conversions).
struct OpenCvDistortion {
  double k1 = 0.0, k2 = 0.0, p1 = 0.0, p2 = 0.0, k3 = 0.0;
  bool exact = true;
  double max_fit_error_px = 0.0;
};
OpenCvDistortion ToOpenCvDistortion(const Distortion& distortion, const Intrinsics& intrinsics,
                                    const ImageSize& image_size);

// "%YAML:1.0" FileStorage text with camera_matrix (3x3 !!opencv-matrix, dt d),
// distortion_coefficients (5x1, k1 k2 p1 p2 k3), image_width, image_height, plus
// ptzcal_distortion_model, and for analytic/piecewise ptzcal_distortion_coefficients (1xN) and
// ptzcal_distortion_r2 (piecewise) beside a comment; ptzcal_stddev_* and rms_px when present.
std::string ToOpenCvYaml(const CameraCalibrationExport& calibration);

// ROS camera_info YAML: image_width, image_height, camera_name, camera_matrix (K),
// distortion_model "plumb_bob", distortion_coefficients D = [k1, k2, p1, p2, k3] (for poly exactly
// [k1, k2, 0, 0, 0]), rectification_matrix R = I, projection_matrix P = [K | 0].
std::string ToRosCameraInfo(const CameraCalibrationExport& calibration);

}  // namespace ptzcal::calib::io
