#include "drivers/mock/synthetic_frame_source.h"

#include <cmath>

#include "calib/vision/frame_renderer.h"

namespace ptzcal::drivers {

double SyntheticCamera::FocalAt(double zoom) const {
  return focal_wide_px * std::pow(focal_tele_px / focal_wide_px, zoom);
}

calib::Intrinsics SyntheticCamera::IntrinsicsAt(double zoom) const {
  return calib::Intrinsics::SquarePixels(FocalAt(zoom), cx, cy);
}

SyntheticFrameSource::SyntheticFrameSource(SyntheticCamera camera, PoseFn pose, Clock* clock)
    : camera_(std::move(camera)), pose_(std::move(pose)), clock_(clock) {}

SyntheticFrameSource::~SyntheticFrameSource() = default;

Result<void> SyntheticFrameSource::Open() {
  std::lock_guard lock(mutex_);
  if (open_) return {};
  if (!renderer_) {
    calib::vision::SceneOptions scene;
    scene.seed = camera_.scene_seed;
    scene.panorama_width = camera_.panorama_width;
    auto r = calib::vision::FrameRenderer::Create(scene);
    if (!r) return MakeError(Errc::kInvalidArgument, "synthetic scene: " + r.error().ToString());
    renderer_ = std::make_unique<calib::vision::FrameRenderer>(std::move(*r));
  }
  open_ = true;
  return {};
}

void SyntheticFrameSource::Close() {
  std::lock_guard lock(mutex_);
  open_ = false;
  streaming_ = false;
}

bool SyntheticFrameSource::IsOpen() const {
  std::lock_guard lock(mutex_);
  return open_;
}

Result<void> SyntheticFrameSource::Start() {
  std::lock_guard lock(mutex_);
  if (!open_) return MakeError(Errc::kNotOpen, "synthetic camera is not open");
  streaming_ = true;
  return {};
}

Result<void> SyntheticFrameSource::Stop() {
  std::lock_guard lock(mutex_);
  streaming_ = false;
  return {};
}

Result<Frame> SyntheticFrameSource::Grab(int timeout_ms) {
  std::lock_guard lock(mutex_);
  if (!open_ || !streaming_) return MakeError(Errc::kNotOpen, "synthetic camera is not streaming");
  // Frame pacing: the next frame is due one interval after the last one.
  const int64_t due = last_frame_ns_ + static_cast<int64_t>(camera_.frame_interval_ms) * 1000000;
  const int64_t now = clock_->NowNs();
  if (due > now) {
    if (due - now > static_cast<int64_t>(timeout_ms) * 1000000) {
      clock_->SleepForNs(static_cast<int64_t>(timeout_ms) * 1000000);
      return MakeError(Errc::kTimeout, "no frame within " + std::to_string(timeout_ms) + " ms");
    }
    clock_->SleepForNs(due - now);
  }
  const MockPose pose = pose_();
  calib::vision::FrameSpec spec;
  spec.frame_index = static_cast<int>(sequence_ % 1000000);
  spec.image_size = camera_.image_size;
  spec.intrinsics = camera_.IntrinsicsAt(pose.zoom);
  spec.distortion = camera_.distortion;
  spec.angles = {pose.pan_deg, pose.tilt_deg, 0.0};
  spec.supersample = camera_.supersample;
  spec.noise_sigma = camera_.noise_sigma;
  spec.noise_seed = camera_.scene_seed * 7919 + 1;
  auto r = renderer_->Render(spec);
  if (!r) return MakeError(Errc::kDeviceError, "render: " + r.error().ToString());
  Frame f;
  f.sequence = sequence_++;
  f.timestamp_ns = clock_->NowNs();
  f.grey = std::move(r->grey);
  last_frame_ns_ = f.timestamp_ns;
  last_pose_ = pose;
  ++stats_.frames;
  return f;
}

FrameSourceStats SyntheticFrameSource::Stats() const {
  std::lock_guard lock(mutex_);
  return stats_;
}

std::optional<MockPose> SyntheticFrameSource::last_pose() const {
  std::lock_guard lock(mutex_);
  return last_pose_;
}

}  // namespace ptzcal::drivers
