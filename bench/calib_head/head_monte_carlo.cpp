// Monte Carlo of the head terms on synthetic matches: over N jobs (default 100) of the head-errors
// set-up (a 6x lens, 700 to 4200 px, k1 -0.08, zoom settings 0, 0.5 and 1; a head reporting
// 1.004 x true pan and 0.997 x true tilt + 0.7 deg, collimation 0.3, trunnion 0.2, camera roll 0.5
// deg; true encoder readings jittered by up to 0.05 deg about the plan and reported quantised to
// 0.01 deg; 0.3 px noise on every matched coordinate), the mean and
// sd of (truth - estimate) / reported sd per term. A well calibrated estimator gives mean 0, sd 1;
// the target is mean within +-0.25 and sd in 0.75 .. 1.33.
//
//   calib_head_monte_carlo [runs] [pixel_sigma]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "calib/bundle/head_estimation.h"
#include "calib/bundle/head_scenes.h"

using namespace ptzcal::calib;

namespace {

HeadSceneSetting Setting(double f, double cx, double cy, double centre_tilt) {
  HeadSceneSetting s;
  s.lens.intrinsics = Intrinsics::SquarePixels(f, cx, cy);
  s.lens.distortion.model = DistortionModel::kPoly;
  s.lens.distortion.coeffs = {-0.08, 0.0, 0.0};
  const double hfov = 2.0 * RadToDeg(std::atan(320.0 / f));
  s.pans_deg = {-0.6 * hfov, -0.3 * hfov, 0.0, 0.3 * hfov, 0.6 * hfov};
  s.tilts_deg = {-0.4 * hfov, 0.0, 0.4 * hfov};
  s.centre_tilt_deg = centre_tilt;
  return s;
}

double Term(const HeadGeometry& h, int i) {
  const double v[kNumHeadTerms] = {h.pan_scale, h.tilt_scale, h.tilt_offset_deg, h.collimation_deg, h.trunnion_deg,
                                   h.camera_roll_deg};
  return v[i];
}

}  // namespace

int main(int argc, char** argv) {
  const int runs = argc > 1 ? std::atoi(argv[1]) : 100;
  const double sigma_px = argc > 2 ? std::atof(argv[2]) : 0.3;
  HeadSceneOptions o;
  o.head.pan_scale = 1.0 / 1.004;
  o.head.tilt_scale = 1.0 / 0.997;
  o.head.tilt_offset_deg = -0.7 / 0.997;
  o.head.collimation_deg = 0.3;
  o.head.trunnion_deg = 0.2;
  o.head.camera_roll_deg = 0.5;
  o.settings = {Setting(700.0, 326.0, 236.0, 5.0), Setting(1714.6, 329.0, 234.0, 0.0), Setting(4200.0, 331.0, 232.0, 0.0)};
  o.points_per_view = 30;
  o.pixel_sigma = sigma_px;
  o.step_deg = 0.01;

  HeadEstimationOptions eo;
  eo.bundle.distortion_model = DistortionModel::kPoly;
  eo.bundle.square_pixels = true;
  eo.bundle.zero_skew = true;
  eo.head.pan_sigma_deg = o.step_deg / std::sqrt(12.0);
  eo.head.tilt_sigma_deg = o.step_deg / std::sqrt(12.0);

  std::vector<std::vector<double>> z(kNumHeadTerms);
  std::printf("run");
  std::fflush(stdout);
  std::vector<double> sd_sum(kNumHeadTerms, 0.0);
  int failed = 0, nulls = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (int run = 0; run < runs; ++run) {
    o.seed = 1000 + static_cast<uint64_t>(run);
    auto scene = MakeHeadScene(o);
    if (!scene) {
      ++failed;
      continue;
    }
    RotatingBundleProblem p = scene->problem;
    for (auto& g : p.groups) {  // start 2% off in focal, a few pixels off in the principal point
      g.intrinsics.fx *= 1.02;
      g.intrinsics.fy *= 1.02;
      g.intrinsics.cx -= 4.0;
      g.intrinsics.cy += 3.0;
      g.distortion.coeffs = {0.0, 0.0, 0.0};
    }
    p.initial_rays.clear();
    auto r = EstimateHead(p, eo);
    if (!r) {
      ++failed;
      continue;
    }
    std::printf(" %d", run + 1);
    std::fflush(stdout);
    for (int i = 0; i < kNumHeadTerms; ++i) {
      if (!r->uncertainty[i].stddev) {
        ++nulls;
        continue;
      }
      const double sd = *r->uncertainty[i].stddev;
      z[i].push_back((Term(scene->head, i) - Term(r->head, i)) / sd);
      sd_sum[i] += sd;
    }
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("\n\nHead terms, %d runs, %.2f px noise, 0.01 deg encoder steps (%d failed, %d null terms, %.1f s)\n",
              runs, sigma_px, failed, nulls, seconds);
  std::printf("normalised error (truth - estimate) / reported sd; target mean in [-0.25, 0.25], sd in [0.75, 1.33]\n\n");
  std::printf("| term | truth | mean reported sd | mean | sd | within target |\n|---|---|---|---|---|---|\n");
  bool all = true;
  for (int i = 0; i < kNumHeadTerms; ++i) {
    const auto& v = z[i];
    double m = 0.0, s = 0.0;
    for (double x : v) m += x;
    m /= std::max<size_t>(1, v.size());
    for (double x : v) s += (x - m) * (x - m);
    s = std::sqrt(s / std::max<size_t>(1, v.size() - 1));
    const bool ok = v.size() >= 2 && std::abs(m) <= 0.25 && s >= 0.75 && s <= 1.33;
    all = all && ok;
    std::printf("| %s | %.6g | %.3g | %+.3f | %.3f | %s |\n", kHeadTermNames[i], Term(o.head, i),
                sd_sum[i] / std::max<size_t>(1, v.size()), m, s, ok ? "yes" : "NO");
  }
  return all && failed == 0 ? 0 : 1;
}
