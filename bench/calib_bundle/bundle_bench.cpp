// Timings of the rotating-camera bundle: 10 views x 100 points (Hartley's
// 10-view set-up) and 30 views with about 4,500 observations (a 6 x 5 pan-tilt sweep, the target
// being < 0.5 s median on 2 cores). Each iteration solves from the same perturbed start.
#include <benchmark/benchmark.h>

#include <random>

#include "calib/bundle/bundle_scenes.h"
#include "calib/bundle/rotating_bundle.h"

namespace ptzcal::calib {
namespace {

void Perturb(RotatingBundleProblem* p, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  auto& k = p->groups[0].intrinsics;
  k.fx = k.fy = k.fx * (1.0 + 0.03 * u(rng));
  k.cx += 6.0 * u(rng);
  k.cy += 6.0 * u(rng);
  for (size_t f = 0; f < p->frames.size(); ++f) {
    if (static_cast<int>(f) == p->reference_frame) continue;
    const Eigen::Vector3d w(u(rng), u(rng), u(rng));
    p->frames[f].ref_from_cam =
        p->frames[f].ref_from_cam * Eigen::AngleAxisd(DegToRad(0.5), w.normalized()).toRotationMatrix();
  }
  p->initial_rays.clear();
}

void Run(benchmark::State& state, const RotatingBundleProblem& p, const RotatingBundleOptions& o) {
  int iterations = 0;
  for (auto _ : state) {
    auto res = SolveRotatingBundle(p, o);
    if (!res) {
      state.SkipWithError(res.error().ToString().c_str());
      return;
    }
    iterations = res->iterations;
    benchmark::DoNotOptimize(res->intrinsics[0].fx);
  }
  state.counters["observations"] = static_cast<double>(p.observations.size());
  state.counters["frames"] = static_cast<double>(p.frames.size());
  state.counters["lm_iterations"] = iterations;
}

void BM_Bundle10Views100Points(benchmark::State& state) {
  const BundleScene scene = MakeHartleyConeScene(10, 30.0, 100, 2024);
  RotatingBundleProblem p = MakeBundleProblem(scene, 0.5, 1);
  Perturb(&p, 2);
  RotatingBundleOptions o;
  o.square_pixels = o.zero_skew = true;
  o.num_threads = static_cast<int>(state.range(0));
  Run(state, p, o);
}
BENCHMARK(BM_Bundle10Views100Points)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

void BM_Bundle30Views4500Observations(benchmark::State& state) {
  const BundleScene scene = MakePanTiltGridScene({640, 480}, {Intrinsics{800.0, 800.0, 0.0, 322.0, 241.0}, {}},
                                                 {-50.0, -30.0, -10.0, 10.0, 30.0, 50.0},
                                                 {-30.0, -15.0, 0.0, 15.0, 30.0}, 36, 3);
  RotatingBundleProblem p = MakeBundleProblem(scene, 0.5, 4);
  p.reference_frame = 14;
  Perturb(&p, 5);
  RotatingBundleOptions o;
  o.square_pixels = o.zero_skew = true;
  o.rotation_model = state.range(1) == 0 ? BundleRotationModel::kGeneral : BundleRotationModel::kPanTilt;
  o.distortion_model = DistortionModel::kPoly;
  o.num_threads = static_cast<int>(state.range(0));
  o.compute_uncertainty = state.range(2) != 0;
  Run(state, p, o);
}
BENCHMARK(BM_Bundle30Views4500Observations)
    ->Args({1, 0, 1})
    ->Args({2, 0, 1})
    ->Args({2, 1, 1})
    ->Args({2, 0, 0})
    ->ArgNames({"threads", "pantilt", "stddev"})
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace ptzcal::calib

BENCHMARK_MAIN();
