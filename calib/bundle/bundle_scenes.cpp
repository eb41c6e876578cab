#include "calib/bundle/bundle_scenes.h"

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <random>

namespace ptzcal::calib {
namespace {

bool Inside(const ImageSize& size, const Eigen::Vector2d& px) {
  return px.x() >= 0.0 && px.x() < size.width && px.y() >= 0.0 && px.y() < size.height;
}

// A distorted pixel inside the image whose pinhole pixel lies far outside is a ray folded back by a
// distortion polynomial beyond its monotonic range: no real lens images it there.
bool Visible(const BundleScene& s, int frame, const Eigen::Vector3d& ray, Eigen::Vector2d* px) {
  const auto& g = s.groups[s.zoom_group[frame]];
  if (!ProjectSceneRay(g.intrinsics, g.distortion, s.ref_from_cam[frame], ray, px)) return false;
  if (!Inside(s.image_size, *px)) return false;
  Eigen::Vector2d pinhole;
  ProjectSceneRay(g.intrinsics, Distortion{}, s.ref_from_cam[frame], ray, &pinhole);
  const double w = s.image_size.width, h = s.image_size.height;
  return pinhole.x() > -0.25 * w && pinhole.x() < 1.25 * w && pinhole.y() > -0.25 * h && pinhole.y() < 1.25 * h;
}

// Observes every ray in every view where it lands inside the image.
void Observe(BundleScene* scene) {
  scene->observations.clear();
  for (size_t f = 0; f < scene->ref_from_cam.size(); ++f) {
    for (size_t i = 0; i < scene->rays.size(); ++i) {
      Eigen::Vector2d px;
      if (Visible(*scene, static_cast<int>(f), scene->rays[i], &px)) {
        scene->observations.push_back({static_cast<int>(f), static_cast<int>(i), px});
      }
    }
  }
}

int CountViews(const BundleScene& scene, const Eigen::Vector3d& ray) {
  int n = 0;
  for (size_t f = 0; f < scene.ref_from_cam.size(); ++f) {
    Eigen::Vector2d px;
    if (Visible(scene, static_cast<int>(f), ray, &px)) ++n;
  }
  return n;
}

Eigen::Vector3d UniformOnSphere(std::mt19937_64& rng) {
  std::normal_distribution<double> n01(0.0, 1.0);
  Eigen::Vector3d v;
  do {
    v = {n01(rng), n01(rng), n01(rng)};
  } while (v.norm() < 1e-9);
  return v.normalized();
}

}  // namespace

bool ProjectSceneRay(const Intrinsics& k, const Distortion& d, const Eigen::Matrix3d& ref_from_cam,
                     const Eigen::Vector3d& ray, Eigen::Vector2d* pixel) {
  const Eigen::Vector3d c = ref_from_cam.transpose() * ray;
  if (c.z() <= 1e-9) return false;
  const double x = c.x() / c.z();
  const double y = c.y() / c.z();
  double xd = x, yd = y;
  DistortNormalized(d.model, d.coeffs.data(), d.r2, x, y, &xd, &yd);
  *pixel = {k.fx * xd + k.skew * yd + k.cx, k.fy * yd + k.cy};
  return true;
}

BundleScene MakeHartleyConeScene(int num_views, double cone_deg, int num_points, uint64_t seed) {
  BundleScene s;
  s.image_size = {700, 460};
  s.groups.push_back({Intrinsics{1000.0, 1000.0, 0.0, 350.0, 230.0}, Distortion{}});
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const double cos_max = std::cos(DegToRad(cone_deg));
  std::vector<Eigen::Matrix3d> world_from_cam;
  for (int v = 0; v < num_views; ++v) {
    const double cos_t = 1.0 - u01(rng) * (1.0 - cos_max);
    const double sin_t = std::sqrt(std::max(0.0, 1.0 - cos_t * cos_t));
    const double phi = 2.0 * std::numbers::pi * u01(rng);
    const Eigen::Vector3d dir(sin_t * std::cos(phi), sin_t * std::sin(phi), cos_t);
    const Eigen::Matrix3d align =
        Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), dir).toRotationMatrix();
    const double roll = 2.0 * std::numbers::pi * u01(rng) - std::numbers::pi;
    world_from_cam.push_back(align * RotZ(roll));
  }
  const Eigen::Matrix3d ref_from_world = world_from_cam[0].transpose();
  for (const auto& r : world_from_cam) s.ref_from_cam.push_back(ref_from_world * r);
  s.ref_from_cam[0] = Eigen::Matrix3d::Identity();
  s.zoom_group.assign(num_views, 0);
  for (int guard = 0; static_cast<int>(s.rays.size()) < num_points && guard < 10'000'000; ++guard) {
    const Eigen::Vector3d ray = UniformOnSphere(rng);
    if (CountViews(s, ray) >= 2) s.rays.push_back(ray);
  }
  Observe(&s);
  return s;
}

