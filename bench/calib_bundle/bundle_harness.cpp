// Paper-reproduction harness for the rotating-camera bundle: Hartley, "Self-calibration of
// stationary cameras", Tables 2 and 5 (Levenberg-Marquardt, 3 and 10 views), Table 3's Marquardt
// rows (100 runs, 3 views), Table 8 (LM column,
// two views, k_u = k_v, zero skew), the known-rotation experiment of Section 13, and the
// Cramer-Rao table (Monte-Carlo RMSE of fx over 200 runs / CRB at sigma 0.5 and 1.0 px on the
// 10-view set-up). Prints our numbers beside the paper's. Hartley initialises LM from his linear
// method; here every run starts from the truth perturbed (focal +-3%, principal point +-6 px,
// rotations 0.5 deg), so the rows measure the ML estimate, not the initialisation. Hartley's
// single-run rows depend on his particular noise draw: compare the trend, not the digits.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "calib/bundle/bundle_scenes.h"
#include "calib/bundle/rotating_bundle.h"
#include "calib/geometry/hartley_experiment.h"
#include "tests/unit/calib_bundle/crb.h"

namespace ptzcal::calib {
namespace {

void Perturb(RotatingBundleProblem* p, uint64_t seed, bool square) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  auto& k = p->groups[0].intrinsics;
  k.fx *= 1.0 + 0.03 * u(rng);
  k.fy = square ? k.fx : k.fy * (1.0 + 0.03 * u(rng));
  k.cx += 6.0 * u(rng);
  k.cy += 6.0 * u(rng);
  for (size_t f = 1; f < p->frames.size(); ++f) {
    const Eigen::Vector3d w(u(rng), u(rng), u(rng));
    p->frames[f].ref_from_cam =
        p->frames[f].ref_from_cam * Eigen::AngleAxisd(DegToRad(0.5), w.normalized()).toRotationMatrix();
  }
  p->initial_rays.clear();
}

struct PaperRow {
  double noise, ku, kv, pu, pv, skew;
};

void FullKTable(const char* title, int views, double cone_deg, const std::vector<PaperRow>& paper) {
  std::printf("\n%s\n", title);
  std::printf("%6s | %8s %8s %7s %7s %6s | %8s %8s %7s %7s %6s | %s\n", "noise", "k_u", "k_v", "p_u", "p_v",
              "skew", "paper", "k_v", "p_u", "p_v", "skew", "iter");
  const BundleScene scene = MakeHartleyConeScene(views, cone_deg, 100, 1994);
  const double cx0 = 350.0, cy0 = 230.0;
  for (const PaperRow& row : paper) {
    // Same noise directions at every level, scaled (as in Hartley's tables).
    RotatingBundleProblem p = MakeBundleProblem(scene, row.noise, 7);
    Perturb(&p, 8, false);
    RotatingBundleOptions o;
    o.max_iterations = 200;
    const auto res = SolveRotatingBundle(p, o);
    if (!res) {
      std::printf("%6.3f | %s\n", row.noise, res.error().ToString().c_str());
      continue;
    }
    const Intrinsics& k = res->intrinsics[0];
    std::printf("%6.3f | %8.1f %8.1f %7.1f %7.1f %6.1f | %8.1f %8.1f %7.1f %7.1f %6.1f | %d\n", row.noise, k.fx,
                k.fy, k.cx - cx0, k.cy - cy0, k.skew, row.ku, row.kv, row.pu, row.pv, row.skew, res->iterations);
  }
}

void Table8() {
  struct Row {
    double noise, ku, pu, pv;
  };
  const std::vector<Row> paper{{0.0, 1000.0, 20.0, 30.0},  {0.1, 1002.3, 19.9, 31.0},  {0.25, 1005.7, 19.7, 32.5},
                               {0.5, 1011.4, 19.4, 35.1},  {1.0, 1022.5, 18.7, 40.4},  {2.0, 1046.6, 17.4, 51.9},
                               {3.0, 1072.5, 15.9, 64.5},  {4.0, 1100.3, 14.3, 78.5},  {5.0, 1130.4, 12.5, 94.1}};
  std::printf("\nHartley Table 8 (LM column): two views, 50%% overlap, 19.29 deg about y, k_u = k_v, skew 0\n");
  std::printf("%6s | %8s %7s %7s %7s | %8s %7s %7s\n", "noise", "k_u", "p_u", "p_v", "angle", "paper", "p_u", "p_v");
  const BundleScene scene = MakeHartleyTwoViewScene(100, 1994);
  for (const Row& row : paper) {
    RotatingBundleProblem p = MakeBundleProblem(scene, row.noise, 7);
    Perturb(&p, 8, true);
    RotatingBundleOptions o;
    o.square_pixels = o.zero_skew = true;
    o.max_iterations = 200;
    const auto res = SolveRotatingBundle(p, o);
    if (!res) {
      std::printf("%6.2f | %s\n", row.noise, res.error().ToString().c_str());
      continue;
    }
    const Intrinsics& k = res->intrinsics[0];
    const double angle = RadToDeg(Eigen::AngleAxisd(res->frames[1].ref_from_cam).angle());
    std::printf("%6.2f | %8.1f %7.1f %7.1f %7.2f | %8.1f %7.1f %7.1f\n", row.noise, k.fx, k.cx - 350.0, k.cy - 230.0,
                angle, row.ku, row.pu, row.pv);
  }
}

void Section13() {
  std::printf("\nHartley Section 13: Table 8 data at 2.0 px, rotation known\n");
  std::printf("paper (one run): k_u = k_v = 1000.35, p_u = 15.9, p_v = 47.7\n");
  const BundleScene scene = MakeHartleyTwoViewScene(100, 1994);
  RotatingBundleOptions o;
  o.square_pixels = o.zero_skew = true;
  const auto one_run = [&](uint64_t noise_seed, uint64_t start_seed, int mode) {
    RotatingBundleProblem truth = MakeBundleProblem(scene, 2.0, noise_seed);
    RotatingBundleProblem p = truth;
    Perturb(&p, start_seed, true);
    RotatingBundleOptions oo = o;
    if (mode == 1) {
      for (size_t f = 0; f < p.frames.size(); ++f) p.frames[f].ref_from_cam = truth.frames[f].ref_from_cam;
      oo.fix_rotations = true;
    } else if (mode == 2) {
      p.frames[0].pan_deg = 0.0;
      p.frames[0].tilt_deg = 0.0;
      p.frames[1].pan_deg = 19.29;
      p.frames[1].tilt_deg = 0.0;
      oo.prior_sigma_deg = 0.001;
    }
    return SolveRotatingBundle(p, oo);
  };
  const char* names[3] = {"rotation unknown", "rotation fixed", "priors 0.001 deg"};
  std::printf("%-18s | %9s %7s %7s | %s\n", "", "k_u", "p_u", "p_v", "k_u rel. RMS error, 100 runs");
  for (int mode = 0; mode < 3; ++mode) {
    const auto r = one_run(7, 8, mode);
    double se = 0.0;
    int n = 0;
    for (int run = 0; run < 100; ++run) {
      const auto rr = one_run(300 + run, 900 + run, mode);
      if (!rr) continue;
      se += std::pow(rr->intrinsics[0].fx / 1000.0 - 1.0, 2);
      ++n;
    }
    if (!r) continue;
    std::printf("%-18s | %9.2f %7.1f %7.1f | %.4f%%\n", names[mode], r->intrinsics[0].fx,
                r->intrinsics[0].cx - 350.0, r->intrinsics[0].cy - 230.0, 100.0 * std::sqrt(se / n));
  }
}

void CramerRaoTable() {
  std::printf("\nCramer-Rao table: Hartley 10-view set-up (cone 30 deg, 100 points), free fx = fy, cx, cy, skew 0;"
              " 200 Monte-Carlo runs\n");
  std::printf("%6s | %9s %9s %9s %12s %10s\n", "sigma", "CRB fx", "RMSE fx", "RMSE/CRB", "RMS rep. sd", "rep./RMSE");
  const BundleScene scene = MakeHartleyConeScene(10, 30.0, 100, 2024);
  for (double sigma : {0.5, 1.0}) {
    const double crb = testing::FocalCramerRaoBound(scene, sigma);
    double se = 0.0, sr = 0.0;
    int n = 0;
    RotatingBundleOptions o;
    o.square_pixels = o.zero_skew = true;
    for (int r = 0; r < 200; ++r) {
      RotatingBundleProblem p = MakeBundleProblem(scene, sigma, 1000 + r);
      Perturb(&p, 5000 + r, true);
      const auto res = SolveRotatingBundle(p, o);
      if (!res || !res->stddev[0].fx) continue;
      se += std::pow(res->intrinsics[0].fx - 1000.0, 2);
      sr += std::pow(*res->stddev[0].fx, 2);
      ++n;
    }
    const double rmse = std::sqrt(se / n), rep = std::sqrt(sr / n);
    std::printf("%6.2f | %9.3f %9.3f %9.3f %12.3f %10.3f   (%d runs)\n", sigma, crb, rmse, rmse / crb, rep, rep / rmse, n);
  }
}

// Table 3's Marquardt rows: the same 100 configurations (seeds 1-100) and noise as the linear
// rows of bench_hartley_tables, LM started from the weighted linear method, as Hartley starts it
// from his. Runs whose start is flagged focal-unobservable or fails are counted, not refined.
void Table3Marquardt() {
  namespace hx = hartley_experiment;
  std::printf("\nHartley Table 3 (Marquardt rows): 100 runs, 3 views within 10 deg, full K, started "
              "from the weighted linear method (ours | paper)\n");
  std::printf("%6s %-5s | %8s %8s %7s %7s %6s | %8s %8s %7s %7s %6s\n", "noise", "stat", "k_u", "k_v",
              "p_u", "p_v", "skew", "paper", "k_v", "p_u", "p_v", "skew");
  const double paper[2][2][5] = {{{1016.2, 1016.4, 5.6, -13.0, -0.2}, {29.1, 29.2, 7.5, 14.7, 0.9}},
                                 {{979.4, 976.1, 18.5, -1.1, -4.2}, {44.0, 45.2, 15.2, 2.8, 7.5}}};
  for (int ni = 0; ni < 2; ++ni) {
    const double noise = ni == 0 ? 1.0 : 2.0;
    double sum[5] = {0}, sum_sq[5] = {0};
    int n = 0, skipped = 0;
    for (uint64_t seed = 1; seed <= 100; ++seed) {
      const hx::Configuration c = hx::MakeMultiView({}, seed);
      const auto lin = hx::RunRotatingWeighted(c, noise);
      if (!lin || !lin->unobservable.empty()) {
        ++skipped;
        continue;
      }
      RotatingBundleProblem p;
      p.image_size = hx::kImageSize;
      p.groups.push_back({lin->intrinsics, {}});
      for (size_t v = 0; v < c.views.size(); ++v) {
        BundleFrame f;
        f.id = c.views[v].id;
        f.ref_from_cam = lin->ref_from_cam[v];
        p.frames.push_back(f);
      }
      for (size_t v = 0; v < c.views.size(); ++v)
        for (const auto& o : c.observations[v])
          p.observations.push_back({static_cast<int>(v), o.point, o.clean + noise * o.unit_noise});
      RotatingBundleOptions o;
      o.max_iterations = 200;
      o.compute_uncertainty = false;
      const auto res = SolveRotatingBundle(p, o);
      if (!res) {
        ++skipped;
        continue;
      }
      const Intrinsics& k = res->intrinsics[0];
      const double v[5] = {k.fx, k.fy, k.cx - 350.0, k.cy - 230.0, k.skew};
      for (int i = 0; i < 5; ++i) {
        sum[i] += v[i];
        sum_sq[i] += v[i] * v[i];
      }
      ++n;
    }
    double mean[5], sd[5];
    for (int i = 0; i < 5; ++i) {
      mean[i] = sum[i] / n;
      sd[i] = std::sqrt(std::max(0.0, sum_sq[i] / n - mean[i] * mean[i]));
    }
    std::printf("%6.1f %-5s | %8.1f %8.1f %7.1f %7.1f %6.1f | %8.1f %8.1f %7.1f %7.1f %6.1f\n", noise, "mean",
                mean[0], mean[1], mean[2], mean[3], mean[4], paper[ni][0][0], paper[ni][0][1], paper[ni][0][2],
                paper[ni][0][3], paper[ni][0][4]);
    std::printf("%6s %-5s | %8.1f %8.1f %7.1f %7.1f %6.1f | %8.1f %8.1f %7.1f %7.1f %6.1f\n", "", "sigma", sd[0],
                sd[1], sd[2], sd[3], sd[4], paper[ni][1][0], paper[ni][1][1], paper[ni][1][2], paper[ni][1][3],
                paper[ni][1][4]);
    std::printf("%6s over %d runs (%d not refined: start flagged or failed)\n", "", n, skipped);
  }
}

}  // namespace
}  // namespace ptzcal::calib

