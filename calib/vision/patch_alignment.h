// Sub-pixel photometric alignment of one patch between two frames: Lucas-Kanade / Gauss-Newton
// image alignment (Lucas & Kanade 1981; Baker & Matthews, "Lucas-Kanade 20 years on", Sections 3
// and 4: additive updates with the Jacobian taken from the template's gradient, as in Hager and
// Belhumeur's method), with the shape of the warp given (a local affine map from a solved camera
// model) and only the patch's position in the target frame, a gain and a bias estimated.
//
// Why: a feature detector places a point where its own response peaks on its own resampled view
// (scale-space level, blur, distortion of that frame), so two detections of one scene point differ
// by an error that is not the sensor noise and varies smoothly over the image. Aligning the grey
// levels of one frame's patch with the other frame, under the geometry already solved, measures
// the same scene point in both to the precision the texture and the noise allow, and says how
// precise that is (the Gauss-Newton covariance of the position, scaled by the residual variance).
//
// Pixel convention: the project's (origin at the top-left pixel corner, pixel centres at
// half-integers, calib/core/camera_model.h); image row r, column c holds the value at (c + 0.5,
// r + 0.5), and values in between are Keys' cubic convolution of the samples (patch_alignment.cpp
// says why not bilinear). A template centred on a pixel centre is the image's own samples.
#pragma once

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

namespace ptzcal::calib::vision {

struct PatchAlignOptions {
  // The patch: (2 half_width + 1)^2 samples one template pixel apart, centred on the point.
  int half_width = 7;
  int max_iterations = 20;
  // Converged when the position moves by less than this in one step.
  double step_tolerance_px = 1e-8;
  // A result further than this from the start is refused (the start is a detection that already
  // matched; a larger move means the alignment slid to another structure).
  double max_shift_px = 2.0;
  // The covariance of the result (PatchAlignment::covariance; zero when off): one more pass over
  // the patch.
  bool compute_covariance = true;
};

struct PatchAlignment {
  bool ok = false;  // converged, inside both images, well conditioned, within max_shift_px
  Eigen::Vector2d position = Eigen::Vector2d::Zero();   // in the target frame, project pixels
  // Covariance of `position`, px^2, for independent pixel noise of one variance in both images
  // (estimated from the residuals), through the interpolation that makes neighbouring residuals
  // share pixels (patch_alignment.cpp); the gain and bias marginalised.
  Eigen::Matrix2d covariance = Eigen::Matrix2d::Zero();
  double gain = 1.0;  // target ~ gain * template + bias
  double bias = 0.0;
  double rms = 0.0;   // of the residuals, grey levels
  int iterations = 0;
};

// Aligns the patch of `template_image` centred on `template_point` with `target_image`, where the
// template offset d maps to target_start + target_from_template * d at the start, and to
// position + target_from_template * d at the end. Both images CV_8UC1 or CV_32FC1 (they may
// differ). Never throws; a patch that leaves an image, a flat patch (singular information), a
// non-finite input or no convergence gives ok = false.
PatchAlignment AlignPatch(const cv::Mat& template_image, const Eigen::Vector2d& template_point,
                          const cv::Mat& target_image, const Eigen::Vector2d& target_start,
                          const Eigen::Matrix2d& target_from_template, const PatchAlignOptions& options = {});

}  // namespace ptzcal::calib::vision
