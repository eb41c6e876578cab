// Accuracy harness: Hartley, "Self-calibration of stationary cameras", Tables 1, 3, 4 (Section
// 10.1, linear Choleski algorithm) and 8 (Section 13.1, two views, square pixels, non-iterative
// columns), printed with the paper's numbers beside ours. The protocols are in
// calib/geometry/hartley_experiment.h; the pipeline is Section 5.1/5.2 DLT + chaining, then
// Section 6 or Section 11. Principal points are printed relative to the image centre, as in the
// paper. Usage: bench_hartley_tables [seed]  (default 1).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "calib/geometry/hartley_experiment.h"

namespace ptzcal::calib {
namespace {

namespace hx = hartley_experiment;

struct Row {
  double noise, ku, kv, pu, pv, skew;
};

void PrintRotating(const char* title, const hx::MultiViewSetup& setup, const std::vector<Row>& paper,
                   uint64_t seed) {
  std::printf("\n%s\n", title);
  std::printf("%6s | %9s %9s %7s %7s %6s | %9s %9s %7s %7s %6s\n", "noise", "k_u", "k_v", "p_u",
              "p_v", "skew", "paper k_u", "k_v", "p_u", "p_v", "skew");
  const auto config = hx::MakeMultiView(setup, seed);
  for (const Row& p : paper) {
    auto r = hx::RunRotatingLinear(config, p.noise);
    if (r) {
      const Intrinsics& k = r->intrinsics;
      std::printf("%6.3f | %9.1f %9.1f %7.1f %7.1f %6.1f |", p.noise, k.fx, k.fy, k.cx - 350.0,
                  k.cy - 230.0, k.skew);
    } else {
      std::printf("%6.3f | %-45s |", p.noise, r.error().ToString().substr(0, 45).c_str());
    }
    if (std::isnan(p.ku))
      std::printf(" %9s\n", "failed (not positive definite)");
    else
      std::printf(" %9.1f %9.1f %7.1f %7.1f %6.1f\n", p.ku, p.kv, p.pu, p.pv, p.skew);
  }
}

void PrintTable3(uint64_t seed) {
  std::printf("\nTable 3: 100 runs, 3 views within 10 deg, Choleski (linear) algorithm\n");
  std::printf("  Section 6 = Hartley's equations from the chained homographies of view 0, unweighted;\n"
              "  weighted = the same equations from all three pairwise DLTs, each weighted by its\n"
              "  homography's covariance (CalibrateRotatingWeighted). Seeds %llu-%llu.\n",
              static_cast<unsigned long long>(seed), static_cast<unsigned long long>(seed + 99));
  std::printf("%6s %-9s %-5s | %8s %8s %7s %7s %6s | %8s %8s %7s %7s %6s\n", "noise", "method",
              "stat", "k_u", "k_v", "p_u", "p_v", "skew", "paper", "k_v", "p_u", "p_v", "skew");
  const double paper[2][2][5] = {{{997.6, 997.8, 0.9, -1.1, -0.1}, {24.5, 24.3, 7.5, 8.7, 1.0}},
                                 {{1005.7, 1006.3, -1.8, -0.5, -0.1}, {81.9, 92.1, 24.4, 4.4, 8.5}}};
  for (int ni = 0; ni < 2; ++ni) {
    const double noise = ni == 0 ? 1.0 : 2.0;
    for (const auto method : {hx::LinearMethod::kSection6, hx::LinearMethod::kWeighted}) {
      const char* name = method == hx::LinearMethod::kWeighted ? "weighted" : "Section 6";
      const hx::Table3Statistics st = hx::RunTable3(noise, seed, 100, method);
      const double* mean = st.mean;
      const double* sd = st.sigma;
      std::printf("%6.1f %-9s %-5s | %8.1f %8.1f %7.1f %7.1f %6.1f | %8.1f %8.1f %7.1f %7.1f %6.1f\n",
                  noise, name, "mean", mean[0], mean[1], mean[2], mean[3], mean[4], paper[ni][0][0],
                  paper[ni][0][1], paper[ni][0][2], paper[ni][0][3], paper[ni][0][4]);
      std::printf("%6s %-9s %-5s | %8.1f %8.1f %7.1f %7.1f %6.1f | %8.1f %8.1f %7.1f %7.1f %6.1f\n",
                  "", "", "sigma", sd[0], sd[1], sd[2], sd[3], sd[4], paper[ni][1][0],
                  paper[ni][1][1], paper[ni][1][2], paper[ni][1][3], paper[ni][1][4]);
      std::printf("%6s over %d runs; %d flagged focal-unobservable (near-exceptional, Section 12), "
                  "%d failed; k_u median %.1f, robust sigma %.1f, %d runs off by > 15%%\n",
                  "", st.ok, st.flagged, st.failed, st.ku_median, st.ku_robust_sigma, st.ku_far);
    }
  }
  // 100 runs leave the plain sigma at the mercy of one or two draws: every block of 100 seeds of
  // the next 1000, and all 1000 together.
  std::printf("\nTable 3 at noise 1.0 over ten blocks of 100 seeds (k_u mean / sigma):\n");
  std::printf("%-13s | %-17s | %-17s\n", "seeds", "Section 6", "weighted");
  for (int block = 0; block <= 10; ++block) {
    const uint64_t first = seed + (block == 10 ? 0 : 100 * block);
    const int runs = block == 10 ? 1000 : 100;
    const auto a = hx::RunTable3(1.0, first, runs, hx::LinearMethod::kSection6);
    const auto b = hx::RunTable3(1.0, first, runs, hx::LinearMethod::kWeighted);
    char label[32];
    std::snprintf(label, sizeof label, "%llu-%llu", static_cast<unsigned long long>(first),
                  static_cast<unsigned long long>(first + runs - 1));
    std::printf("%-13s | %7.1f / %6.1f  | %7.1f / %6.1f   (%d + %d flagged)\n", label, a.mean[0],
                a.sigma[0], b.mean[0], b.sigma[0], a.flagged, b.flagged);
  }
}

void PrintTable8(uint64_t seed) {
  std::printf("\nTable 8: two views, 50%% overlap (19.29 deg about y), square pixels, "
              "non-iterative\n");
  std::printf("%6s | %8s %6s %6s %6s %6s | %8s %6s %6s %6s %6s\n", "noise", "k_u", "skew", "p_u",
              "p_v", "angle", "paper", "skew", "p_u", "p_v", "angle");
  const double paper[9][6] = {{0.0, 1000.0, 0.0, 20.0, 30.0, 19.29},  {0.1, 1002.3, 0.7, 19.8, 31.0, 19.25},
                              {0.25, 1005.7, 1.9, 19.6, 32.6, 19.18}, {0.5, 1011.7, 3.8, 19.2, 35.2, 19.07},
                              {1.0, 1023.5, 9.6, 18.2, 40.7, 18.86},  {2.0, 1050.7, 21.2, 16.3, 52.4, 18.38},
                              {3.0, 1082.3, 35.5, 14.4, 65.5, 17.85}, {4.0, 1119.0, 53.4, 12.4, 80.2, 17.27},
                              {5.0, 1162.2, 76.0, 10.4, 97.0, 16.62}};
  const auto config = hx::MakeTwoView({}, seed);
  for (const auto& p : paper) {
    auto r = hx::RunTwoView(config, p[0], TwoViewConstraint::kSquarePixels);
    if (r) {
      const Intrinsics& k = r->intrinsics;
      std::printf("%6.2f | %8.1f %6.1f %6.1f %6.1f %6.2f |", p[0], k.fx, k.skew, k.cx - 350.0,
                  k.cy - 230.0, r->rotation_angle_deg);
    } else {
      std::printf("%6.2f | %-38s |", p[0], r.error().ToString().substr(0, 38).c_str());
    }
    std::printf(" %8.1f %6.1f %6.1f %6.1f %6.2f\n", p[1], p[2], p[3], p[4], p[5]);
  }
}

}  // namespace
}  // namespace ptzcal::calib

