// Speed of the Kim-Hong closed form per homography (target: under 1 us median), of the previous
// linear method, and of the Section 3 refinement of one pair with 100 points (target: under
// 1 ms median), on the Section 4.1 protocol's data.
#include <benchmark/benchmark.h>

#include <vector>

#include "calib/core/rotation.h"
#include "calib/geometry/homography.h"
#include "calib/pantilt/kim_hong_simulation.h"
#include "calib/pantilt/pan_tilt_closed_form.h"
#include "calib/pantilt/pan_tilt_refine.h"
#include "calib/pantilt/varying_focal_linear.h"

namespace ptzcal::calib {
namespace {

std::vector<Eigen::Matrix3d> NoisyHomographies(int n) {
  KimHongProtocol p;
  p.noise_sigma_px = 1.0;
  std::vector<Eigen::Matrix3d> out;
  for (int i = 0; i < n; ++i) {
    const auto r = PanTiltFromPoints(MakeKimHongTrial(p, DegToRad(1.0), 1 + i).noisy, p.image_size);
    if (r) out.push_back(r->k_from_0_centred);
  }
  return out;
}

void BM_PanTiltClosedForm(benchmark::State& state) {
  const auto hs = NoisyHomographies(64);
  PanTiltClosedFormOptions options;
  options.max_structure_error = 1e300;
  size_t i = 0;
  for (auto _ : state) {
    auto r = PanTiltFromHomography(hs[i++ % hs.size()], options);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_PanTiltClosedForm)->Repetitions(5)->ReportAggregatesOnly(true);

void BM_VaryingFocalLinear(benchmark::State& state) {
  const auto hs = NoisyHomographies(64);
  size_t i = 0;
  for (auto _ : state) {
    auto r = VaryingFocalFromHomography(hs[i++ % hs.size()], {.conditioning_scale_px = 500.0});
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_VaryingFocalLinear)->Repetitions(5)->ReportAggregatesOnly(true);

// The refinement of one pair with 100 points from the closed-form start; range(0): objective
// (0 eq 18, 1 two-sided ML), range(1): the uncertainty of the estimate -- covariance and the
// profile-likelihood interval of f0 (a few more solves) -- computed (1) or not (0). /x/0 is the
// refinement itself, the figure the 1 ms target is about.
void BM_PanTiltRefine100(benchmark::State& state) {
  KimHongProtocol p;
  p.noise_sigma_px = 1.0;
  std::vector<PanTiltFrameMatches> frames;
  std::vector<PanTiltCalibration> starts;
  for (int i = 0; i < 16; ++i) {
    PanTiltFrameMatches m{MakeKimHongTrial(p, DegToRad(2.0), 50 + i).noisy, {}};
    const auto cf = PanTiltFromPoints(m.points, p.image_size);
    if (!cf) continue;
    frames.push_back(m);
    starts.push_back(cf->calibration);
  }
  PanTiltRefineOptions options;
  options.image_size = p.image_size;
  options.objective = state.range(0) == 0 ? PanTiltObjective::kOneSided : PanTiltObjective::kTwoSided;
  options.compute_covariance = state.range(1) != 0;
  options.profile_f0_interval = state.range(1) != 0;
  size_t i = 0;
  for (auto _ : state) {
    const size_t k = i++ % frames.size();
    const PanTiltFrameParams start{starts[k].fk_px, starts[k].alpha_rad, starts[k].beta_rad};
    auto r = RefinePanTilt(std::span(&frames[k], 1), starts[k].f0_px, std::span(&start, 1), options);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_PanTiltRefine100)
    ->ArgsProduct({{0, 1}, {0, 1}})
    ->Unit(benchmark::kMicrosecond)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);

}  // namespace
}  // namespace ptzcal::calib

BENCHMARK_MAIN();
