#include "calib/pantilt/kim_hong_simulation.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

#include "calib/core/rotation.h"
#include "calib/geometry/homography.h"
#include "calib/pantilt/pan_tilt_closed_form.h"
#include "calib/pantilt/varying_focal_linear.h"

namespace ptzcal::calib {
namespace {

Eigen::Vector2d Transfer(const Eigen::Matrix3d& h, const Eigen::Vector2d& x) {
  const Eigen::Vector3d p = h * x.homogeneous();
  return p.head<2>() / p.z();
}

}  // namespace

KimHongTrial MakeKimHongTrial(const KimHongProtocol& protocol, double angle_rad, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, protocol.noise_sigma_px);
  const double w = protocol.image_size.width;
  const double hgt = protocol.image_size.height;
  const Eigen::Vector2d c = protocol.image_size.Centre();
  std::vector<Eigen::Vector2d> grid;
  for (double y = 0.5 * protocol.grid_step_px; y < hgt; y += protocol.grid_step_px)
    for (double x = 0.5 * protocol.grid_step_px; x < w; x += protocol.grid_step_px)
      grid.emplace_back(x, y);
  // "The transferred points in image S1 and their corresponding points in image S0 are used as
  // matching pairs. Among them, 100 pairs are randomly selected": only grid points whose
  // transfer lands inside image 1 are matches; the first num_points of a seeded shuffle of them
  // are drawn (without replacement).
  const Eigen::Matrix3d h = KimHongHomography(protocol.f0_px, protocol.f1_px, angle_rad, angle_rad);
  std::vector<Eigen::Vector4d> matches;
  for (const Eigen::Vector2d& g : grid) {
    const Eigen::Vector2d u1 = Transfer(h, g - c) + c;
    if (u1.x() >= 0.0 && u1.x() < w && u1.y() >= 0.0 && u1.y() < hgt)
      matches.emplace_back(g.x(), g.y(), u1.x(), u1.y());
  }
  std::shuffle(matches.begin(), matches.end(), rng);
  KimHongTrial t;
  const int n = std::min<int>(protocol.num_points, static_cast<int>(matches.size()));
  t.truth.assign(matches.begin(), matches.begin() + n);
  for (const Eigen::Vector4d& p : t.truth) {
    Eigen::Vector4d q = p;
    for (int k = 0; k < 4; ++k) q(k) += noise(rng);
    t.noisy.push_back(q);
  }
  return t;
}

KimHongClosedFormStats RunKimHongClosedForm(const KimHongProtocol& protocol, double angle_deg,
                                            int trials, uint64_t seed) {
  KimHongClosedFormStats s;
  s.angle_deg = angle_deg;
  s.trials = trials;
  int focal_count = 0;
  const VaryingFocalOptions prev_options{
      .conditioning_scale_px = 0.5 * (protocol.image_size.width + protocol.image_size.height)};
  for (int t = 0; t < trials; ++t) {
    const KimHongTrial trial = MakeKimHongTrial(protocol, DegToRad(angle_deg), seed + t);
    const auto prop = PanTiltFromPoints(trial.noisy, protocol.image_size);
    if (!prop) continue;  // counted as a failure of both (the DLT failed)
    const PanTiltCalibration& c = prop->calibration;
    ++s.proposed_ok;
    s.proposed_mean_ratio += c.focal_ratio;
    s.proposed_mean_beta_deg += RadToDeg(c.beta_rad);
    if (c.focal_observable) {
      ++focal_count;
      s.proposed_mean_f0_px += c.f0_px;
    } else {
      ++s.proposed_ratio_only;
    }
    const auto prev = VaryingFocalFromHomography(prop->k_from_0_centred, prev_options);
    if (prev) {
      ++s.previous_ok;
      s.previous_mean_f0_px += prev->f0_px;
      s.previous_mean_ratio += prev->focal_ratio;
      s.previous_mean_beta_deg += RadToDeg(prev->beta_rad);
    }
  }
  if (s.proposed_ok > 0) {
    s.proposed_mean_ratio /= s.proposed_ok;
    s.proposed_mean_beta_deg /= s.proposed_ok;
  }
  if (focal_count > 0) s.proposed_mean_f0_px /= focal_count;
  if (s.previous_ok > 0) {
    s.previous_mean_f0_px /= s.previous_ok;
    s.previous_mean_ratio /= s.previous_ok;
    s.previous_mean_beta_deg /= s.previous_ok;
  }
  return s;
}