BundleScene MakeHartleyTwoViewScene(int num_points, uint64_t seed) {
  BundleScene s;
  s.image_size = {700, 460};
  s.groups.push_back({Intrinsics{1000.0, 1000.0, 0.0, 370.0, 260.0}, Distortion{}});
  s.ref_from_cam = {Eigen::Matrix3d::Identity(), RotY(DegToRad(19.29))};
  s.zoom_group = {0, 0};
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const Eigen::Matrix3d k_inv = s.groups[0].intrinsics.K().inverse();
  for (int guard = 0; static_cast<int>(s.rays.size()) < num_points && guard < 10'000'000; ++guard) {
    const Eigen::Vector3d px(u01(rng) * s.image_size.width, u01(rng) * s.image_size.height, 1.0);
    const Eigen::Vector3d ray = (k_inv * px).normalized();
    if (CountViews(s, ray) == 2) s.rays.push_back(ray);
  }
  Observe(&s);
  return s;
}

BundleScene MakePanTiltGridScene(const ImageSize& size, const BundleZoomGroup& group,
                                 const std::vector<double>& pans_deg,
                                 const std::vector<double>& tilts_deg, int points_per_view,
                                 uint64_t seed) {
  BundleScene s;
  s.image_size = size;
  s.groups.push_back(group);
  for (double t : tilts_deg) {
    for (double p : pans_deg) {
      s.ref_from_cam.push_back(OrientationFromPanTiltRoll(DegToRad(p), DegToRad(t), 0.0));
    }
  }
  s.zoom_group.assign(s.ref_from_cam.size(), 0);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const Eigen::Matrix3d k_inv = group.intrinsics.K().inverse();
  for (const auto& r : s.ref_from_cam) {
    for (int i = 0; i < points_per_view; ++i) {
      // Sampled in the undistorted image: the distorted pixel may fall outside and is then dropped.
      const Eigen::Vector3d px(u01(rng) * size.width, u01(rng) * size.height, 1.0);
      s.rays.push_back((r * (k_inv * px)).normalized());
    }
  }
  Observe(&s);
  return s;
}

RotatingBundleProblem MakeBundleProblem(const BundleScene& scene, double sigma_px, uint64_t seed) {
  RotatingBundleProblem p;
  p.image_size = scene.image_size;
  p.groups = scene.groups;
  for (size_t f = 0; f < scene.ref_from_cam.size(); ++f) {
    BundleFrame fr;
    fr.id = "frame" + std::to_string(f);
    fr.zoom_group = scene.zoom_group[f];
    fr.ref_from_cam = scene.ref_from_cam[f];
    p.frames.push_back(fr);
  }
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  p.observations = scene.observations;
  for (auto& ob : p.observations) {
    const double du = n01(rng);
    const double dv = n01(rng);
    ob.pixel += sigma_px * Eigen::Vector2d(du, dv);
  }
  p.initial_rays = scene.rays;
  p.reference_frame = 0;
  return p;
}

}  // namespace ptzcal::calib
