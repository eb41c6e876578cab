// The mosaic: frames of a rotating camera warped with a calibration into the
// reference frame or a cylindrical / spherical panorama, overlaps averaged, as Kim & Hong, "A
// practical self-calibration method of rotating and zooming cameras", Fig. 2 shows its result, so
// that a user sees at a glance whether the calibration registers the images. The geometry is
// Hartley's Section 3: a pixel u of frame k has the ray d = ref_from_cam_k K_k^-1 undistort(u).
#pragma once

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include <span>
#include <string_view>

#include "calib/core/camera_model.h"
#include "calib/core/distortion.h"
#include "calib/core/error.h"

namespace ptzcal::calib {

enum class MosaicProjection { kReference, kCylindrical, kSpherical };
std::string_view ToString(MosaicProjection p);  // reference, cylindrical, spherical

struct MosaicFrame {
  cv::Mat image;  // CV_8UC1 or CV_8UC3 (all frames the same type)
  Intrinsics intrinsics;
  Distortion distortion;
  Eigen::Matrix3d ref_from_cam = Eigen::Matrix3d::Identity();
};

struct MosaicOptions {
  MosaicProjection projection = MosaicProjection::kReference;
  // Output scale: pixels per unit of the projection (the reference frame's focal length when
  // <= 0, so the reference frame keeps its resolution).
  double focal_px = 0.0;
  int max_side_px = 8192;  // larger mosaics are an error, never a silent crop
};

// The mapping between mosaic pixels and rays, in the reference frame's camera axes (frame 0 of
// the input is the reference), pixel centres at integer + 0.5 (project convention).
struct MosaicGeometry {
  MosaicProjection projection = MosaicProjection::kReference;
  double focal_px = 0.0;
  Eigen::Vector2d origin_px = Eigen::Vector2d::Zero();  // mosaic pixel of the projection's (0, 0)
  int width = 0;
  int height = 0;
  Eigen::Matrix3d ref0_from_ref = Eigen::Matrix3d::Identity();  // (ref_from_cam of frame 0)^T
};

struct Mosaic {
  cv::Mat image;     // same type as the frames; 0 where no frame reaches
  cv::Mat coverage;  // CV_8UC1, number of frames averaged at each pixel (saturating at 255)
  MosaicGeometry geometry;
};

// Mosaic pixel of a ray in the reference axes (before ref0_from_ref); nullopt behind the
// reference (kReference) or at the poles (kCylindrical).
std::optional<Eigen::Vector2d> MosaicPixelFromRay(const MosaicGeometry& g, const Eigen::Vector3d& ray_ref);
// The ray (reference axes, unit) of a mosaic pixel.
Eigen::Vector3d RayFromMosaicPixel(const MosaicGeometry& g, const Eigen::Vector2d& pixel);
// Where the mosaic puts pixel `pixel` of `frame` (undistorted with the frame's model).
Result<Eigen::Vector2d> MosaicPixelFromFramePixel(const MosaicGeometry& g, const MosaicFrame& frame,
                                                  const Eigen::Vector2d& pixel);

// Errors: kInvalidArgument (no frame, empty or mixed image types, sizes, non-finite or
// non-positive focal lengths, a mosaic larger than max_side_px, a reference projection with a
// frame looking 90 degrees or more away from the reference), and the undistortion's errors.
Result<Mosaic> BuildMosaic(std::span<const MosaicFrame> frames, const MosaicOptions& options = {});

}  // namespace ptzcal::calib
