#include "drivers/mock/synthetic_frame_source.h"

#include <cmath>
#include <mutex>

#include "base/module_loader.h"
#include "calib/core/rotation.h"
#include "drivers/mock/mock_renderer.h"

namespace ptzcal::drivers {
namespace {

// The renderer module's entry point, loaded once per process and never unloaded (OpenCV keeps
// threads and static state that must outlive every renderer).
std::expected<MakeMockRendererFn*, std::string> MockRendererEntry() {
  static std::mutex mutex;
  static MakeMockRendererFn* entry = nullptr;
  std::lock_guard lock(mutex);
  if (entry != nullptr) return entry;
  auto path = FindModule(kMockRendererModule, ModuleSearchDirs("PTZCAL_MODULE_DIR"));
  if (!path) return std::unexpected(path.error());
  auto module = LoadedModule::Open(*path);
  if (!module) return std::unexpected(module.error());
  auto make = module->Symbol<MakeMockRendererFn>(kMockRendererEntry);
  if (!make) return std::unexpected(make.error());
  module->Leak();
  entry = *make;
  return entry;
}

}  // namespace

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
  if (!renderer_) {
    // The renderer (and OpenCV with it) is loaded at the first frame, not when the camera opens.
    auto make = MockRendererEntry();
    if (!make) return MakeError(Errc::kNotSupported, "synthetic camera: " + make.error());
    std::string error;
    renderer_.reset((**make)(MockScene{camera_.scene_seed, camera_.panorama_width}, &error));
    if (!renderer_) return MakeError(Errc::kInvalidArgument, error);
  }
  const MockPose pose = pose_();
  MockView view;
  view.frame_index = static_cast<int>(sequence_ % 1000000);
  view.image_size = camera_.image_size;
  view.intrinsics = camera_.IntrinsicsAt(pose.zoom);
  view.distortion = camera_.DistortionAt(pose.zoom);
  if (camera_.collimation_deg == 0.0 && camera_.trunnion_deg == 0.0 && camera_.camera_roll_deg == 0.0) {
    view.angles = {pose.pan_deg, pose.tilt_deg, 0.0};  // exactly R_y(pan) R_x(tilt)
  } else {  // any rotation with |tilt| < 90 deg is some R_y R_x R_z: the renderer's parameterisation
    view.angles = calib::PanTiltRollFromOrientation(camera_.BaseFromCam(pose.pan_deg, pose.tilt_deg));
  }
  view.supersample = camera_.supersample;
  view.noise_sigma = camera_.noise_sigma;
  view.noise_seed = camera_.scene_seed * 7919 + 1 + 0x9E3779B97F4A7C15ULL * (sequence_ + 1);
  auto image = renderer_->Render(view);
  if (!image) return std::unexpected(image.error());
  Frame f;
  f.sequence = sequence_++;
  f.timestamp_ns = clock_->NowNs();
  f.grey = std::move(*image);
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
