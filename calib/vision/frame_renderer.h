// Synthetic PTZ frames with exact ground truth: the setting of Hartley
// "Self-calibration of stationary cameras" Section 3 and Kim-Hong Section 2 (a camera rotating
// about its centre, scene at infinity), made into images so that the whole front end (features,
// robust homographies, lines) and the solvers behind it can be checked end to end.
//
// The scene is an equirectangular panorama at infinity around the camera (by default the
// procedural sky of procedural_sky.h, with detail down to any footprint; or any grey image given), optional textured planes at finite
// depth (parallax when the camera centre is offset from the rotation axes) and optional moving
// textured discs at infinity whose position depends on the frame index (outliers for the robust
// estimators), an optional flat sky above a horizon (a smooth gradient without texture, the
// large textureless area of outdoor views) and per-frame exposure and vignetting (applied in
// linear light, so an exposure step clips as a camera's does).
//
// Geometry, exactly: a pixel's sample point (u, v) in the project's convention (origin at the
// top-left pixel corner, so pixel (col, row) has its centre at (col + 0.5, row + 0.5)) has the ray
//      d_ref = ref_from_cam * K^-1 * undistort(u, v),   ref_from_cam = R_y(pan) R_x(tilt) R_z(roll)
// (calib/core/rotation.h), leaving from the camera centre C = ref_from_cam * centre_offset_m.
// Each output pixel is the mean over supersample x supersample sample points spread uniformly
// over its area, each sampled from a mip level of the texture chosen from its footprint
// (trilinear), so zooming in or out does not alias and the pixel's value is centred on the pixel.
// Panorama coordinates: longitude atan2(x, z) in [-pi, pi) maps to columns 0..W, latitude
// asin(y / |d|) (y down) maps to rows 0..H, both in the same corner convention.
#pragma once

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include <cstdint>
#include <memory>
#include <vector>

#include "calib/core/camera_model.h"
#include "calib/core/distortion.h"
#include "calib/core/error.h"
#include "calib/core/rotation.h"
#include "calib/vision/procedural_sky.h"