Eigen::Matrix4d KimHongCramerRao(std::span<const Eigen::Vector2d> reference_points_centred,
                                 double f0_px, double f1_px, double alpha_rad, double beta_rad,
                                 double sigma_px) {
  // theta = (f0, f1, alpha, beta). Per point, the measurements are u0 = x (Jacobian I wrt x, 0
  // wrt theta) and u1 = pi(H(theta) x). The Fisher information of theta with x marginalised is
  // sum_i (A_i - B_i C_i^-1 B_i^T) / sigma^2, A = Jt^T Jt, B = Jt^T D, C = I + D^T D.
  const Eigen::Vector4d theta(f0_px, f1_px, alpha_rad, beta_rad);
  auto project = [](const Eigen::Vector4d& th, const Eigen::Vector2d& x) {
    return Transfer(KimHongHomography(th(0), th(1), th(2), th(3)), x);
  };
  Eigen::Matrix4d info = Eigen::Matrix4d::Zero();
  for (const Eigen::Vector2d& x : reference_points_centred) {
    Eigen::Matrix<double, 2, 4> jt;
    for (int k = 0; k < 4; ++k) {
      const double step = (k < 2 ? 1e-4 * theta(k) : 1e-7);
      Eigen::Vector4d tp = theta, tm = theta;
      tp(k) += step;
      tm(k) -= step;
      jt.col(k) = (project(tp, x) - project(tm, x)) / (2.0 * step);
    }
    Eigen::Matrix2d d;
    for (int k = 0; k < 2; ++k) {
      Eigen::Vector2d xp = x, xm = x;
      xp(k) += 1e-3;
      xm(k) -= 1e-3;
      d.col(k) = (project(theta, xp) - project(theta, xm)) / 2e-3;
    }
    const Eigen::Matrix4d a = jt.transpose() * jt;
    const Eigen::Matrix<double, 4, 2> b = jt.transpose() * d;
    const Eigen::Matrix2d cm = Eigen::Matrix2d::Identity() + d.transpose() * d;
    info += a - b * cm.inverse() * b.transpose();
  }
  info /= sigma_px * sigma_px;
  return info.inverse();
}

KimHongRefineStats RunKimHongRefine(const KimHongProtocol& protocol, double angle_deg, int trials,
                                    uint64_t seed, PanTiltObjective objective) {
  KimHongRefineStats s;
  s.angle_deg = angle_deg;
  s.trials = trials;
  const Eigen::Vector2d c = protocol.image_size.Centre();
  double crb_var = 0.0;
  double sum_sd_sq = 0.0;
  double sum_sq_cf = 0.0;
  double sum_sq = 0.0;
  std::vector<double> iterations;
  std::vector<double> rel_sd;
  PanTiltRefineOptions options;
  options.image_size = protocol.image_size;
  options.objective = objective;
  // Not the true f0, so that a ratio-only start does not begin at the answer.
  options.nominal_f0_px = 0.7 * protocol.f0_px;
  for (int t = 0; t < trials; ++t) {
    const double angle = DegToRad(angle_deg);
    const KimHongTrial trial = MakeKimHongTrial(protocol, angle, seed + t);
    std::vector<Eigen::Vector2d> ref;
    for (const auto& p : trial.truth) ref.emplace_back(p(0) - c.x(), p(1) - c.y());
    if (angle_deg > 0.0) {
      crb_var += KimHongCramerRao(ref, protocol.f0_px, protocol.f1_px, angle, angle,
                                  protocol.noise_sigma_px)(0, 0);
    }
    const auto cf = PanTiltFromPoints(trial.noisy, protocol.image_size);
    if (cf && cf->calibration.focal_observable) {
      ++s.closed_form_focal;
      s.closed_form_mean_f0_px += cf->calibration.f0_px;
      sum_sq_cf += std::pow(cf->calibration.f0_px - protocol.f0_px, 2);
    }
    const PanTiltFrameMatches frame{trial.noisy, {}};
    const auto r = CalibratePanTilt(std::span(&frame, 1), options);
    if (!r) continue;
    ++s.ok;
    s.refined_mean_f0_px += r->f0_px;
    sum_sq += std::pow(r->f0_px - protocol.f0_px, 2);
    s.refined_mean_ratio += r->frames[0].focal_ratio;
    sum_sd_sq += r->f0_stddev_px * r->f0_stddev_px;
    if (r->f0_poorly_determined) ++s.poorly_determined;
    rel_sd.push_back(r->f0_stddev_px / r->f0_px);
    s.trial_f0_px.push_back(r->f0_px);
    s.trial_rel_f0_stddev.push_back(r->f0_stddev_px / r->f0_px);
    s.trial_f0_low_px.push_back(r->f0_interval_low_px);
    s.trial_f0_high_px.push_back(r->f0_interval_high_px);
    const double excess = r->frames[0].point_error_final - r->frames[0].point_error_initial;
    if (excess > 0.0) ++s.matching_error_worse;
    s.max_matching_error_excess = (t == 0) ? excess : std::max(s.max_matching_error_excess, excess);
    iterations.push_back(r->iterations);
  }
  if (s.closed_form_focal > 0) {
    s.closed_form_mean_f0_px /= s.closed_form_focal;
    s.closed_form_rmse_f0_px = std::sqrt(sum_sq_cf / s.closed_form_focal);
  }
  if (s.ok > 0) {
    s.refined_mean_f0_px /= s.ok;
    s.refined_rmse_f0_px = std::sqrt(sum_sq / s.ok);
    s.refined_mean_ratio /= s.ok;
    s.mean_reported_f0_stddev_px = std::sqrt(sum_sd_sq / s.ok);
    std::nth_element(iterations.begin(), iterations.begin() + iterations.size() / 2, iterations.end());
    s.median_iterations = iterations[iterations.size() / 2];
    std::nth_element(rel_sd.begin(), rel_sd.begin() + rel_sd.size() / 2, rel_sd.end());
    s.median_rel_f0_stddev = rel_sd[rel_sd.size() / 2];
  }
  s.crb_f0_px = angle_deg > 0.0 ? std::sqrt(crb_var / trials)
                                : std::numeric_limits<double>::infinity();
  return s;
}

}  // namespace ptzcal::calib
