// Synthetic set-ups for the rotating-camera bundle: Hartley, "Self-calibration of stationary
// cameras", Section 10.1 (N views whose principal rays lie within a cone about +z, 100 points on
// the unit sphere each seen in at least two views, 700 x 460 images, k_u = k_v = 1000) and
// Section 13 (two views overlapping 50% side by side, 19.29 deg about y, principal point (20, 30)
// from the centre), plus a pan-tilt grid for noise-free and timing runs. Shared by the tests and
// the bench harness so that both measure the same experiment.
#pragma once

#include <cstdint>
#include <vector>

#include "calib/bundle/rotating_bundle.h"

namespace ptzcal::calib {

struct BundleScene {
  ImageSize image_size;
  std::vector<BundleZoomGroup> groups;           // true intrinsics and distortion
  std::vector<int> zoom_group;                   // per frame
  std::vector<Eigen::Matrix3d> ref_from_cam;     // true orientations; frame 0 is the reference
  std::vector<Eigen::Vector3d> rays;             // true unit rays
  std::vector<BundleObservation> observations;   // noise-free, inside the image
};

// Projects a ray with the given intrinsics, distortion and orientation; false when behind.
bool ProjectSceneRay(const Intrinsics& k, const Distortion& d, const Eigen::Matrix3d& ref_from_cam,
                     const Eigen::Vector3d& ray, Eigen::Vector2d* pixel);

// Hartley Section 10.1: num_views orientations with the principal ray uniform in a cone of
// cone_deg about +z and a uniform roll, re-expressed relative to view 0; num_points rays uniform
// on the sphere, kept when inside at least two images.
BundleScene MakeHartleyConeScene(int num_views, double cone_deg, int num_points, uint64_t seed);

// Hartley Section 13 / Table 8: two views, the second turned 19.29 deg about y (half the image
// width), num_points rays seen in both, principal point (370, 260) = (20, 30) from the centre.
BundleScene MakeHartleyTwoViewScene(int num_points, uint64_t seed);

// Physical pan-tilt head at every (pan, tilt) of the grid (R_y(pan) R_x(tilt)), one zoom group;
// points_per_view pixels drawn per view and back-projected, observed wherever they land inside
// an image. Frame 0 is the first grid entry.
BundleScene MakePanTiltGridScene(const ImageSize& size, const BundleZoomGroup& group,
                                 const std::vector<double>& pans_deg,
                                 const std::vector<double>& tilts_deg, int points_per_view,
                                 uint64_t seed);

// A problem whose observations are the scene's plus i.i.d. N(0, sigma^2) noise on each coordinate
// (noise directions depend on seed only, so they scale with sigma as in Hartley's tables); the
// initial values are the truth (callers perturb them).
RotatingBundleProblem MakeBundleProblem(const BundleScene& scene, double sigma_px, uint64_t seed);

}  // namespace ptzcal::calib
