#include "calib/synthetic/synthetic_scene.h"

#include <algorithm>
#include <random>

namespace ptzcal::calib {

bool ProjectRay(const SyntheticView& view, const Eigen::Vector3d& ray_in_ref, Eigen::Vector2d* pixel) {
  const Eigen::Vector3d d = view.ref_from_cam.transpose() * ray_in_ref;
  if (d.z() <= 1e-9) return false;
  const double x = d.x() / d.z();
  const double y = d.y() / d.z();
  double xd = x;
  double yd = y;
  DistortNormalized(view.distortion.model, view.distortion.coeffs.data(), view.distortion.r2, x, y,
                    &xd, &yd);
  const Intrinsics& k = view.intrinsics;
  *pixel = {k.fx * xd + k.skew * yd + k.cx, k.fy * yd + k.cy};
  return true;
}

SyntheticScene MakeRotatingScene(const std::vector<SyntheticView>& views,
                                 const SyntheticSceneOptions& options) {
  SyntheticScene scene;
  scene.image_size = options.image_size;
  scene.views = views;
  std::mt19937_64 rng(options.seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, 1.0);
  const double w = options.image_size.width;
  const double h = options.image_size.height;

  for (const SyntheticView& v : views) {
    const Eigen::Matrix3d k_inv = v.intrinsics.K().inverse();
    for (int i = 0; i < options.points_per_view; ++i) {
      const Eigen::Vector3d px(u01(rng) * w, u01(rng) * h, 1.0);
      scene.rays.push_back((v.ref_from_cam * (k_inv * px)).normalized());
    }
  }

  scene.observations.resize(views.size());
  for (size_t vi = 0; vi < views.size(); ++vi) {
    for (size_t p = 0; p < scene.rays.size(); ++p) {
      Eigen::Vector2d px;
      if (!ProjectRay(views[vi], scene.rays[p], &px)) continue;
      if (px.x() < 0.0 || px.x() >= w || px.y() < 0.0 || px.y() >= h) continue;
      scene.observations[vi].push_back({static_cast<int>(p), px});
    }
  }
  // Noise is drawn after visibility so that the set of observed points does not depend on it.
  if (options.noise_sigma_px > 0.0) {
    for (auto& obs : scene.observations)
      for (Observation& o : obs)
        o.pixel += options.noise_sigma_px * Eigen::Vector2d(noise(rng), noise(rng));
  }
  return scene;
}

std::vector<Eigen::Vector4d> SyntheticScene::Correspondences(int a, int b) const {
  std::vector<Eigen::Vector4d> out;
  const auto& oa = observations.at(a);
  const auto& ob = observations.at(b);
  size_t j = 0;
  for (const Observation& x : oa) {
    while (j < ob.size() && ob[j].point < x.point) ++j;
    if (j < ob.size() && ob[j].point == x.point)
      out.emplace_back(x.pixel.x(), x.pixel.y(), ob[j].pixel.x(), ob[j].pixel.y());
  }
  return out;
}

}  // namespace ptzcal::calib
