// Undistortion of 1e6 pixels per model with Ma Table II's "public" coefficients and intrinsics,
// spread uniformly over a 640x480 image: model (6) by safeguarded Newton, (7) and (12) by the
// closed-form cubic. One benchmark iteration is the whole million points.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <random>
#include <vector>

#include "calib/core/distortion_inverse.h"

namespace ptzcal::calib {
namespace {

constexpr int kPoints = 1'000'000;

struct Case {
  Distortion distortion;
  Intrinsics intrinsics;
};

Case MakeCase(DistortionModel m) {
  switch (m) {
    case DistortionModel::kPoly:
      return {{m, {-0.2286, 0.1905, 0.0}, 0.0}, {832.4860, 832.5157, 0.2042, 303.9605, 206.5811}};
    case DistortionModel::kAnalytic:
      return {{m, {-0.0215, -0.1566, 0.0}, 0.0}, {833.6508, 833.6866, 0.2075, 303.9847, 206.5553}};
    case DistortionModel::kPiecewise:
      return {{m, {0.9908, -0.0936, 0.9653}, 0.426}, {831.7068, 831.7362, 0.2047, 303.9738, 206.5670}};
    case DistortionModel::kNone:
      break;
  }
  return {Distortion::Identity(DistortionModel::kNone), {832.5, 832.5, 0.0, 320.0, 240.0}};
}

const std::vector<Eigen::Vector2d>& Pixels() {
  static const std::vector<Eigen::Vector2d> pixels = [] {
    std::mt19937_64 rng(42);
    std::uniform_real_distribution<double> u(0.0, 640.0), v(0.0, 480.0);
    std::vector<Eigen::Vector2d> p(kPoints);
    for (auto& x : p) x = {u(rng), v(rng)};
    return p;
  }();
  return pixels;
}

void BM_UndistortPixels(benchmark::State& state) {
  const auto model = static_cast<DistortionModel>(state.range(0));
  const Case c = MakeCase(model);
  const auto& pixels = Pixels();
  int failures = 0;
  for (auto _ : state) {
    double sum = 0.0;
    for (const auto& px : pixels) {
      const auto r = UndistortPixel(c.intrinsics, c.distortion, px);
      if (r) {
        sum += r->point.x();
      } else {
        ++failures;
      }
    }
    benchmark::DoNotOptimize(sum);
  }
  if (failures > 0) state.SkipWithError("undistortion failed for some pixels");
  state.SetLabel(std::string(ToString(model)));
  state.SetItemsProcessed(state.iterations() * kPoints);
}

BENCHMARK(BM_UndistortPixels)
    ->Arg(static_cast<int>(DistortionModel::kNone))
    ->Arg(static_cast<int>(DistortionModel::kPoly))
    ->Arg(static_cast<int>(DistortionModel::kAnalytic))
    ->Arg(static_cast<int>(DistortionModel::kPiecewise))
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);

// The forward model on the same pixels, for scale.
void BM_DistortPixels(benchmark::State& state) {
  const auto model = static_cast<DistortionModel>(state.range(0));
  const Case c = MakeCase(model);
  const auto& pixels = Pixels();
  for (auto _ : state) {
    double sum = 0.0;
    for (const auto& px : pixels) sum += DistortPixel(c.intrinsics, c.distortion, px).x();
    benchmark::DoNotOptimize(sum);
  }
  state.SetLabel(std::string(ToString(model)));
  state.SetItemsProcessed(state.iterations() * kPoints);
}

BENCHMARK(BM_DistortPixels)
    ->Arg(static_cast<int>(DistortionModel::kPoly))
    ->Arg(static_cast<int>(DistortionModel::kAnalytic))
    ->Arg(static_cast<int>(DistortionModel::kPiecewise))
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);

}  // namespace
}  // namespace ptzcal::calib

BENCHMARK_MAIN();
