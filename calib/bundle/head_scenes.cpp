#include "calib/bundle/head_scenes.h"

#include <cmath>
#include <random>

#include "calib/bundle/bundle_scenes.h"
#include "calib/core/distortion_inverse.h"

namespace ptzcal::calib {

Result<HeadScene> MakeHeadScene(const HeadSceneOptions& o) {
  if (o.settings.empty()) return MakeError(Errc::kInvalidArgument, "no zoom setting");
  HeadScene scene;
  scene.head = o.head;
  RotatingBundleProblem& p = scene.problem;
  p.image_size = o.image_size;
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> uw(0.0, o.image_size.width), uh(0.0, o.image_size.height);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::uniform_real_distribution<double> jitter(-o.reading_jitter_deg, o.reading_jitter_deg);

  std::vector<Eigen::Matrix3d> orientation;
  for (size_t g = 0; g < o.settings.size(); ++g) {
    const HeadSceneSetting& s = o.settings[g];
    if (s.pans_deg.empty() || s.tilts_deg.empty()) return MakeError(Errc::kInvalidArgument, "an empty pose grid");
    p.groups.push_back(s.lens);
    scene.intrinsics.push_back(s.lens.intrinsics);
    for (double tilt : s.tilts_deg) {
      for (double pan : s.pans_deg) {
        const Eigen::Vector2d reading(s.centre_pan_deg + pan + jitter(rng), s.centre_tilt_deg + tilt + jitter(rng));
        BundleFrame f;
        f.id = "z";
        f.id.append(std::to_string(g)).append("_").append(std::to_string(p.frames.size()));
        f.zoom_group = static_cast<int>(g);
        const auto quantise = [&](double v) { return o.step_deg > 0.0 ? std::round(v / o.step_deg) * o.step_deg : v; };
        f.pan_deg = quantise(reading.x());
        f.tilt_deg = quantise(reading.y());
        f.ref_from_cam = o.head.BaseFromCam(reading.x(), reading.y());
        orientation.push_back(f.ref_from_cam);
        scene.readings_deg.push_back(reading);
        p.frames.push_back(f);
      }
    }
  }
  // Rays: points_per_view pixels of every view, back-projected through the truth.
  std::vector<Eigen::Vector3d> rays;
  for (size_t f = 0; f < p.frames.size(); ++f) {
    const BundleZoomGroup& lens = p.groups[static_cast<size_t>(p.frames[f].zoom_group)];
    for (int i = 0; i < o.points_per_view; ++i) {
      auto x = UndistortPixel(lens.intrinsics, lens.distortion, {uw(rng), uh(rng)});
      if (!x) continue;
      const Eigen::Vector2d& px = x->point;
      const Intrinsics& k = lens.intrinsics;
      const double yn = (px.y() - k.cy) / k.fy;
      const double xn = (px.x() - k.cx - k.skew * yn) / k.fx;
      rays.push_back((orientation[f] * Eigen::Vector3d(xn, yn, 1.0)).normalized());
    }
  }
  std::vector<int> per_frame(p.frames.size(), 0);
  std::vector<int> per_point(rays.size(), 0);
  std::vector<BundleObservation> obs;
  for (size_t r = 0; r < rays.size(); ++r) {
    for (size_t f = 0; f < p.frames.size(); ++f) {
      const BundleZoomGroup& lens = p.groups[static_cast<size_t>(p.frames[f].zoom_group)];
      Eigen::Vector2d px;
      if (!ProjectSceneRay(lens.intrinsics, lens.distortion, orientation[f], rays[r], &px)) continue;
      if (px.x() < 0.0 || px.y() < 0.0 || px.x() > o.image_size.width || px.y() > o.image_size.height) continue;
      // Far outside the field a distortion polynomial can fold a ray back into the image: keep only
      // pixels that map back to the ray.
      auto back = UndistortPixel(lens.intrinsics, lens.distortion, px);
      if (!back) continue;
      const Intrinsics& k = lens.intrinsics;
      const double yn = (back->point.y() - k.cy) / k.fy;
      const double xn = (back->point.x() - k.cx - k.skew * yn) / k.fx;
      if (((orientation[f] * Eigen::Vector3d(xn, yn, 1.0)).normalized() - rays[r]).norm() > 1e-9) continue;
      obs.push_back({static_cast<int>(f), static_cast<int>(r), px});
    }
  }
  // Keep points seen twice; renumber.
  for (const auto& ob : obs) ++per_point[static_cast<size_t>(ob.point)];
  std::vector<int> id(rays.size(), -1);
  for (size_t r = 0; r < rays.size(); ++r) {
    if (per_point[r] < 2) continue;
    id[r] = static_cast<int>(p.initial_rays.size());
    p.initial_rays.push_back(rays[r]);
  }
  for (auto ob : obs) {
    if (id[static_cast<size_t>(ob.point)] < 0) continue;
    ob.point = id[static_cast<size_t>(ob.point)];
    ob.pixel += o.pixel_sigma * Eigen::Vector2d(noise(rng), noise(rng));
    ++per_frame[static_cast<size_t>(ob.frame)];
    p.observations.push_back(ob);
  }
  for (size_t f = 0; f < p.frames.size(); ++f) {
    if (per_frame[f] < 8) {
      std::string msg = "frame ";
      msg.append(std::to_string(f)).append(" sees only ").append(std::to_string(per_frame[f])).append(" points");
      return MakeError(Errc::kDegenerateInput, msg);
    }
  }
  return scene;
}

}  // namespace ptzcal::calib
