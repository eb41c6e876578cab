#include "calib/geometry/hartley_experiment.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include "calib/core/rotation.h"
#include "calib/geometry/homography.h"

namespace ptzcal::calib::hartley_experiment {
namespace {

bool Inside(const Eigen::Vector2d& px) {
  return px.x() >= 0.0 && px.x() < kImageSize.width && px.y() >= 0.0 && px.y() < kImageSize.height;
}

// A unit vector uniform on the cap of half-angle cap_rad around +z.
Eigen::Vector3d UniformInCap(double cap_rad, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const double cos_t = 1.0 - u01(rng) * (1.0 - std::cos(cap_rad));
  const double sin_t = std::sqrt(std::max(0.0, 1.0 - cos_t * cos_t));
  const double phi = 2.0 * std::numbers::pi * u01(rng);
  return {sin_t * std::cos(phi), sin_t * std::sin(phi), cos_t};
}

void Observe(Configuration* c, std::mt19937_64& rng) {
  std::normal_distribution<double> gauss(0.0, 1.0);
  c->observations.assign(c->views.size(), {});
  for (size_t p = 0; p < c->rays.size(); ++p)
    for (size_t v = 0; v < c->views.size(); ++v) {
      Eigen::Vector2d px;
      if (ProjectRay(c->views[v], c->rays[p], &px) && Inside(px)) {
        const Eigen::Vector2d n(gauss(rng), gauss(rng));
        c->observations[v].push_back({static_cast<int>(p), px, n});
      }
    }
}

int VisibleCount(const std::vector<SyntheticView>& views, const Eigen::Vector3d& ray) {
  int n = 0;
  for (const auto& v : views) {
    Eigen::Vector2d px;
    if (ProjectRay(v, ray, &px) && Inside(px)) ++n;
  }
  return n;
}

}  // namespace

std::vector<ImagePairMatches> Configuration::Matches(double sigma) const {
  std::vector<ImagePairMatches> out;
  for (size_t a = 0; a < views.size(); ++a)
    for (size_t b = a + 1; b < views.size(); ++b) {
      ImagePairMatches m{static_cast<int>(a), static_cast<int>(b), {}};
      size_t j = 0;
      const auto& oa = observations[a];
      const auto& ob = observations[b];
      for (const auto& x : oa) {
        while (j < ob.size() && ob[j].point < x.point) ++j;
        if (j < ob.size() && ob[j].point == x.point) {
          const Eigen::Vector2d pa = x.clean + sigma * x.unit_noise;
          const Eigen::Vector2d pb = ob[j].clean + sigma * ob[j].unit_noise;
          m.points.emplace_back(pa.x(), pa.y(), pb.x(), pb.y());
        }
      }
      if (!m.points.empty()) out.push_back(std::move(m));
    }
  return out;
}

Configuration MakeMultiView(const MultiViewSetup& setup, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> roll(-DegToRad(setup.max_roll_deg), DegToRad(setup.max_roll_deg));
  Configuration c;
  for (int v = 0; v < setup.num_views; ++v) {
    const Eigen::Vector3d axis = UniformInCap(DegToRad(setup.cone_deg), rng);
    const Eigen::Matrix3d point_z =
        Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), axis).toRotationMatrix();
    SyntheticView view;
    view.id = std::to_string(v);
    view.id.insert(view.id.begin(), 'v');
    view.intrinsics = setup.intrinsics;
    view.ref_from_cam = point_z * RotZ(roll(rng));
    c.views.push_back(view);
  }
  // Uniform on the sphere, kept when visible in two views or more; sampled on a cap that
  // contains every view's field of view, which leaves the conditional distribution unchanged.
  const double cap = DegToRad(setup.cone_deg + 30.0);
  int guard = 0;
  while (static_cast<int>(c.rays.size()) < setup.num_points && guard++ < 10000000) {
    const Eigen::Vector3d ray = UniformInCap(cap, rng);
    if (VisibleCount(c.views, ray) >= 2) c.rays.push_back(ray);
  }
  Observe(&c, rng);
  return c;
}

