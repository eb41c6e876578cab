#include "drivers/mock/synthetic_frame_source.h"

#include <opencv2/core.hpp>

#include <cmath>

#include "calib/core/rotation.h"
#include "calib/vision/frame_renderer.h"

namespace ptzcal::drivers {

double SyntheticCamera::FocalAt(double zoom) const {
  if (zoom_focal_table.empty()) return focal_wide_px * std::pow(focal_tele_px / focal_wide_px, zoom);
  const auto& t = zoom_focal_table;
  if (zoom <= t.front().first) return t.front().second;
  for (size_t i = 1; i < t.size(); ++i) {
    if (zoom > t[i].first) continue;
    const double w = (zoom - t[i - 1].first) / (t[i].first - t[i - 1].first);
    return std::exp((1.0 - w) * std::log(t[i - 1].second) + w * std::log(t[i].second));
  }
  return t.back().second;
}

calib::Intrinsics SyntheticCamera::IntrinsicsAt(double zoom) const {
  // The default (no shift) keeps cx, cy bit for bit.
  const double x = principal_point_shift_px[0] == 0.0 ? cx : cx + zoom * principal_point_shift_px[0];
  const double y = principal_point_shift_px[1] == 0.0 ? cy : cy + zoom * principal_point_shift_px[1];
  return calib::Intrinsics::SquarePixels(FocalAt(zoom), x, y);
}

calib::Distortion SyntheticCamera::DistortionAt(double zoom) const {
  calib::Distortion d = distortion;
  if (distortion_tele_coeffs)
    for (size_t i = 0; i < d.coeffs.size(); ++i)
      d.coeffs[i] = (1.0 - zoom) * distortion.coeffs[i] + zoom * (*distortion_tele_coeffs)[i];
  return d;
}

Eigen::Matrix3d SyntheticCamera::BaseFromCam(double pan_deg, double tilt_deg) const {
  using calib::DegToRad;
  return calib::RotY(DegToRad(pan_deg)) * calib::RotZ(DegToRad(trunnion_deg)) *
         calib::RotX(DegToRad(tilt_deg)) * calib::RotY(DegToRad(collimation_deg)) *
         calib::RotZ(DegToRad(camera_roll_deg));
}

std::string SyntheticCamera::Validate() const {
  if (!(focal_wide_px > 0.0) || !(focal_tele_px > 0.0)) return "focal lengths must be positive";
  if (zoom_focal_table.empty()) return {};
  const auto& t = zoom_focal_table;
  if (t.size() < 2) return "zoom_focal_table needs at least two entries";
  if (t.front().first != 0.0 || t.back().first != 1.0)
    return "zoom_focal_table must start at zoom 0 and end at zoom 1";
  const bool rising = t.back().second >= t.front().second;
  for (size_t i = 0; i < t.size(); ++i) {
    if (!(t[i].second > 0.0) || !std::isfinite(t[i].second)) return "zoom_focal_table: focal lengths must be positive";
    if (i == 0) continue;
    if (!(t[i].first > t[i - 1].first)) return "zoom_focal_table: zoom must increase strictly";
    if (rising ? t[i].second < t[i - 1].second : t[i].second > t[i - 1].second)
      return "zoom_focal_table: focal length must be monotone in zoom";
  }
  return {};
}

SyntheticFrameSource::SyntheticFrameSource(SyntheticCamera camera, PoseFn pose, Clock* clock)
    : camera_(std::move(camera)), pose_(std::move(pose)), clock_(clock) {}

SyntheticFrameSource::~SyntheticFrameSource() = default;

Result<void> SyntheticFrameSource::Open() {
  std::lock_guard lock(mutex_);
  if (open_) return {};
  if (const std::string bad = camera_.Validate(); !bad.empty())
    return MakeError(Errc::kInvalidArgument, "synthetic camera: " + bad);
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
  spec.distortion = camera_.DistortionAt(pose.zoom);
  if (camera_.collimation_deg == 0.0 && camera_.trunnion_deg == 0.0 && camera_.camera_roll_deg == 0.0)
    spec.angles = {pose.pan_deg, pose.tilt_deg, 0.0};  // exactly R_y(pan) R_x(tilt)
  else  // any rotation with |tilt| < 90 deg is some R_y R_x R_z: the renderer's parameterisation
    spec.angles = calib::PanTiltRollFromOrientation(camera_.BaseFromCam(pose.pan_deg, pose.tilt_deg));
  spec.supersample = camera_.supersample;
  // A head at rest sees the same picture frame after frame: the noise-free radiance of the last
  // pose is kept, and only the sensor noise is drawn anew (a settling wait grabs many such frames).
  const bool same_view = last_radiance_pose_ && last_radiance_pose_->pan_deg == pose.pan_deg &&
                         last_radiance_pose_->tilt_deg == pose.tilt_deg && last_radiance_pose_->zoom == pose.zoom;
  if (!same_view) {
    spec.noise_sigma = 0.0;
    spec.keep_radiance = true;
    auto r = renderer_->Render(spec);
    if (!r) return MakeError(Errc::kDeviceError, "render: " + r.error().ToString());
    last_radiance_ = std::move(r->radiance);
    last_radiance_pose_ = pose;
  }
  cv::Mat noisy = last_radiance_.clone();
  if (camera_.noise_sigma > 0.0) {
    cv::RNG rng(camera_.scene_seed * 7919 + 1 + 0x9E3779B97F4A7C15ULL * (sequence_ + 1));
    cv::Mat noise(noisy.size(), CV_32F);
    rng.fill(noise, cv::RNG::NORMAL, 0.0, camera_.noise_sigma);
    noisy += noise;
  }
  Frame f;
  f.sequence = sequence_++;
  f.timestamp_ns = clock_->NowNs();
  noisy.convertTo(f.grey, CV_8U);  // rounds to nearest and saturates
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
