// SyntheticFrameSource: the mock camera's frames. It renders, with the calibration library's
// frame renderer (calib/vision/frame_renderer.h), what a hidden "true" camera sees at the pose the
// simulated head is really at (MockPtz::TruePose, or a simulated VISCA/Pelco-D camera's pose), so
// everything downstream -- the front end, the solvers, the daemon -- runs exactly as on hardware
// and can be checked against the truth. The only driver that uses the calibration library.
#pragma once

#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "calib/core/camera_model.h"
#include "calib/core/distortion.h"
#include "drivers/common/clock.h"
#include "drivers/frame_source.h"
#include "drivers/mock/mock_ptz.h"

namespace ptzcal::calib::vision {
class FrameRenderer;
}

namespace ptzcal::drivers {

// The hidden camera. Focal length is geometric in the normalised zoom:
// f(z) = focal_wide_px * (focal_tele_px / focal_wide_px)^z.
struct SyntheticCamera {
  calib::ImageSize image_size{640, 480};
  double focal_wide_px = 700.0;
  double focal_tele_px = 2100.0;
  double cx = 320.0;
  double cy = 240.0;
  calib::Distortion distortion;
  double noise_sigma = 1.0;  // grey levels
  uint64_t scene_seed = 1;
  int panorama_width = 4096;  // procedural scene texture, panorama_width x panorama_width / 2
  int supersample = 2;
  int frame_interval_ms = 33;  // Grab() paces frames like a 30 fps camera (on the given clock)

  double FocalAt(double zoom) const;
  calib::Intrinsics IntrinsicsAt(double zoom) const;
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
  std::unique_ptr<calib::vision::FrameRenderer> renderer_;
  mutable std::mutex mutex_;
  bool open_ = false;
  bool streaming_ = false;
  uint64_t sequence_ = 0;
  int64_t last_frame_ns_ = 0;
  std::optional<MockPose> last_pose_;
  FrameSourceStats stats_;
};

}  // namespace ptzcal::drivers
