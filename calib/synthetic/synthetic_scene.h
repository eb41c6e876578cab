// Synthetic ground truth for a camera rotating about its centre (the setting of Hartley Section 3
// and Kim-Hong Section 2): scene points at infinity (unit rays), views with known intrinsics,
// orientation and distortion, and their noisy pixel observations. Shared by the tests, the
// benchmarks and the demo so that every solver is checked against the same generator.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "calib/core/camera_model.h"
#include "calib/core/distortion.h"
#include "calib/core/rotation.h"

namespace ptzcal::calib {

struct SyntheticView {
  std::string id;
  Intrinsics intrinsics;
  Eigen::Matrix3d ref_from_cam = Eigen::Matrix3d::Identity();  // rotation.h convention
  Distortion distortion;
};

struct SyntheticSceneOptions {
  ImageSize image_size{640, 480};
  // Rays are drawn by sampling this many pixels uniformly in each view and back-projecting them
  // (pinhole, before distortion), so every view sees at least about this many points.
  int points_per_view = 100;
  double noise_sigma_px = 0.0;  // i.i.d. Gaussian on every coordinate of every observation
  uint64_t seed = 1;
};

struct Observation {
  int point = 0;          // index into SyntheticScene::rays
  Eigen::Vector2d pixel;  // distorted, noisy pixel
};

struct SyntheticScene {
  ImageSize image_size;
  std::vector<Eigen::Vector3d> rays;  // unit directions in the reference frame
  std::vector<SyntheticView> views;
  std::vector<std::vector<Observation>> observations;  // per view, sorted by point

  // Points seen by both views a and b as rows (u_a, v_a, u_b, v_b).
  std::vector<Eigen::Vector4d> Correspondences(int a, int b) const;
};

// Projects a reference-frame ray into a view; false when the ray is behind the camera.
bool ProjectRay(const SyntheticView& view, const Eigen::Vector3d& ray_in_ref, Eigen::Vector2d* pixel);

// Draws the rays, projects them into every view and keeps the observations inside the image.
SyntheticScene MakeRotatingScene(const std::vector<SyntheticView>& views,
                                 const SyntheticSceneOptions& options);

}  // namespace ptzcal::calib
