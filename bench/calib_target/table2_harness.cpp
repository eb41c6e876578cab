// Reproduction of Ma, Chen & Moore, "An analytical piecewise radial distortion model for precision
// camera calibration", Table II, "Public" rows: Zhang's five images of 256 corners calibrated with
// models (6), (7) and (12), all parameters refined together. Prints the paper's J, distortion
// coefficients and intrinsics beside ours, with the difference, and our standard deviations.
// Usage: bench_calib_target_table2 [DATA_DIR] (default: the project's tests/data/zhang).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>

#include "calib/target/planar_calibration.h"
#include "calib/target/point_file.h"

namespace {

using ptzcal::calib::DistortionModel;

struct PaperRow {
  DistortionModel model;
  const char* label;
  double j;
  double coeffs[3];
  int num_coeffs;
  double alpha, gamma, u0, beta, v0;  // the table's order
};

constexpr PaperRow kPaper[] = {
    {DistortionModel::kPoly, "(6)", 144.8802, {-0.2286, 0.1905, 0.0}, 2, 832.4860, 0.2042, 303.9605,
     832.5157, 206.5811},
    {DistortionModel::kAnalytic, "(7)", 145.6592, {-0.0215, -0.1566, 0.0}, 2, 833.6508, 0.2075,
     303.9847, 833.6866, 206.5553},
    {DistortionModel::kPiecewise, "(12)", 144.8874, {0.9908, -0.0936, 0.9653}, 3, 831.7068, 0.2047,
     303.9738, 831.7362, 206.5670},
};

}  // namespace

int main(int argc, char** argv) {
  namespace calib = ptzcal::calib;
  const std::string dir = argc > 1 ? std::string(argv[1]) : std::string(PTZCAL_TEST_DATA_DIR) + "/zhang";
  calib::PlanarTargetObservations obs;
  auto model = calib::ReadPointPairsFile(dir + "/Model.txt");
  if (!model) {
    std::fprintf(stderr, "%s\n", model.error().ToString().c_str());
    return 2;
  }
  obs.model_points = *model;
  for (int i = 1; i <= 5; ++i) {
    auto im = calib::ReadPointPairsFile(dir + "/data" + std::to_string(i) + ".txt");
    if (!im) {
      std::fprintf(stderr, "%s\n", im.error().ToString().c_str());
      return 2;
    }
    obs.images.push_back(*im);
  }

  std::printf("Ma, Chen & Moore Table II, \"Public\" images: Zhang's data, %zu images x %zu points\n",
              obs.images.size(), obs.model_points.size());
  std::printf("Acceptance: J within 0.01%%, intrinsics within 0.05 px, coefficients within 1e-3.\n\n");
  std::printf("%-6s %-8s %14s %16s %12s %12s %s\n", "model", "quantity", "paper", "ours", "diff",
              "our stddev", "");
  bool all_ok = true;
  for (const PaperRow& row : kPaper) {
    calib::PlanarCalibrationOptions options;
    options.model = row.model;
    const auto t0 = std::chrono::steady_clock::now();
    const auto r = calib::CalibratePlanarTarget(obs, options);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    if (!r) {
      std::printf("%-6s failed: %s\n", row.label, r.error().ToString().c_str());
      all_ok = false;
      continue;
    }
    auto line = [&](const char* name, double paper, double ours, double tol, bool relative,
                    std::optional<double> sd) {
      const double diff = relative ? (ours - paper) / paper : ours - paper;
      const bool ok = std::abs(diff) <= tol;
      all_ok = all_ok && ok;
      char sd_text[32] = "";
      if (sd) std::snprintf(sd_text, sizeof sd_text, "%12.6f", *sd);
      std::printf("%-6s %-8s %14.4f %16.6f %+12.2e %12s %s%s\n", row.label, name, paper, ours, diff,
                  sd_text, ok ? "ok" : "OUT OF TOLERANCE", relative ? " (relative)" : "");
    };
    const auto& k = r->intrinsics;
    const auto& sd = r->intrinsics_stddev;
    line("J", row.j, r->J, 1e-4, true, std::nullopt);
    for (int i = 0; i < row.num_coeffs; ++i) {
      const char* names3[] = {"f1", "d1", "f2"};
      const char* names2[] = {"k1", "k2"};
      const std::optional<double> csd =
          r->distortion_stddev ? std::optional<double>((*r->distortion_stddev)[i]) : std::nullopt;
      line(row.num_coeffs == 3 ? names3[i] : names2[i], row.coeffs[i], r->distortion.coeffs[i], 1e-3,
           false, csd);
    }
    line("alpha", row.alpha, k.fx, 0.05, false, sd ? std::optional(sd->fx) : std::nullopt);
    line("gamma", row.gamma, k.skew, 0.05, false, sd ? std::optional(sd->skew) : std::nullopt);
    line("u0", row.u0, k.cx, 0.05, false, sd ? std::optional(sd->cx) : std::nullopt);
    line("beta", row.beta, k.fy, 0.05, false, sd ? std::optional(sd->fy) : std::nullopt);
    line("v0", row.v0, k.cy, 0.05, false, sd ? std::optional(sd->cy) : std::nullopt);
    std::printf("%-6s rms %.4f px, residual sigma %.4f px, %d LM iterations", row.label, r->rms_px,
                r->residual_sigma_px, r->iterations);
    if (row.model == DistortionModel::kPiecewise)
      std::printf(", r2 = %.6f after %d r2 updates", r->distortion.r2, r->r2_updates);
    std::printf(", %.0f ms\n\n", ms);
  }
  // For scale: no distortion at all (not in the paper).
  calib::PlanarCalibrationOptions none;
  none.model = DistortionModel::kNone;
  if (const auto r = calib::CalibratePlanarTarget(obs, none))
    std::printf("(none) J = %.4f without a distortion model (not in the paper)\n", r->J);
  std::printf("%s\n", all_ok ? "all rows within the acceptance tolerances"
                             : "SOME ROWS OUT OF TOLERANCE");
  return all_ok ? 0 : 1;
}
