// The simulation protocol of H. Kim, K.S. Hong, "Practical self-calibration of pan-tilt cameras",
// Section 4.1 (Fig. 1): a 500 x 500 reference image, points on a sampled grid, 100 of them drawn
// at random and transferred by the eq 11 homography with f0 = 1000, f1 = 1100 and
// alpha_1 = beta_1 = angle, Gaussian noise of sigma px on both images, 100 trials per angle.
// Shared by the acceptance tests and the bench harness so both run exactly the same experiment.
// Also the Cramer-Rao bound of that problem (noise on both images, the true reference points as
// nuisance parameters), for judging the refinement (pan_tilt_refine.h).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <vector>

#include "calib/core/camera_model.h"
#include "calib/pantilt/pan_tilt_refine.h"

namespace ptzcal::calib {

struct KimHongProtocol {
  ImageSize image_size{500, 500};
  // The grid: pixel centres step/2, 3 step/2, ... inside the reference image.
  double grid_step_px = 10.0;
  int num_points = 100;
  double f0_px = 1000.0;
  double f1_px = 1100.0;
  double noise_sigma_px = 1.0;
};

struct KimHongTrial {
  std::vector<Eigen::Vector4d> noisy;  // pixel pairs (u0, v0, u1, v1) with noise on both sides
  std::vector<Eigen::Vector4d> truth;  // the same pairs without noise
};

// One trial at alpha_1 = beta_1 = angle_rad; deterministic in seed.
KimHongTrial MakeKimHongTrial(const KimHongProtocol& protocol, double angle_rad, uint64_t seed);

// Closed-form results of one angle over `trials` trials (seeds seed, seed + 1, ...).
struct KimHongClosedFormStats {
  double angle_deg = 0.0;
  int trials = 0;
  // Proposed method (PanTiltFromPoints): status ok, and of those, ratio only (focal unobservable).
  int proposed_ok = 0;
  int proposed_ratio_only = 0;
  double proposed_mean_f0_px = 0.0;  // over the ok trials with an observable focal (0 if none)
  double proposed_mean_ratio = 0.0;  // over all ok trials
  double proposed_mean_beta_deg = 0.0;
  // Previous method (VaryingFocalFromHomography, conditioned by (w + h) / 2).
  int previous_ok = 0;
  double previous_mean_f0_px = 0.0;  // over its ok trials (0 if none)
  double previous_mean_ratio = 0.0;
  double previous_mean_beta_deg = 0.0;
};

KimHongClosedFormStats RunKimHongClosedForm(const KimHongProtocol& protocol, double angle_deg,
                                            int trials, uint64_t seed);

// Cramer-Rao bound (covariance) of (f0, f1, alpha, beta) for the maximum-likelihood problem with
// i.i.d. noise sigma on every coordinate of both images, evaluated at the true parameters and
// the true reference points (centred px), which are nuisance parameters marginalised out.
Eigen::Matrix4d KimHongCramerRao(std::span<const Eigen::Vector2d> reference_points_centred,
                                 double f0_px, double f1_px, double alpha_rad, double beta_rad,
                                 double sigma_px);

// Refinement results of one angle (CalibratePanTilt: closed form, then refinement).
struct KimHongRefineStats {
  double angle_deg = 0.0;
  int trials = 0;
  int ok = 0;                       // refinement returned a result
  int closed_form_focal = 0;        // closed form had an observable focal
  double closed_form_mean_f0_px = 0.0;  // over those
  double closed_form_rmse_f0_px = 0.0;
  double refined_mean_f0_px = 0.0;
  double refined_rmse_f0_px = 0.0;
  double refined_mean_ratio = 0.0;
  double crb_f0_px = 0.0;           // sqrt of the trial-averaged CRB variance of f0
  double mean_reported_f0_stddev_px = 0.0;  // RMS of the reported standard deviations
  int poorly_determined = 0;        // trials reporting f0 as poorly determined
  double median_rel_f0_stddev = 0.0;  // median over trials of reported stddev / f0
  int matching_error_worse = 0;     // trials whose refined eq 18 error exceeds the closed form's
  double max_matching_error_excess = 0.0;  // max over trials of refined - closed form (px^2)
  double median_iterations = 0.0;
  // Per ok trial, in trial order: the refined f0 and its reported relative standard deviation.
  std::vector<double> trial_f0_px;
  std::vector<double> trial_rel_f0_stddev;
  std::vector<double> trial_f0_low_px;   // the profile interval
  std::vector<double> trial_f0_high_px;
};

KimHongRefineStats RunKimHongRefine(const KimHongProtocol& protocol, double angle_deg, int trials,
                                    uint64_t seed, PanTiltObjective objective);

}  // namespace ptzcal::calib
