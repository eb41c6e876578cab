// Reproduction harness for Kim & Hong, "Practical self-calibration of pan-tilt cameras",
// Section 4.1 / Fig. 1 (closed forms), and the issue-3 protocol for the Section 3 refinement.
//
//   kim_hong_fig1 [--out-dir DIR] [--trials N] [--refine-trials N] [--no-refine]
//
// Prints, per noise level and angle, the success rate, mean f0, mean f1/f0 and mean beta1 of the
// proposed closed form and of the previous linear method beside the figures the paper states,
// then the refinement's f0 bias / RMSE against the Cramer-Rao bound; writes DIR/kim_hong_fig1a.png
// (sigma 0.5, 1.0) and DIR/kim_hong_fig1b.png (sigma 1.5, 2.0), success rate against angle.
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cstdio>
#include <cstdlib>
#include <algorithm>
#include <cstring>
#include <string>
#include <vector>

#include "calib/pantilt/kim_hong_simulation.h"

namespace {

using ptzcal::calib::KimHongClosedFormStats;
using ptzcal::calib::KimHongProtocol;

struct Curve {
  std::string label;
  cv::Scalar colour;
  std::vector<double> x, y;  // angle deg, success %
  int marker;                // 0 diamond, 1 square, 2 triangle
};

void DrawMarker(cv::Mat& img, cv::Point p, int kind, const cv::Scalar& c) {
  if (kind == 0) {
    std::vector<cv::Point> pts = {{p.x, p.y - 6}, {p.x + 6, p.y}, {p.x, p.y + 6}, {p.x - 6, p.y}};
    cv::fillConvexPoly(img, pts, c, cv::LINE_AA);
  } else if (kind == 1) {
    cv::rectangle(img, {p.x - 5, p.y - 5}, {p.x + 5, p.y + 5}, c, cv::FILLED, cv::LINE_AA);
  } else {
    std::vector<cv::Point> pts = {{p.x, p.y - 6}, {p.x + 6, p.y + 5}, {p.x - 6, p.y + 5}};
    cv::polylines(img, pts, true, c, 2, cv::LINE_AA);
  }
}

bool WritePlot(const std::string& path, const std::string& title, const std::vector<Curve>& curves) {
  const int w = 900, h = 600, left = 90, right = 30, top = 60, bottom = 80;
  cv::Mat img(h, w, CV_8UC3, cv::Scalar(255, 255, 255));
  const double y_min = 0.0, y_max = 100.0;
  auto to_px = [&](double xv, double yv) {
    const double fx = xv / 1.0, fy = (yv - y_min) / (y_max - y_min);
    return cv::Point(static_cast<int>(left + fx * (w - left - right)),
                     static_cast<int>(h - bottom - fy * (h - top - bottom)));
  };
  const cv::Scalar black(0, 0, 0), grey(220, 220, 220);
  const int font = cv::FONT_HERSHEY_SIMPLEX;
  for (int i = 0; i <= 10; ++i) {  // x ticks every 0.1 deg, y ticks every 10 %
    const cv::Point px = to_px(0.1 * i, y_min), py = to_px(0.0, 10.0 * i);
    cv::line(img, px, to_px(0.1 * i, y_max), grey, 1);
    cv::line(img, py, to_px(1.0, 10.0 * i), grey, 1);
    cv::line(img, px, px + cv::Point(0, 6), black, 1);
    cv::line(img, py, py - cv::Point(6, 0), black, 1);
    char buf[16];
    std::snprintf(buf, sizeof buf, "%.1f", 0.1 * i);
    cv::putText(img, buf, px + cv::Point(-14, 26), font, 0.5, black, 1, cv::LINE_AA);
    std::snprintf(buf, sizeof buf, "%d", 10 * i);
    cv::putText(img, buf, py + cv::Point(-42, 5), font, 0.5, black, 1, cv::LINE_AA);
  }
  cv::line(img, to_px(0, y_min), to_px(1.0, y_min), black, 2);
  cv::line(img, to_px(0, y_min), to_px(0, y_max), black, 2);
  cv::putText(img, "rotation angle alpha1 = beta1 (deg)", {w / 2 - 170, h - 25}, font, 0.6, black, 1,
              cv::LINE_AA);
  cv::Mat ylabel(30, 220, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::putText(ylabel, "success rate (%)", {5, 22}, font, 0.6, black, 1, cv::LINE_AA);
  cv::rotate(ylabel, ylabel, cv::ROTATE_90_COUNTERCLOCKWISE);
  ylabel.copyTo(img(cv::Rect(8, h / 2 - 110, ylabel.cols, ylabel.rows)));
  cv::putText(img, title, {left, 35}, font, 0.7, black, 2, cv::LINE_AA);
  for (size_t k = 0; k < curves.size(); ++k) {
    const Curve& c = curves[k];
    for (size_t i = 0; i < c.x.size(); ++i) {
      const cv::Point p = to_px(c.x[i], c.y[i]);
      if (i > 0) cv::line(img, to_px(c.x[i - 1], c.y[i - 1]), p, c.colour, 2, cv::LINE_AA);
      DrawMarker(img, p, c.marker, c.colour);
    }
    const cv::Point lp(left + 420, h - bottom - 140 + 28 * static_cast<int>(k));
    cv::line(img, lp, lp + cv::Point(40, 0), c.colour, 2, cv::LINE_AA);
    DrawMarker(img, lp + cv::Point(20, 0), c.marker, c.colour);
    cv::putText(img, c.label, lp + cv::Point(50, 5), font, 0.55, black, 1, cv::LINE_AA);
  }
  return cv::imwrite(path, img);
}

}  // namespace

int main(int argc, char** argv) {
  std::string out_dir = ".";
  int trials = 100;
  int refine_trials = 200;
  bool refine = true;
  bool closed_forms = true;
  bool two_sided = false;
  int seed_sets = 1;
  std::vector<double> angles = {0.0, 0.1, 0.2, 0.3, 0.5, 1.0, 2.0, 5.0};
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--out-dir") && i + 1 < argc) {
      out_dir = argv[++i];
    } else if (!std::strcmp(argv[i], "--trials") && i + 1 < argc) {
      trials = std::atoi(argv[++i]);
    } else if (!std::strcmp(argv[i], "--refine-trials") && i + 1 < argc) {
      refine_trials = std::atoi(argv[++i]);
    } else if (!std::strcmp(argv[i], "--no-refine")) {
      refine = false;
    } else if (!std::strcmp(argv[i], "--no-closed-form")) {
      closed_forms = false;
    } else if (!std::strcmp(argv[i], "--two-sided")) {
      two_sided = true;
    } else if (!std::strcmp(argv[i], "--seed-sets") && i + 1 < argc) {
      seed_sets = std::atoi(argv[++i]);
    } else if (!std::strcmp(argv[i], "--angles") && i + 1 < argc) {
      angles.clear();
      for (char* tok = std::strtok(argv[++i], ","); tok; tok = std::strtok(nullptr, ","))
        angles.push_back(std::atof(tok));
    } else {
      std::fprintf(stderr, "usage: %s [--out-dir DIR] [--trials N] [--refine-trials N] [--no-refine]\n"
                   "          [--no-closed-form] [--two-sided] [--seed-sets N] [--angles A,B,...]\n",
                   argv[0]);
      return 2;
    }
  }
  if (trials < 1 || refine_trials < 1 || seed_sets < 1) {
    std::fprintf(stderr, "trial counts must be positive\n");
    return 2;
  }

  if (closed_forms) {
    // What the paper states (Fig. 1 itself is not in the text): the proposed method succeeds in
    // 100% of trials at every angle; the previous one fails up to 0.25 deg (sigma 0.5) and 0.55 deg
    // (sigma 1.0) and is unstable even at 1.0 deg for sigma 1.5 and 2.0.
    const double sigmas[4] = {0.5, 1.0, 1.5, 2.0};
    const char* paper_threshold[4] = {"0.25", "0.55", "> 1.0", "> 1.0"};
    std::vector<std::vector<KimHongClosedFormStats>> all(4);
    for (int si = 0; si < 4; ++si) {
      KimHongProtocol protocol;
      protocol.noise_sigma_px = sigmas[si];
      double threshold = -1.0;
      std::printf("\nKim-Hong Section 4.1, sigma = %.1f px, %d trials per angle "
                  "(f0 = 1000, f1 = 1100, 500x500, 100 points)\n", sigmas[si], trials);
      std::printf("angle | proposed: ok%% (ratio-only) mean f0   f1/f0    beta1 | previous: ok%% mean f0   f1/f0    beta1\n");
      for (int i = 0; i <= 20; ++i) {
        // Same seeds as the acceptance test (tests/unit/calib_pantilt/kim_hong_protocol_test.cpp).
        const auto s = ptzcal::calib::RunKimHongClosedForm(protocol, 0.05 * i, trials, 100000 * (i + 1) + 17);
        all[si].push_back(s);
        std::printf("%5.2f | %8.0f%% (%3d) %8.1f %8.5f %8.3f | %8.0f%% %8.1f %8.5f %8.3f\n", s.angle_deg,
                    100.0 * s.proposed_ok / trials, s.proposed_ratio_only, s.proposed_mean_f0_px,
                    s.proposed_mean_ratio, s.proposed_mean_beta_deg, 100.0 * s.previous_ok / trials,
                    s.previous_mean_f0_px, s.previous_mean_ratio, s.previous_mean_beta_deg);
      }
      for (int i = 20; i >= 0 && all[si][i].previous_ok == trials; --i) threshold = all[si][i].angle_deg;
      if (threshold < 0.0)
        std::printf("previous method: not 100%% even at 1.0 deg (paper: failures %s deg)\n", paper_threshold[si]);
      else
        std::printf("previous method: 100%% from %.2f deg on (paper: failures occur until %s deg); "
                    "proposed: 100%% at every angle (paper: 100%%)\n",
                    threshold, paper_threshold[si]);
    }

    const cv::Scalar blue(200, 60, 0), red(30, 30, 220), green(40, 150, 40), orange(0, 140, 255);
    for (int fig = 0; fig < 2; ++fig) {
      std::vector<Curve> curves;
      char label[64];
      for (int k = 0; k < 2; ++k) {
        const int si = 2 * fig + k;
        Curve prop{"", k == 0 ? blue : orange, {}, {}, 0};
        Curve prev{"", k == 0 ? red : green, {}, {}, k == 0 ? 1 : 2};
        std::snprintf(label, sizeof label, "proposed (%.1f)", sigmas[si]);
        prop.label = label;
        std::snprintf(label, sizeof label, "previous (%.1f)", sigmas[si]);
        prev.label = label;
        for (const auto& s : all[si]) {
          prop.x.push_back(s.angle_deg);
          prop.y.push_back(100.0 * s.proposed_ok / trials);
          prev.x.push_back(s.angle_deg);
          prev.y.push_back(100.0 * s.previous_ok / trials);
        }
        curves.push_back(prop);
        curves.push_back(prev);
      }
      const std::string path = out_dir + (fig == 0 ? "/kim_hong_fig1a.png" : "/kim_hong_fig1b.png");
      const std::string title = fig == 0 ? "Fig. 1a: success rates at noise 0.5 and 1.0 px"
                                         : "Fig. 1b: success rates at noise 1.5 and 2.0 px";
      if (!WritePlot(path, title, curves)) {
        std::fprintf(stderr, "cannot write %s\n", path.c_str());
        return 1;
      }
      std::printf("wrote %s\n", path.c_str());
    }

  }

  if (!refine) return 0;
  // The refinement's targets: bias < 1.5% and RMSE <= 1.15 CRB at 2 and 5 deg, <= 1.3 CRB at 1 deg;
  // CRB about 12% / 6.5% / 3.4% of f0 at 1 / 2 / 5 deg; f0 poorly determined at <= 0.3 deg.
  // Seed set 0 is the acceptance test's; set k starts k million seeds later (disjoint trials).
  KimHongProtocol protocol;
  protocol.noise_sigma_px = 1.0;
  const auto objective = two_sided ? ptzcal::calib::PanTiltObjective::kTwoSided
                                   : ptzcal::calib::PanTiltObjective::kOneSided;
  std::printf("\nKim-Hong refinement (%s), sigma 1.0, %d trials x %d seed sets\n",
              two_sided ? "two-sided ML, Hartley 5.3" : "eq 18", refine_trials, seed_sets);
  std::printf("angle set | closed form: mean f0  rmse | refined: mean f0  bias%%   rmse   CRB  rmse/CRB  f1/f0   "
              "flagged(profile) flagged(linear)  min sd/f0 min prof/f0  median sd/f0 covers  E18 worse\n");
  for (double deg : angles) {
    for (int k = 0; k < seed_sets; ++k) {
      const auto s = ptzcal::calib::RunKimHongRefine(protocol, deg, refine_trials,
                                                     20261212 + 1000000ULL * k, objective);
      // min over trials of the linearised sd and of the profile interval's wider side (relative)
      double min_sd = 1e300, min_prof = 1e300;
      int wald_flagged = 0, covers = 0;
      for (size_t t = 0; t < s.trial_rel_f0_stddev.size(); ++t) {
        const double f = s.trial_f0_px[t];
        min_sd = std::min(min_sd, s.trial_rel_f0_stddev[t]);
        min_prof = std::min(min_prof, std::max(s.trial_f0_high_px[t] / f - 1.0, 1.0 - s.trial_f0_low_px[t] / f));
        if (!(s.trial_rel_f0_stddev[t] <= 0.2)) ++wald_flagged;
        if (s.trial_f0_low_px[t] <= protocol.f0_px && protocol.f0_px <= s.trial_f0_high_px[t]) ++covers;
      }
      std::printf("%5.1f %3d | %12.1f %6.1f | %12.1f %6.2f %6.1f %6.1f %8.3f %8.5f %8d/%-4d %6d %9.3f %9.3f %10.3f %6d %6d\n",
                  deg, k, s.closed_form_mean_f0_px, s.closed_form_rmse_f0_px, s.refined_mean_f0_px,
                  100.0 * (s.refined_mean_f0_px - protocol.f0_px) / protocol.f0_px,
                  s.refined_rmse_f0_px, s.crb_f0_px, s.refined_rmse_f0_px / s.crb_f0_px,
                  s.refined_mean_ratio, s.poorly_determined, s.ok, wald_flagged, min_sd, min_prof,
                  s.median_rel_f0_stddev, covers, s.matching_error_worse);
    }
  }
  std::printf("paper/issue: CRB ~120 (1 deg), ~65 (2 deg), ~34 (5 deg); rmse/CRB <= 1.3, 1.15, 1.15\n");
  return 0;
}