int main() {
  using ptzcal::calib::PaperRow;
  ptzcal::calib::FullKTable(
      "Hartley Table 2 (LM): three views within 10 deg, full K (ours | paper)", 3, 10.0,
      {{0.0, 1000.0, 1000.0, 0.0, 0.0, 0.0},
       {0.125, 999.2, 999.5, -0.2, -0.3, 0.0},
       {0.25, 998.4, 999.0, -0.4, -0.5, 0.1},
       {0.5, 996.8, 998.0, -0.7, -0.9, 0.1},
       {1.0, 993.5, 996.0, -1.5, -1.8, 0.2},
       {2.0, 956.1, 960.7, -7.5, 19.1, 0.8},
       {4.0, 946.0, 955.3, -12.4, 26.4, 1.5},
       {8.0, 938.7, 956.6, -15.8, 23.6, 3.7},
       {16.0, 1077.9, 1108.7, -0.2, -13.7, 5.1}});
  ptzcal::calib::FullKTable(
      "Hartley Table 5 (LM): ten views within 30 deg, full K (ours | paper)", 10, 30.0,
      {{0.0, 1000.0, 1000.0, 0.0, 0.0, 0.0},
       {0.125, 1000.8, 1000.6, 0.1, -0.2, -0.2},
       {0.25, 1002.3, 1001.8, -0.0, -0.6, -0.3},
       {0.5, 1004.5, 1003.7, -0.1, -1.2, -0.6},
       {1.0, 1008.8, 1007.0, -0.2, -2.7, -1.2},
       {2.0, 972.2, 968.1, -10.8, 17.6, -0.8},
       {4.0, 1489.0, 1467.2, -27.7, -240.2, -16.3},
       {8.0, 984.5, 971.9, -14.0, 5.0, -3.2}});
  ptzcal::calib::Table3Marquardt();
  ptzcal::calib::Table8();
  ptzcal::calib::Section13();
  ptzcal::calib::CramerRaoTable();
  return 0;
}
