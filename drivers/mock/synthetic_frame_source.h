// SyntheticFrameSource: the mock camera's frames. It renders, with the calibration library's
// frame renderer (calib/vision/frame_renderer.h, in a module loaded at the first grab:
// mock_renderer.h), what a hidden "true" camera sees at the pose the
// simulated head is really at (MockPtz::TruePose, or a simulated VISCA/Pelco-D camera's pose), so
// everything downstream -- the front end, the solvers, the daemon -- runs exactly as on hardware
// and can be checked against the truth. The only driver that uses the calibration library.
#pragma once

#include <Eigen/Core>

#include <array>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "calib/core/camera_model.h"
#include "calib/core/distortion.h"
#include "drivers/common/clock.h"
#include "drivers/frame_source.h"
#include "drivers/mock/mock_ptz.h"
#include "drivers/mock/mock_renderer.h"

namespace ptzcal::drivers {

// The hidden camera and its mounting on the head.
//  - Focal length over the normalised zoom z: with zoom_focal_table empty, geometric,
//    f(z) = focal_wide_px * (focal_tele_px / focal_wide_px)^z; otherwise the table's focal law,
//    interpolated linearly in log focal (so the default is the two-entry table).
//  - The principal point moves linearly in zoom, from (cx, cy) at z = 0 to
//    (cx, cy) + principal_point_shift_px at z = 1.
//  - The distortion coefficients move linearly in zoom from distortion.coeffs at z = 0 to
//    distortion_tele_coeffs at z = 1 (when given; otherwise they stay).
//  - The camera's orientation in the head's base frame, at true (output-side) angles p and t, is
//      base_from_cam = R_y(p) R_z(trunnion) R_x(t) R_y(collimation) R_z(camera_roll)
//    (calib/core/rotation.h): the tilt axis leans by the trunnion error, the optical axis is off
//    perpendicular to the tilt axis by the collimation error, the sensor turns about the optical
//    axis by the camera roll. All zero: the ideal head, R_y(p) R_x(t).
struct SyntheticCamera {
  calib::ImageSize image_size{640, 480};
  double focal_wide_px = 700.0;
  double focal_tele_px = 2100.0;
  // (zoom, focal_px) pairs, zoom strictly increasing from 0 to 1, focal positive and monotone.
  std::vector<std::pair<double, double>> zoom_focal_table;
  double cx = 320.0;
  double cy = 240.0;
  std::array<double, 2> principal_point_shift_px{0.0, 0.0};
  calib::Distortion distortion;
  std::optional<std::array<double, calib::kMaxDistortionCoeffs>> distortion_tele_coeffs;
  double collimation_deg = 0.0;
  double trunnion_deg = 0.0;
  double camera_roll_deg = 0.0;
  double noise_sigma = 1.0;  // grey levels
  uint64_t scene_seed = 1;
  int panorama_width = 4096;  // texel density of procedural movers (the sky has detail at any focal)
  int supersample = 2;
  int frame_interval_ms = 33;  // Grab() paces frames like a 30 fps camera (on the given clock)

  double FocalAt(double zoom) const;
  calib::Intrinsics IntrinsicsAt(double zoom) const;
  calib::Distortion DistortionAt(double zoom) const;
  // base_from_cam at true angles (degrees).
  Eigen::Matrix3d BaseFromCam(double pan_deg, double tilt_deg) const;
  // Empty when valid; otherwise what is wrong (a table that is not monotone, ...).
  std::string Validate() const;
};

class SyntheticFrameSource final : public FrameSource {
 public:
  using PoseFn = std::function<MockPose()>;
  SyntheticFrameSource(SyntheticCamera camera, PoseFn pose, Clock* clock = &MonotonicClock());
  ~SyntheticFrameSource() override;

  std::string Name() const override { return "synthetic"; }
  Result<void> Open() override;
  void Close() override;
  bool IsOpen() const override;
  Result<void> Start() override;
  Result<void> Stop() override;
  Result<Frame> Grab(int timeout_ms) override;
  int Width() const override { return camera_.image_size.width; }
  int Height() const override { return camera_.image_size.height; }
  FrameSourceStats Stats() const override;

  const SyntheticCamera& camera() const { return camera_; }
  // The pose and intrinsics of the last frame grabbed (what a test compares a calibration with).
  std::optional<MockPose> last_pose() const;

 private:
  SyntheticCamera camera_;
  PoseFn pose_;
  Clock* clock_;
  std::unique_ptr<MockRenderer> renderer_;  // loaded at the first Grab (mock_renderer.h)
  mutable std::mutex mutex_;
  bool open_ = false;
  bool streaming_ = false;
  uint64_t sequence_ = 0;
  int64_t last_frame_ns_ = 0;
  std::optional<MockPose> last_pose_;
  FrameSourceStats stats_;
};

}  // namespace ptzcal::drivers
