// Speed of the homography and Hartley closed-form solvers. Targets: DLT on 100 points
// under 30 us median. Run with --benchmark_repetitions=10 --benchmark_report_aggregates_only=true
// to get the medians.
#include <benchmark/benchmark.h>

#include <Eigen/Geometry>
#include <random>
#include <vector>

#include "calib/core/rotation.h"
#include "calib/geometry/hartley_rotating.h"
#include "calib/geometry/homography.h"
#include "calib/geometry/two_view.h"

namespace ptzcal::calib {
namespace {

const Intrinsics kK{1000.0, 990.0, 1.0, 330.0, 245.0};
const ImageSize kSize{640, 480};

Eigen::Matrix3d Homography(const Eigen::Matrix3d& ref_from_cam) {
  return kK.K() * ref_from_cam.transpose() * kK.K().inverse();
}

std::vector<Eigen::Vector4d> NoisyPairs(int n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 640.0), v(0.0, 480.0);
  std::normal_distribution<double> g(0.0, 0.5);
  const Eigen::Matrix3d h = Homography(OrientationFromPanTiltRollDeg({8.0, 3.0, 1.0}));
  std::vector<Eigen::Vector4d> out;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d p(u(rng), v(rng));
    const Eigen::Vector3d q = h * p.homogeneous();
    out.emplace_back(p.x() + g(rng), p.y() + g(rng), q.x() / q.z() + g(rng), q.y() / q.z() + g(rng));
  }
  return out;
}

void BM_DltPoints(benchmark::State& state) {
  const auto pairs = NoisyPairs(static_cast<int>(state.range(0)), 1);
  for (auto _ : state) {
    auto h = HomographyFromPoints(pairs);
    benchmark::DoNotOptimize(h);
  }
}
BENCHMARK(BM_DltPoints)->Arg(4)->Arg(100)->Unit(benchmark::kMicrosecond);

void BM_DltLines(benchmark::State& state) {
  const auto pts = NoisyPairs(2 * static_cast<int>(state.range(0)), 2);
  std::vector<LinePair> lines;
  for (size_t i = 0; i + 1 < pts.size(); i += 2)
    lines.push_back({Eigen::Vector3d(pts[i].head<2>().homogeneous().cross(pts[i + 1].head<2>().homogeneous())),
                     Eigen::Vector3d(pts[i].tail<2>().homogeneous().cross(pts[i + 1].tail<2>().homogeneous()))});
  for (auto _ : state) {
    auto h = HomographyFromLines(lines);
    benchmark::DoNotOptimize(h);
  }
}
BENCHMARK(BM_DltLines)->Arg(100)->Unit(benchmark::kMicrosecond);

void BM_HartleyLinear(benchmark::State& state) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> a(-20.0, 20.0);
  std::vector<Eigen::Matrix3d> hs;
  for (int j = 0; j < state.range(0); ++j)
    hs.push_back(Homography(OrientationFromPanTiltRollDeg({a(rng), a(rng), a(rng)})));
  for (auto _ : state) {
    auto r = CalibrateRotatingLinear(hs, {kSize});
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_HartleyLinear)->Arg(2)->Arg(10)->Unit(benchmark::kMicrosecond);

void BM_HomographyCovariance(benchmark::State& state) {
  const auto pairs = NoisyPairs(static_cast<int>(state.range(0)), 1);
  const auto h = HomographyFromPoints(pairs);
  for (auto _ : state) {
    auto c = HomographyCovariance(*h, pairs);
    benchmark::DoNotOptimize(c);
  }
}
BENCHMARK(BM_HomographyCovariance)->Arg(100)->Unit(benchmark::kMicrosecond);

// The weighted form on every pair of `range(0)` views (3: Hartley Table 3), 100 noisy matches per
// pair; the covariances are computed once, outside the loop.
void BM_HartleyWeighted(benchmark::State& state) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> a(-10.0, 10.0);
  std::normal_distribution<double> g(0.0, 0.5);
  std::uniform_real_distribution<double> u(0.0, 640.0), v(0.0, 480.0);
  const int n = static_cast<int>(state.range(0));
  std::vector<Eigen::Matrix3d> orient{Eigen::Matrix3d::Identity()};
  for (int j = 1; j < n; ++j) orient.push_back(OrientationFromPanTiltRollDeg({a(rng), a(rng), a(rng)}));
  std::vector<PairwiseHomography> edges;
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j) {
      const Eigen::Matrix3d h = kK.K() * orient[j].transpose() * orient[i] * kK.K().inverse();
      std::vector<Eigen::Vector4d> pairs;
      for (int k = 0; k < 100; ++k) {
        const Eigen::Vector2d p(u(rng), v(rng));
        const Eigen::Vector2d q = (h * p.homogeneous()).hnormalized();
        pairs.emplace_back(p.x() + g(rng), p.y() + g(rng), q.x() + g(rng), q.y() + g(rng));
      }
      const auto fit = HomographyFromPoints(pairs);
      edges.push_back({i, j, *fit, 100, *HomographyCovariance(*fit, pairs)});
    }
  for (auto _ : state) {
    auto r = CalibrateRotatingWeighted(n, edges, {kSize});
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_HartleyWeighted)->Arg(3)->Arg(5)->Unit(benchmark::kMicrosecond);

void BM_TwoView(benchmark::State& state) {
  const Eigen::Matrix3d h = Homography(OrientationFromPanTiltRollDeg({12.0, 5.0, 2.0}));
  TwoViewOptions o;
  o.image_size = kSize;
  o.constraint = state.range(0) == 0 ? TwoViewConstraint::kZeroSkew : TwoViewConstraint::kSquarePixels;
  for (auto _ : state) {
    auto r = CalibrateTwoView(h, o);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_TwoView)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace ptzcal::calib

BENCHMARK_MAIN();
