#include "calib/imagecal/synthetic_sets.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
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

namespace {

// Pixel rays (pinhole, unit, reference frame) on a coarse grid over every frame: what the set sees.
std::vector<Eigen::Vector3d> SetRays(const std::vector<Eigen::Matrix3d>& ref_from_cam, const std::vector<Intrinsics>& k,
                                     const ImageSize& size, int grid) {
  std::vector<Eigen::Vector3d> rays;
  for (size_t f = 0; f < ref_from_cam.size(); ++f) {
    const Eigen::Matrix3d k_inv = k[f].K().inverse();
    for (int j = 0; j < grid; ++j)
      for (int i = 0; i < grid; ++i) {
        const Eigen::Vector3d px(size.width * (i + 0.5) / grid, size.height * (j + 0.5) / grid, 1.0);
        rays.push_back((ref_from_cam[f] * k_inv * px).normalized());
      }
  }
  return rays;
}

// An orthonormal pair of axes across the unit direction d, turned by `spin` radians about it.
void AxesAcross(const Eigen::Vector3d& d, double spin, Eigen::Vector3d* u, Eigen::Vector3d* v) {
  const Eigen::Vector3d helper = std::abs(d.y()) < 0.9 ? Eigen::Vector3d::UnitY() : Eigen::Vector3d::UnitX();
  const Eigen::Vector3d e1 = helper.cross(d).normalized();
  const Eigen::Vector3d e2 = d.cross(e1);
  *u = std::cos(spin) * e1 + std::sin(spin) * e2;
  *v = d.cross(*u);
}

}  // namespace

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
  if (!(options.sky_fraction >= 0.0 && options.sky_fraction <= 0.95))
    return MakeError(Errc::kInvalidArgument, "sky_fraction must be in [0, 0.95]");
  if (options.depth.far_m != 0.0 && !(options.depth.near_m > 0.0 && options.depth.near_m <= 0.5 * options.depth.far_m))
    return MakeError(Errc::kInvalidArgument, "depth scene: near_m must be in (0, far_m / 2]");
  std::vector<Eigen::Matrix3d> pose_rotations;
  std::vector<Intrinsics> pose_intrinsics;
  for (const Pose& p : poses) {
    pose_rotations.push_back(OrientationFromPanTiltRollDeg(p.angles));
    pose_intrinsics.push_back(options.settings[p.group].intrinsics);
  }
  const std::vector<Eigen::Vector3d> set_rays = SetRays(pose_rotations, pose_intrinsics, options.image_size, 24);
  const double ref_fov_h = 2.0 * std::atan(w / (2.0 * options.settings[0].intrinsics.fx));
  // A stream of its own per difficulty, so that switching one on does not change the others.
  auto direction_in_view = [&](std::mt19937_64& rng) {
    std::uniform_int_distribution<size_t> pick(0, set_rays.size() - 1);
    return set_rays[pick(rng)];
  };
  if (options.independent_movers.count > 0) {
    const SyntheticIndependentMovers& im = options.independent_movers;
    std::mt19937_64 rng(options.seed * 7919 + 3);
    std::uniform_real_distribution<double> radius(im.radius_fov.first, im.radius_fov.second),
        speed(im.speed_fov_per_frame.first, im.speed_fov_per_frame.second), unit(-1.0, 1.0);
    for (int i = 0; i < im.count; ++i) {
      vision::MovingObject m;
      m.direction = direction_in_view(rng);
      m.radius_rad = radius(rng) * ref_fov_h;
      Eigen::Vector3d axis(unit(rng), unit(rng), unit(rng));
      if (axis.norm() < 1e-6) axis = Eigen::Vector3d::UnitY();
      m.angular_velocity_rad = axis.normalized() * speed(rng) * ref_fov_h;
      m.texture_seed = options.seed * 1000 + 500 + static_cast<uint64_t>(i);
      scene.movers.push_back(m);
    }
  }
  if (options.depth.far_m > 0.0) {
    const SyntheticDepthScene& ds = options.depth;
    // The backdrop: the plane z = far_m, wide enough for every ray of the set (with a margin).
    double max_x = 0.0, max_y = 0.0;
    for (const Eigen::Vector3d& d : set_rays) {
      if (d.z() < 0.1) return MakeError(Errc::kInvalidArgument, "depth scene: the frames look too far from the reference direction");
      max_x = std::max(max_x, std::abs(d.x() / d.z()));
      max_y = std::max(max_y, std::abs(d.y() / d.z()));
    }
    vision::TexturedPlane backdrop;
    backdrop.centre_m = Eigen::Vector3d(0.0, 0.0, ds.far_m);
    backdrop.half_width_m = 1.15 * max_x * ds.far_m + 1.0;
    backdrop.half_height_m = 1.15 * max_y * ds.far_m + 1.0;
    backdrop.texture_size = ds.backdrop_texture_size;
    backdrop.texture_seed = options.seed * 31 + 1;
    scene.planes.push_back(backdrop);
    std::mt19937_64 rng(options.seed * 104729 + 5);
    std::uniform_real_distribution<double> log_depth(std::log(ds.near_m), std::log(0.5 * ds.far_m)),
        half_size(0.04, 0.12), spin(0.0, 2.0 * std::numbers::pi);
    for (int i = 0; i < ds.near_planes; ++i) {
      vision::TexturedPlane p;
      const Eigen::Vector3d d = direction_in_view(rng);
      const double depth = std::exp(log_depth(rng));
      p.centre_m = depth * d;
      AxesAcross(d, spin(rng), &p.axis_u, &p.axis_v);
      p.half_width_m = p.half_height_m = depth * std::tan(half_size(rng) * ref_fov_h);
      p.texture_seed = options.seed * 31 + 2 + static_cast<uint64_t>(i);
      scene.planes.push_back(p);
    }
  }
  if (options.sky_fraction > 0.0) {
    // The horizon whose elevation leaves sky_fraction of the set's rays above it.
    std::vector<double> sin_elevation;
    for (const Eigen::Vector3d& d : set_rays) sin_elevation.push_back(-d.y());
    std::sort(sin_elevation.begin(), sin_elevation.end());
    const size_t at = std::min(sin_elevation.size() - 1,
                               static_cast<size_t>(std::lround((1.0 - options.sky_fraction) * sin_elevation.size())));
    scene.flat_sky.enabled = true;
    scene.flat_sky.horizon_elevation_deg = RadToDeg(std::asin(std::clamp(sin_elevation[at], -1.0, 1.0)));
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
    spec.centre_offset_m = options.centre_offset_m;
    if (!options.exposure_ev.empty()) spec.exposure_ev = options.exposure_ev[k % options.exposure_ev.size()];
    if (!options.vignetting.empty()) spec.vignetting = options.vignetting[k % options.vignetting.size()];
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
