// Are the reported standard deviations of the image path honest? Over many renders (fixed seeds)
// with known truth, the spread of (estimate - truth) / reported sd for fx, cx and cy; an honest
// sd gives a ratio of mean ~0 and sd ~1 (target: sd in [0.75, 1.33]). The true principal points
// are drawn from the principal-point prior the bundle uses (centred on the image centre, sigma
// 3% of the image diagonal), so the prior's share of the reported sd is part of what is tested.
// Prints a table. Options: --sets N (default 30), --seed S, --noise SIGMA (grey levels, 1.5),
// --robust-covariance (the bundle's sandwich covariance instead of the Gauss-Newton one),
// --no-refine (the detected positions, without the photometric refinement of the matches),
// --supersample S (the renderer's samples per pixel and axis, default 2).
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "calib/imagecal/image_selfcal.h"
#include "calib/imagecal/synthetic_sets.h"

namespace {

using namespace ptzcal::calib;

struct Stats {
  std::vector<double> z;
  double Mean() const {
    double m = 0.0;
    for (double v : z) m += v / static_cast<double>(z.size());
    return m;
  }
  double Sd() const {
    const double m = Mean();
    double s = 0.0;
    for (double v : z) s += (v - m) * (v - m);
    return z.size() > 1 ? std::sqrt(s / static_cast<double>(z.size() - 1)) : 0.0;
  }
};

}  // namespace

int main(int argc, char** argv) {
  int sets = 30;
  uint64_t seed = 20261217;
  double noise = 1.5;
  bool robust_covariance = ImageSolveOptions().robust_covariance;  // the image path's default
  bool refine_matches = true;
  int supersample = SyntheticSetOptions{}.supersample;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--sets") && i + 1 < argc) sets = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--seed") && i + 1 < argc) seed = std::strtoull(argv[++i], nullptr, 10);
    else if (!std::strcmp(argv[i], "--noise") && i + 1 < argc) noise = std::atof(argv[++i]);
    else if (!std::strcmp(argv[i], "--robust-covariance")) robust_covariance = true;
    else if (!std::strcmp(argv[i], "--gauss-newton-covariance")) robust_covariance = false;
    else if (!std::strcmp(argv[i], "--no-refine")) refine_matches = false;
    else if (!std::strcmp(argv[i], "--supersample") && i + 1 < argc) supersample = std::atoi(argv[++i]);
    else {
      std::fprintf(stderr, "usage: %s [--sets N] [--seed S] [--noise SIGMA] [--robust-covariance | --gauss-newton-covariance] [--no-refine] [--supersample S]\n", argv[0]);
      return 2;
    }
  }
  // 720x540 (not the mock's 640x480): focal 600-1500 px, k1 of model (6) in [-0.2, 0.05],
  // a 3x3 grid at 35-55% of the field of view, sensor noise sigma 1.5 (--noise).
  const ImageSize size{720, 540};
  const double pp_sigma = selfcal::DefaultPrincipalPointSigmaPx(size);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> focal(600.0, 1500.0), k1(-0.2, 0.05), off(0.35, 0.55);
  std::normal_distribution<double> pp(0.0, pp_sigma);
  Stats fx, cx, cy;
  int failed = 0;
  for (int set = 0; set < sets; ++set) {
    SyntheticSetOptions so;
    so.image_size = size;
    SyntheticZoomSetting s;
    s.intrinsics = Intrinsics::SquarePixels(focal(rng), 0.5 * size.width + pp(rng), 0.5 * size.height + pp(rng));
    s.distortion = Distortion::Identity(DistortionModel::kPoly);
    s.distortion.coeffs[0] = k1(rng);
    s.offsets_fov = GridOffsets(off(rng), off(rng));
    so.settings = {s};
    so.noise_sigma = noise;
    so.supersample = supersample;
    so.seed = seed + static_cast<uint64_t>(set);
    auto rendered = RenderSyntheticSet(so);
    if (!rendered) {
      std::fprintf(stderr, "set %d: %s\n", set, rendered.error().message.c_str());
      return 1;
    }
    ImageSelfCalOptions options;
    options.solve.robust_covariance = robust_covariance;
    options.refine_matches = refine_matches;
    auto r = SelfCalibrateFromImages(rendered->frames, options);
    if (!r || !r->result.ok || !r->result.converged || !r->bundle || r->bundle->stddev.empty()) {
      std::printf("set %d: failed (%s)\n", set, r ? r->result.error.c_str() : r.error().message.c_str());
      ++failed;
      continue;
    }
    const Intrinsics& k = r->bundle->intrinsics[0];
    const IntrinsicsStddev& sd = r->bundle->stddev[0];
    if (!sd.fx || !sd.cx || !sd.cy) {
      std::printf("set %d: no stddev\n", set);
      ++failed;
      continue;
    }
    fx.z.push_back((k.fx - s.intrinsics.fx) / *sd.fx);
    cx.z.push_back((k.cx - s.intrinsics.cx) / *sd.cx);
    cy.z.push_back((k.cy - s.intrinsics.cy) / *sd.cy);
    std::printf("set %2d: f %7.1f (err %+6.3f, sd %6.3f)  cx %6.1f (err %+6.3f, sd %6.3f)  cy %6.1f (err %+6.3f, sd %6.3f)  refined %d/%d\n",
                set, s.intrinsics.fx, k.fx - s.intrinsics.fx, *sd.fx, s.intrinsics.cx, k.cx - s.intrinsics.cx, *sd.cx,
                s.intrinsics.cy, k.cy - s.intrinsics.cy, *sd.cy, r->refined_observations,
                r->refined_observations + r->unrefined_observations);
    std::fflush(stdout);
  }
  std::printf("\n%d sets (%d failed), %dx%d, noise %.2f, principal points drawn from the prior (sigma %.1f px), %s covariance, matches %s\n\n",
              sets, failed, size.width, size.height, noise, pp_sigma, robust_covariance ? "sandwich" : "Gauss-Newton",
              refine_matches ? "refined by patch alignment" : "as detected (--no-refine)");
  std::printf("| parameter | n | mean of (est - truth) / sd | sd of (est - truth) / sd | target sd 0.75-1.33 |\n");
  std::printf("|---|---|---|---|---|\n");
  const std::pair<const char*, const Stats*> rows[] = {{"fx", &fx}, {"cx", &cx}, {"cy", &cy}};
  for (const auto& [name, st] : rows) {
    const double sdv = st->Sd();
    std::printf("| %s | %zu | %+.2f | %.2f | %s |\n", name, st->z.size(), st->Mean(), sdv,
                sdv >= 0.75 && sdv <= 1.33 ? "holds" : "misses");
  }
  return 0;
}