namespace ptzcal::calib::vision {

// A textured rectangle at finite depth, in reference coordinates (metres; the rotation axes pass
// through the origin). Its texture spans the rectangle: column 0 at centre - half_width * axis_u,
// row 0 at centre - half_height * axis_v. axis_u and axis_v must be orthonormal.
struct TexturedPlane {
  Eigen::Vector3d centre_m = Eigen::Vector3d(0.0, 0.0, 5.0);
  Eigen::Vector3d axis_u = Eigen::Vector3d::UnitX();
  Eigen::Vector3d axis_v = Eigen::Vector3d::UnitY();
  double half_width_m = 1.0;
  double half_height_m = 1.0;
  cv::Mat texture;  // CV_8UC1; empty: a procedural texture drawn from texture_seed
  uint64_t texture_seed = 11;
  int texture_size = 512;  // side of the procedural texture, texels, in [32, 4096]
};

// A textured disc at infinity (in front of the panorama, behind every plane). At frame index k its
// centre direction and its texture axes are those of frame 0 rotated by the rotation vector
// k * angular_velocity_rad (reference frame), so it moves rigidly from frame to frame.
struct MovingObject {
  Eigen::Vector3d direction = Eigen::Vector3d::UnitZ();  // at frame 0; need not be unit
  Eigen::Vector3d angular_velocity_rad = Eigen::Vector3d(0.0, 0.02, 0.0);  // per frame index
  double radius_rad = 0.1;  // angular radius, in (0, pi/2)
  // CV_8UC1; empty: procedural from texture_seed, with the panorama's texel density (as many
  // texels across the disc as the panorama has over its angle), so a mover is as feature-rich
  // per pixel as the background it hides.
  cv::Mat texture;
  uint64_t texture_seed = 23;
};

// Directions above the horizon show a smooth vertical gradient instead of the panorama: no
// texture at any scale (planes and movers still cover it). Elevation is asin(-y / |d|) in the
// reference frame (y points down), so a positive horizon_elevation_deg lifts the horizon.
struct FlatSky {
  bool enabled = false;
  double horizon_elevation_deg = 0.0;
  float grey_at_horizon = 205.0f;  // grey levels, before exposure
  float grey_at_zenith = 165.0f;
};

struct SceneOptions {
  // The panorama: either an equirectangular image (CV_8UC1 or CV_8UC3, converted to grey; any
  // size, its width spanning 360 degrees of longitude and its height 180 of latitude) or, when
  // empty, the procedural sky drawn from `seed` (procedural_sky.h): detail down to the footprint
  // of any focal length, nothing stored up front, tiles made on first use in a cache of at most
  // sky_cache_bytes.
  cv::Mat panorama;
  // A multiple of 64 in [256, 16384]: the texel density (panorama_width texels around) that
  // procedural movers copy, and with stored_procedural_panorama the stored texture's width.
  int panorama_width = 4096;
  uint64_t seed = 1;
  size_t sky_cache_bytes = size_t{16} << 20;
  // The former default: a stored procedural texture of panorama_width x panorama_width / 2 texels
  // (detail ends at its texel; about 40 MB with its pyramid at the default width).
  bool stored_procedural_panorama = false;
  std::vector<TexturedPlane> planes;
  std::vector<MovingObject> movers;
  FlatSky flat_sky;  // off by default
};

struct FrameSpec {
  int frame_index = 0;  // positions the movers; also mixed into the noise seed
  ImageSize image_size{640, 480};
  Intrinsics intrinsics = Intrinsics::SquarePixels(800.0, 320.0, 240.0);
  Distortion distortion;  // model none by default
  PanTiltRoll angles;     // ref_from_cam = R_y(pan) R_x(tilt) R_z(roll)
  // The camera centre in the head's own (camera) axes, metres: C = ref_from_cam * offset.
  Eigen::Vector3d centre_offset_m = Eigen::Vector3d::Zero();
  int supersample = 2;             // sample points per pixel along each axis, 1..8
  // Bands of pixel rows rendered at once (at least 32 rows each); 0: one per core. The frame is
  // the same whatever the number.
  int threads = 0;
  double noise_sigma = 0.0;        // Gaussian sensor noise, grey levels (added before rounding)
  uint64_t noise_seed = 0;         // noise stream: mixed with frame_index
  int jpeg_quality = 0;            // 0: none; 1..100: encode and decode the frame as JPEG
  bool keep_radiance = false;      // also return the noise-free float image (tests)
  // Exposure and vignetting, both off (0) by default, in which case the frame is the scene's
  // grey exactly. Otherwise the scene grey g in [0, 255] is taken as display-encoded with a 2.2
  // gamma, and the pixel becomes 255 * min(1, (g / 255)^2.2 * 2^exposure_ev * v(r))^(1 / 2.2)
  // before noise and rounding, with the vignetting factor v(r) = 1 - vignetting * (r / r_max)^2,
  // r the distance from the principal point and r_max that of the farthest image corner
  // (vignetting in [0, 1): the light lost at that corner).
  double exposure_ev = 0.0;
  double vignetting = 0.0;
};

// Everything a test or a solver needs to know about a rendered frame.
struct FrameGroundTruth {
  int frame_index = 0;
  ImageSize image_size;
  Intrinsics intrinsics;
  Distortion distortion;
  PanTiltRoll angles;
  Eigen::Matrix3d ref_from_cam = Eigen::Matrix3d::Identity();
  Eigen::Vector3d centre_offset_m = Eigen::Vector3d::Zero();   // camera axes
  Eigen::Vector3d centre_in_ref_m = Eigen::Vector3d::Zero();   // ref_from_cam * offset
  double noise_sigma = 0.0;
  int jpeg_quality = 0;
  double mover_fraction = 0.0;  // fraction of the frame's pixels showing a moving object
  double plane_fraction = 0.0;  // fraction of the frame's pixels showing a plane
  double sky_fraction = 0.0;    // fraction of the frame's pixels showing the flat sky
  double exposure_ev = 0.0;
  double vignetting = 0.0;
};

struct RenderedFrame {
  cv::Mat grey;       // CV_8UC1, image_size
  cv::Mat radiance;   // CV_32FC1 before noise, rounding and JPEG; only with keep_radiance
  cv::Mat mover_mask; // CV_8UC1, 255 where at least one sample point of the pixel saw a mover
  FrameGroundTruth truth;
};

// Homography of the scene at infinity between two undistorted frames: x_b ~ H x_a with
// H = K_b R_b^T R_a K_a^-1 (rotation.h's H_k_from_0 when a is the reference).
Eigen::Matrix3d InfiniteHomography(const FrameGroundTruth& a, const FrameGroundTruth& b);

// A deterministic multi-scale texture: sums of band-limited noise octaves plus random blobs,
// bars and edges, CV_8UC1. wrap_x makes column 0 continue column width-1 (for panoramas).
cv::Mat MakeProceduralTexture(int width, int height, uint64_t seed, bool wrap_x);

class FrameRenderer {
 public:
  // Builds the textures and their mip pyramids. Errors: kInvalidArgument (panorama_width not a
  // multiple of 64 in [256, 16384], a plane with non-orthonormal axes, non-positive size or a
  // procedural texture_size outside [32, 4096], a mover with a radius
  // outside (0, pi/2) or a zero direction, a texture that is not 8-bit), kNonFinite.
  static Result<FrameRenderer> Create(const SceneOptions& options);

  // Errors: kInvalidArgument (size not in [8, 8192], supersample not in 1..8, threads not in
  // 0..256, fx or fy <= 0,
  // noise < 0, jpeg_quality outside 0..100, exposure_ev outside [-10, 10], vignetting outside
  // [0, 1)), kNonFinite, kNotInvertible (the distortion model
  // folds over within the image), and whatever RadialUndistorter reports.
  Result<RenderedFrame> Render(const FrameSpec& spec) const;

  // Texels around of the stored panorama, or the nominal panorama_width of the procedural sky.
  int PanoramaWidth() const { return panorama_.levels.empty() ? nominal_panorama_width_ : panorama_.levels[0].cols; }
  // Bytes the procedural sky holds in its tile cache now (0 for a stored panorama).
  size_t SkyCacheBytes() const;

  struct Pyramid {
    std::vector<cv::Mat> levels;  // CV_32FC1, level l is level 0 reduced 2^l times
    bool wrap_x = false;
  };
  struct PlaneData {
    TexturedPlane plane;
    Eigen::Vector3d normal;
    Pyramid texture;
  };
  struct MoverData {
    MovingObject mover;
    Eigen::Vector3d direction;  // unit, frame 0
    Eigen::Vector3d axis_e1, axis_e2;
    Pyramid texture;
  };

 private:
  FrameRenderer() = default;
  Pyramid panorama_;                          // empty with the procedural sky
  std::shared_ptr<const ProceduralSky> sky_;  // shared by copies; thread-safe
  int nominal_panorama_width_ = 0;
  std::vector<PlaneData> planes_;
  std::vector<MoverData> movers_;
  FlatSky flat_sky_;
};

}  // namespace ptzcal::calib::vision