Configuration MakeTwoView(const TwoViewSetup& setup, uint64_t seed) {
  std::mt19937_64 rng(seed);
  Configuration c;
  c.views.push_back({"v0", setup.intrinsics, Eigen::Matrix3d::Identity(), {}});
  c.views.push_back(
      {"v1", setup.intrinsics, OrientationFromPanTiltRollDeg({setup.pan_deg, 0.0, 0.0}), {}});
  std::uniform_real_distribution<double> uu(0.0, kImageSize.width), uv(0.0, kImageSize.height);
  const Eigen::Matrix3d k_inv = setup.intrinsics.K().inverse();
  int guard = 0;
  while (static_cast<int>(c.rays.size()) < setup.num_points && guard++ < 10000000) {
    const Eigen::Vector3d ray = (k_inv * Eigen::Vector3d(uu(rng), uv(rng), 1.0)).normalized();
    if (VisibleCount(c.views, ray) == 2) c.rays.push_back(ray);
  }
  Observe(&c, rng);
  return c;
}

Result<RotatingCalibration> RunRotatingLinear(const Configuration& config, double sigma) {
  const auto matches = config.Matches(sigma);
  ChainOptions opts;
  opts.reference = 0;
  auto chain = ChainTransforms(static_cast<int>(config.views.size()), matches, opts);
  if (!chain) return std::unexpected(chain.error());
  std::vector<Eigen::Matrix3d> hs;
  for (size_t v = 1; v < config.views.size(); ++v) {
    if (!chain->transforms[v])
      return MakeError(Errc::kTooFewPoints, "view " + std::to_string(v) + " could not be chained");
    hs.push_back(chain->transforms[v]->h_from_ref);
  }
  RotatingLinearOptions ro;
  ro.image_size = kImageSize;
  return CalibrateRotatingLinear(hs, ro);
}

Result<RotatingCalibration> RunRotatingWeighted(const Configuration& config, double sigma) {
  std::vector<PairwiseHomography> edges;
  for (const ImagePairMatches& m : config.Matches(sigma)) {
    // A pair too small or degenerate for its own DLT is left out; the rest may still connect
    // every view.
    if (auto edge = FitPairwiseHomography(m.image_a, m.image_b, m.points)) edges.push_back(*edge);
  }
  RotatingLinearOptions ro;
  ro.image_size = kImageSize;
  return CalibrateRotatingWeighted(static_cast<int>(config.views.size()), edges, ro);
}

Table3Statistics RunTable3(double sigma, uint64_t first_seed, int runs, LinearMethod method) {
  Table3Statistics st;
  double sum[5] = {0}, sum_sq[5] = {0};
  std::vector<double> ku;
  for (int run = 0; run < runs; ++run) {
    const Configuration config = MakeMultiView({}, first_seed + run);
    auto r = method == LinearMethod::kWeighted ? RunRotatingWeighted(config, sigma)
                                               : RunRotatingLinear(config, sigma);
    if (!r) {
      ++st.failed;
      continue;
    }
    if (!r->unobservable.empty()) {
      ++st.flagged;
      continue;
    }
    const Intrinsics& k = r->intrinsics;
    const double v[5] = {k.fx, k.fy, k.cx - 0.5 * kImageSize.width, k.cy - 0.5 * kImageSize.height,
                         k.skew};
    for (int i = 0; i < 5; ++i) {
      sum[i] += v[i];
      sum_sq[i] += v[i] * v[i];
    }
    ku.push_back(k.fx);
    st.ku_far += std::abs(k.fx - 1000.0) > 150.0;
  }
  st.ok = static_cast<int>(ku.size());
  if (st.ok == 0) return st;
  for (int i = 0; i < 5; ++i) {
    st.mean[i] = sum[i] / st.ok;
    st.sigma[i] = std::sqrt(std::max(0.0, sum_sq[i] / st.ok - st.mean[i] * st.mean[i]));
  }
  std::sort(ku.begin(), ku.end());
  st.ku_median = ku[ku.size() / 2];
  st.ku_robust_sigma = 0.5 * (ku[static_cast<size_t>(0.84 * ku.size())] -
                              ku[static_cast<size_t>(0.16 * ku.size())]);
  return st;
}

Result<TwoViewCalibration> RunTwoView(const Configuration& config, double sigma,
                                      TwoViewConstraint constraint) {
  const auto matches = config.Matches(sigma);
  if (matches.empty()) return MakeError(Errc::kTooFewPoints, "the views share no points");
  auto h = HomographyFromPoints(matches.front().points);
  if (!h) return std::unexpected(h.error());
  TwoViewOptions o;
  o.constraint = constraint;
  o.image_size = kImageSize;
  return CalibrateTwoView(*h, o);
}

}  // namespace ptzcal::calib::hartley_experiment