int main(int argc, char** argv) {
  using namespace ptzcal::calib;
  const uint64_t seed = argc > 1 ? std::strtoull(argv[1], nullptr, 10) : 1;
  std::printf("Hartley, Self-calibration of stationary cameras: synthetic tables (seed %llu).\n"
              "Single-run tables use one configuration and one noise direction per pixel, "
              "scaled by the noise level (as the paper does); the paper's own random draw "
              "differs, so compare trends and magnitudes.\n",
              static_cast<unsigned long long>(seed));
  const double nan = std::nan("");
  PrintRotating("Table 1: 3 views within 10 deg, Choleski (linear) algorithm, one run per noise",
                {.num_views = 3, .cone_deg = 10.0},
                {{0.125, 995.3, 995.8, -0.5, 1.3, 0.1},
                 {0.25, 990.6, 991.5, -1.0, 2.5, 0.2},
                 {0.5, 981.4, 983.2, -2.0, 4.9, 0.3},
                 {1.0, 963.4, 967.0, -3.6, 9.4, 0.6},
                 {2.0, 946.0, 952.6, -7.3, 20.9, 1.2},
                 {4.0, 898.2, 910.0, -10.2, 35.8, 2.2},
                 {8.0, 864.4, 882.3, -10.8, 40.1, 5.4},
                 {16.0, 715.9, 744.6, 54.5, 20.4, -4.6}},
                seed);
  PrintTable3(seed);
  PrintRotating("Table 4: 10 views within 30 deg, Choleski (linear) algorithm, one run per noise",
                {.num_views = 10, .cone_deg = 30.0},
                {{0.125, 996.1, 997.0, -1.7, 2.0, -2.2},
                 {0.25, 992.9, 994.3, -3.4, 4.4, -4.3},
                 {0.5, 986.0, 988.9, -6.8, 8.5, -8.6},
                 {1.0, 970.7, 976.6, -14.2, 16.2, -17.4},
                 {2.0, 945.8, 958.0, -29.0, 28.7, -33.3},
                 {4.0, 1224.9, 1163.7, -30.8, -310.8, -44.6},
                 {8.0, 739.1, 815.4, -95.0, 15.4, -83.0},
                 {16.0, nan, nan, nan, nan, nan}},
                seed);
  PrintTable8(seed);
  return 0;
}
