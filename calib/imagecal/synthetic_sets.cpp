#include "calib/imagecal/synthetic_sets.h"

#include <cmath>
#include <numbers>
#include <string>

#include "calib/core/rotation.h"

namespace ptzcal::calib {

std::vector<std::pair<double, double>> GridOffsets(double pan_fraction, double tilt_fraction) {
  std::vector<std::pair<double, double>> out{{0.0, 0.0}};
  for (int t = -1; t <= 1; ++t)
    for (int p = -1; p <= 1; ++p)
      if (p != 0 || t != 0) out.emplace_back(p * pan_fraction, t * tilt_fraction);
  return out;
}

Result<SyntheticSet> RenderSyntheticSet(const SyntheticSetOptions& options) {
  if (options.settings.empty()) return MakeError(Errc::kInvalidArgument, "no zoom setting");
  for (const SyntheticZoomSetting& s : options.settings)
    if (s.offsets_fov.empty()) return MakeError(Errc::kInvalidArgument, "a zoom setting has no frame");
  const double w = options.image_size.width, h = options.image_size.height;

  struct Pose {
    int group;
    PanTiltRoll angles;
  };
  std::vector<Pose> poses;
  for (size_t g = 0; g < options.settings.size(); ++g) {
    const SyntheticZoomSetting& s = options.settings[g];
    const double fov_h_deg = RadToDeg(2.0 * std::atan(w / (2.0 * s.intrinsics.fx)));
    const double fov_v_deg = RadToDeg(2.0 * std::atan(h / (2.0 * s.intrinsics.fy)));
    for (const auto& [fp, ft] : s.offsets_fov) poses.push_back({static_cast<int>(g), {fp * fov_h_deg, ft * fov_v_deg, 0.0}});
  }

  vision::SceneOptions scene;
  scene.seed = options.seed;
  scene.panorama_width = options.panorama_width;
  if (options.mover_fraction > 0.0) {
    // One disc per frame, centred on that frame's optical axis at its own frame index, of the
    // solid angle mover_fraction of the frame's; it drifts so that other frames see it elsewhere.
    const Eigen::Vector3d omega(0.0, 0.03, 0.01);
    for (size_t k = 0; k < poses.size(); ++k) {
      const SyntheticZoomSetting& s = options.settings[poses[k].group];
      const double fov_h = 2.0 * std::atan(w / (2.0 * s.intrinsics.fx));
      const double fov_v = 2.0 * std::atan(h / (2.0 * s.intrinsics.fy));
      vision::MovingObject m;
      const Eigen::Vector3d axis = OrientationFromPanTiltRollDeg(poses[k].angles) * Eigen::Vector3d::UnitZ();
      const Eigen::Vector3d back = -static_cast<double>(k) * omega;
      const Eigen::Matrix3d undo = back.norm() > 0 ? Eigen::AngleAxisd(back.norm(), back.normalized()).toRotationMatrix()
                                                   : Eigen::Matrix3d::Identity();
      m.direction = undo * axis;
      m.angular_velocity_rad = omega;
      m.radius_rad = std::sqrt(options.mover_fraction * 1.1 * fov_h * fov_v / std::numbers::pi);
      m.texture_seed = options.seed * 1000 + k;
      scene.movers.push_back(m);
    }
  }
  auto renderer = vision::FrameRenderer::Create(scene);
  if (!renderer) return std::unexpected(renderer.error());

  SyntheticSet out;
  for (size_t k = 0; k < poses.size(); ++k) {
    const SyntheticZoomSetting& s = options.settings[poses[k].group];
    vision::FrameSpec spec;
    spec.frame_index = static_cast<int>(k);
    spec.image_size = options.image_size;
    spec.intrinsics = s.intrinsics;
    spec.distortion = s.distortion;
    spec.angles = poses[k].angles;
    spec.supersample = options.supersample;
    spec.noise_sigma = options.noise_sigma;
    spec.noise_seed = options.seed;
    auto f = renderer->Render(spec);
    if (!f) return std::unexpected(f.error());
    ImageFrame frame;
    frame.id = "frame" + std::to_string(k) + ".png";
    frame.grey = f->grey;
    frame.zoom_group = poses[k].group;
    out.frames.push_back(std::move(frame));
    out.truth.push_back(f->truth);
  }
  return out;
}

}  // namespace ptzcal::calib
