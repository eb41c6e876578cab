#include "calib/pantilt/pan_tilt_refine.h"

#include <ceres/ceres.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <utility>

#include "calib/pantilt/pan_tilt_closed_form.h"
#include "calib/pantilt/pan_tilt_cost_functions.h"

namespace ptzcal::calib {
namespace {

using pantilt_internal::OneSidedPointCost;
using pantilt_internal::SegmentCost;
using pantilt_internal::TwoSidedPointCost;

constexpr double kInf = std::numeric_limits<double>::infinity();

Eigen::Vector4d Centre(const Eigen::Vector4d& p, const Eigen::Vector2d& c) {
  return {p(0) - c.x(), p(1) - c.y(), p(2) - c.x(), p(3) - c.y()};
}

// Spread of a 2-D point set: the eigenvalues of its scatter matrix (ascending).
Eigen::Vector2d Spread(const std::vector<Eigen::Vector2d>& pts) {
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& p : pts) mean += p;
  mean /= static_cast<double>(pts.size());
  Eigen::Matrix2d s = Eigen::Matrix2d::Zero();
  for (const auto& p : pts) s += (p - mean) * (p - mean).transpose();
  return Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(s).eigenvalues();
}

Result<void> ValidateFrame(const PanTiltFrameMatches& m, size_t index) {
  const std::string where = "frame " + std::to_string(index) + ": ";
  const size_t n = m.points.size() + m.segments.size();
  if (n < 4)
    return MakeError(Errc::kTooFewPoints,
                     where + "needs at least 4 matches (points plus segments), got " +
                         std::to_string(n));
  std::vector<Eigen::Vector2d> ref;
  for (const auto& p : m.points) {
    if (!p.allFinite()) return MakeError(Errc::kNonFinite, where + "a point pair has NaN or infinity");
    ref.emplace_back(p(0), p(1));
  }
  for (const auto& s : m.segments) {
    if (!s.segment_0.allFinite() || !s.segment_k.allFinite())
      return MakeError(Errc::kNonFinite, where + "a segment has NaN or infinity");
    for (const Eigen::Vector4d* seg : {&s.segment_0, &s.segment_k}) {
      const double len = std::hypot((*seg)(2) - (*seg)(0), (*seg)(3) - (*seg)(1));
      if (!(len > 1e-9)) return MakeError(Errc::kDegenerateInput, where + "a segment has zero length");
    }
    ref.emplace_back(s.segment_0(0), s.segment_0(1));
    ref.emplace_back(s.segment_0(2), s.segment_0(3));
  }
  const Eigen::Vector2d ev = Spread(ref);
  if (!(ev(1) > 1e-12))
    return MakeError(Errc::kDegenerateInput, where + "all reference points are identical");
  if (!(ev(0) > 1e-12 * ev(1)))
    return MakeError(Errc::kDegenerateInput, where + "all reference points are collinear");
  return {};
}

// Eq 18 from the raw parameter blocks, so that the start and the result are evaluated by the same
// arithmetic as the solver's cost (no log/exp round trip).
double PointMatchingError(std::span<const Eigen::Vector4d> centred, const double* log_f0,
                          const double* frame, PanTiltComposition comp) {
  if (centred.empty()) return 0.0;
  double sum = 0.0;
  for (const auto& q : centred) {
    OneSidedPointCost cost(q.head<2>(), q.tail<2>(), comp);
    double r[2];
    if (!cost(log_f0, frame, r)) return kInf;
    sum += r[0] * r[0] + r[1] * r[1];
  }
  return sum / static_cast<double>(centred.size());
}

double LineMatchingError(std::span<const SegmentPair> segments, const Eigen::Vector2d& c,
                         const double* log_f0, const double* frame, PanTiltComposition comp) {
  if (segments.empty()) return 0.0;
  double sum = 0.0;
  for (const auto& s : segments) {
    SegmentCost cost(Centre(s.segment_0, c), Centre(s.segment_k, c), comp);
    double r = 0.0;
    if (!cost(log_f0, frame, &r)) return kInf;
    sum += r * r;
  }
  return sum / static_cast<double>(segments.size());
}

// Where g crosses 1 between a (g(a) < 1) and b (g(b) >= 1), by the Illinois variant of regula
// falsi: the profile's sqrt(delta chi^2) is nearly linear in u = (f0_hat / f0)^2, so a few
// evaluations suffice. A NaN from g (a failed solve) ends the search at the bracket's outer end,
// which errs towards the wider interval.
template <typename G>
double FindCrossing(G&& g, double a, double ga, double b, double gb) {
  int side = 0;
  for (int it = 0; it < 12; ++it) {
    const double c = b - (gb - 1.0) * (b - a) / (gb - ga);
    const double gc = g(c);
    if (!std::isfinite(gc)) return b;
    if (std::abs(gc - 1.0) < 0.01) return c;
    if (gc < 1.0) {
      a = c;
      ga = gc;
      if (side == -1) gb = 1.0 + 0.5 * (gb - 1.0);
      side = -1;
    } else {
      b = c;
      gb = gc;
      if (side == 1) ga = 1.0 - 0.5 * (1.0 - ga);
      side = 1;
    }
  }
  return b;
}

}  // namespace

Eigen::Matrix3d PanTiltHomography(double f0_px, const PanTiltFrameParams& frame,
                                  PanTiltComposition composition) {
  const double log_f0 = std::log(f0_px);
  const double p[3] = {std::log(frame.fk_px), frame.angle_1_rad, frame.angle_2_rad};
  return pantilt_internal::Homography(&log_f0, p, composition);
}

double PanTiltPointMatchingError(std::span<const Eigen::Vector4d> pixel_pairs,
                                 const ImageSize& image_size, double f0_px,
                                 const PanTiltFrameParams& frame, PanTiltComposition composition) {
  if (pixel_pairs.empty()) return 0.0;
  const Eigen::Vector2d c = image_size.Centre();
  const double log_f0 = std::log(f0_px);
  const double p[3] = {std::log(frame.fk_px), frame.angle_1_rad, frame.angle_2_rad};
  std::vector<Eigen::Vector4d> centred;
  for (const auto& pair : pixel_pairs) centred.push_back(Centre(pair, c));
  return PointMatchingError(centred, &log_f0, p, composition);
}

namespace {

// Gauss-Newton covariance of (log f0, frame blocks), the reference points marginalised by Ceres,
// scaled by the residual variance; standard deviations by the delta method.
void ComputeCovariance(ceres::Problem& problem, double& log_f0,
                       std::vector<std::array<double, 3>>& params, double sigma_sq,
                       const PanTiltRefineOptions& options, PanTiltRefineResult& out) {
  const double f0 = out.f0_px;
  ceres::Covariance::Options cov_options;
  cov_options.algorithm_type = ceres::SPARSE_QR;
  cov_options.num_threads = 1;
  ceres::Covariance covariance(cov_options);
  std::vector<std::pair<const double*, const double*>> blocks;
  blocks.emplace_back(&log_f0, &log_f0);
  for (auto& p : params) {
    blocks.emplace_back(p.data(), p.data());
    blocks.emplace_back(&log_f0, p.data());
  }
  const bool have_cov = std::isfinite(sigma_sq) && covariance.Compute(blocks, &problem);
  if (!have_cov) {
    // Rank-deficient (e.g. an exact pure zoom): f0 is not determined at all.
    out.f0_stddev_px = kInf;
    out.f0_poorly_determined = true;
    for (auto& fr : out.frames) {
      fr.fk_stddev_px = fr.angle_1_stddev_rad = fr.angle_2_stddev_rad = kInf;
      fr.focal_ratio_stddev = kInf;
    }
    return;
  }
  double var_log_f0 = 0.0;
  covariance.GetCovarianceBlock(&log_f0, &log_f0, &var_log_f0);
  var_log_f0 *= sigma_sq;
  // Delta method: sd(f) = f sd(log f).
  out.f0_stddev_px = f0 * std::sqrt(std::max(var_log_f0, 0.0));
  out.f0_poorly_determined = !(out.f0_stddev_px <= options.poorly_determined_rel_stddev * f0);
  for (size_t i = 0; i < params.size(); ++i) {
    double cov_ff[9];
    double cov_0f[3];
    covariance.GetCovarianceBlock(params[i].data(), params[i].data(), cov_ff);
    covariance.GetCovarianceBlock(&log_f0, params[i].data(), cov_0f);
    PanTiltRefinedFrame& fr = out.frames[i];
    fr.fk_stddev_px = fr.params.fk_px * std::sqrt(std::max(sigma_sq * cov_ff[0], 0.0));
    fr.angle_1_stddev_rad = std::sqrt(std::max(sigma_sq * cov_ff[4], 0.0));
    fr.angle_2_stddev_rad = std::sqrt(std::max(sigma_sq * cov_ff[8], 0.0));
    // log(fk / f0) = log fk - log f0.
    const double var_log_ratio = sigma_sq * (cov_ff[0] + var_log_f0 / sigma_sq - 2.0 * cov_0f[0]);
    fr.focal_ratio_stddev = fr.focal_ratio * std::sqrt(std::max(var_log_ratio, 0.0));
  }
}

// One-sigma profile-likelihood interval of f0 (delta chi^2 = 2 (cost - cost_min) / sigma^2 = 1,
// the other parameters re-minimised at each fixed f0). The likelihood is far from Gaussian in f0
// at small rotations, where f0 is seen only through the perspective terms ~ angle / f0, i.e.
// ~ 1 / f0^2 at a fixed image translation f_k angle: it is nearly quadratic in u = (f0_hat/f0)^2
// and stays finite as f0 -> infinity (the affine limit), so the upper end can be infinite.
void ProfileF0(ceres::Problem& problem, const ceres::Solver::Options& solver_options,
               double final_cost, double sigma_sq, double& log_f0,
               std::vector<std::array<double, 3>>& params, std::vector<std::array<double, 2>>& xs,
               PanTiltRefineResult& out) {
  const double opt_log_f0 = log_f0;
  const std::vector<std::array<double, 3>> opt_params = params;
  const std::vector<std::array<double, 2>> opt_xs = xs;
  ceres::Solver::Options o = solver_options;
  o.max_num_iterations = 50;
  if (o.linear_solver_type == ceres::DENSE_SCHUR) {
    auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
    for (auto& x : xs) ordering->AddElementToGroup(x.data(), 0);
    for (auto& p : params) ordering->AddElementToGroup(p.data(), 1);
    o.linear_solver_ordering = ordering;
  }
  problem.SetParameterBlockConstant(&log_f0);
  // sqrt(delta chi^2) at u = (f0_hat / f0)^2. The start keeps fk / f0 and the image translation
  // fk * angle of the optimum, the directions the data determine well.
  auto g = [&](double u) {
    const double delta = -0.5 * std::log(u);
    log_f0 = opt_log_f0 + delta;
    for (size_t i = 0; i < params.size(); ++i)
      params[i] = {opt_params[i][0] + delta, opt_params[i][1] * std::exp(-delta),
                   opt_params[i][2] * std::exp(-delta)};
    xs = opt_xs;
    ceres::Solver::Summary s;
    ceres::Solve(o, &problem, &s);
    if (!s.IsSolutionUsable() || !std::isfinite(s.final_cost))
      return std::numeric_limits<double>::quiet_NaN();
    return std::sqrt(std::max(2.0 * (s.final_cost - final_cost) / sigma_sq, 0.0));
  };
  const double f0 = out.f0_px;
  // Upper end: u in (0, 1); u = 1e-8 (f0 * 1e4) stands for the affine limit.
  constexpr double kAffine = 1e-8;
  const double g_aff = g(kAffine);
  if (!(g_aff >= 1.0)) {
    out.f0_interval_high_px = kInf;
  } else {
    out.f0_interval_high_px = f0 / std::sqrt(FindCrossing(g, 1.0, 0.0, kAffine, g_aff));
  }
  // Lower end: u > 1, bracketed by doubling u - 1 up to u = 1e4 (f0 / 100); a profile still
  // below 1 there (data that do not see f0 at all) reports 0.
  double ua = 1.0, ga = 0.0, ub = 1.5, gb = g(ub);
  while (std::isfinite(gb) && gb < 1.0 && ub < 1e4) {
    ua = ub;
    ga = gb;
    ub = 1.0 + 2.0 * (ub - 1.0);
    gb = g(ub);
  }
  out.f0_interval_low_px =
      (std::isfinite(gb) && gb >= 1.0) ? f0 / std::sqrt(FindCrossing(g, ua, ga, ub, gb)) : 0.0;
  problem.SetParameterBlockVariable(&log_f0);
  log_f0 = opt_log_f0;
  params = opt_params;
  xs = opt_xs;
}

}  // namespace

Result<PanTiltRefineResult> RefinePanTilt(std::span<const PanTiltFrameMatches> frames,
                                          double initial_f0_px,
                                          std::span<const PanTiltFrameParams> initial,
                                          const PanTiltRefineOptions& options) {
  // Everything Ceres would abort on is checked here first.
  if (frames.empty()) return MakeError(Errc::kInvalidArgument, "no frames to refine");
  if (initial.size() != frames.size())
    return MakeError(Errc::kInvalidArgument, "one initial estimate per frame is needed");
  if (options.image_size.width <= 0 || options.image_size.height <= 0)
    return MakeError(Errc::kInvalidArgument, "image size must be positive");
  if (options.max_iterations < 1)
    return MakeError(Errc::kInvalidArgument, "max_iterations must be at least 1");
  if (!std::isfinite(initial_f0_px) || !(initial_f0_px > 0.0))
    return MakeError(Errc::kInvalidArgument, "initial f0 must be positive and finite");
  for (size_t i = 0; i < frames.size(); ++i) {
    const auto& p = initial[i];
    if (!std::isfinite(p.fk_px) || !(p.fk_px > 0.0) || !std::isfinite(p.angle_1_rad) ||
        !std::isfinite(p.angle_2_rad))
      return MakeError(Errc::kInvalidArgument,
                       "frame " + std::to_string(i) + ": initial fk must be positive, angles finite");
    if (auto v = ValidateFrame(frames[i], i); !v) return std::unexpected(v.error());
  }

  const Eigen::Vector2d c = options.image_size.Centre();
  const PanTiltComposition comp = options.composition;
  const bool two_sided = options.objective == PanTiltObjective::kTwoSided;

  double log_f0 = std::log(initial_f0_px);
  std::vector<std::array<double, 3>> params(frames.size());
  std::vector<std::vector<Eigen::Vector4d>> centred(frames.size());
  size_t num_points = 0;
  for (size_t i = 0; i < frames.size(); ++i) {
    params[i] = {std::log(initial[i].fk_px), initial[i].angle_1_rad, initial[i].angle_2_rad};
    for (const auto& p : frames[i].points) centred[i].push_back(Centre(p, c));
    num_points += frames[i].points.size();
  }
  // The free reference points of the two-sided objective start at the measured ones.
  std::vector<std::array<double, 2>> xs;
  if (two_sided) xs.reserve(num_points);

  ceres::Problem::Options problem_options;
  ceres::Problem problem(problem_options);
  auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
  int num_residuals = 0;
  int num_params = 1 + 3 * static_cast<int>(frames.size());
  for (size_t i = 0; i < frames.size(); ++i) {
    double* frame = params[i].data();
    for (const auto& q : centred[i]) {
      if (two_sided) {
        xs.push_back({q(0), q(1)});
        double* x = xs.back().data();
        problem.AddResidualBlock(
            new ceres::AutoDiffCostFunction<TwoSidedPointCost, 4, 1, 3, 2>(
                new TwoSidedPointCost(q.head<2>(), q.tail<2>(), comp)),
            nullptr, &log_f0, frame, x);
        ordering->AddElementToGroup(x, 0);
        num_residuals += 4;
        num_params += 2;
      } else {
        problem.AddResidualBlock(new ceres::AutoDiffCostFunction<OneSidedPointCost, 2, 1, 3>(
                                     new OneSidedPointCost(q.head<2>(), q.tail<2>(), comp)),
                                 nullptr, &log_f0, frame);
        num_residuals += 2;
      }
    }
    for (const auto& s : frames[i].segments) {
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<SegmentCost, 1, 1, 3>(new SegmentCost(
                                   Centre(s.segment_0, c), Centre(s.segment_k, c), comp)),
                               nullptr, &log_f0, frame);
      num_residuals += 1;
    }
    ordering->AddElementToGroup(frame, 1);
  }
  ordering->AddElementToGroup(&log_f0, 1);

  PanTiltRefineResult out;
  out.frames.resize(frames.size());
  for (size_t i = 0; i < frames.size(); ++i) {
    out.frames[i].point_error_initial =
        PointMatchingError(centred[i], &log_f0, params[i].data(), comp);
    out.frames[i].line_error_initial =
        LineMatchingError(frames[i].segments, c, &log_f0, params[i].data(), comp);
  }

  ceres::Solver::Options solver_options;
  solver_options.minimizer_type = ceres::TRUST_REGION;
  solver_options.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.function_tolerance = 1e-12;
  solver_options.parameter_tolerance = 1e-12;
  solver_options.gradient_tolerance = 1e-14;
  solver_options.num_threads = 1;
  solver_options.logging_type = ceres::SILENT;
  solver_options.minimizer_progress_to_stdout = false;
  if (two_sided) {
    solver_options.linear_solver_type = ceres::DENSE_SCHUR;
    solver_options.linear_solver_ordering = ordering;
  } else {
    solver_options.linear_solver_type = ceres::DENSE_QR;
  }
  ceres::Solver::Summary summary;
  ceres::Solve(solver_options, &problem, &summary);

  out.termination = summary.message;
  out.iterations = static_cast<int>(summary.iterations.size());
  out.converged = summary.termination_type == ceres::CONVERGENCE;
  if (summary.termination_type == ceres::FAILURE ||
      summary.termination_type == ceres::USER_FAILURE || !summary.IsSolutionUsable())
    return MakeError(Errc::kSolverFailure, "Ceres: " + summary.message);
  const double f0 = std::exp(log_f0);
  if (!std::isfinite(f0) || !(f0 > 0.0) || !std::isfinite(summary.final_cost))
    return MakeError(Errc::kSolverFailure, "refinement produced a non-finite f0");
  out.f0_px = f0;
  out.rms_initial_px = std::sqrt(2.0 * summary.initial_cost / num_residuals);
  out.rms_final_px = std::sqrt(2.0 * summary.final_cost / num_residuals);
  const int dof = num_residuals - num_params;
  const double sigma_sq = dof > 0 ? 2.0 * summary.final_cost / dof : kInf;
  out.residual_sigma_px = std::sqrt(sigma_sq);

  for (size_t i = 0; i < frames.size(); ++i) {
    PanTiltRefinedFrame& fr = out.frames[i];
    const double fk = std::exp(params[i][0]);
    if (!std::isfinite(fk) || !std::isfinite(params[i][1]) || !std::isfinite(params[i][2]))
      return MakeError(Errc::kSolverFailure,
                       "refinement produced non-finite values for frame " + std::to_string(i));
    fr.params = {fk, params[i][1], params[i][2]};
    fr.focal_ratio = fk / f0;
    fr.ref_from_cam = comp == PanTiltComposition::kKimHong
                          ? KimHongToOrientation(params[i][1], params[i][2])
                          : Eigen::Matrix3d(OrientationFromPanTiltRoll(params[i][1], params[i][2], 0.0));
    fr.angles = PanTiltRollFromOrientation(fr.ref_from_cam);
    fr.point_error_final = PointMatchingError(centred[i], &log_f0, params[i].data(), comp);
    fr.line_error_final = LineMatchingError(frames[i].segments, c, &log_f0, params[i].data(), comp);
  }

  if (options.compute_covariance) ComputeCovariance(problem, log_f0, params, sigma_sq, options, out);
  if (options.profile_f0_interval && std::isfinite(sigma_sq) && sigma_sq > 0.0) {
    ProfileF0(problem, solver_options, summary.final_cost, sigma_sq, log_f0, params, xs, out);
    // The interval, not the symmetric linearised stddev, decides: at small rotations f0 ~ 1 /
    // sqrt(perspective term) and the linearisation understates the upper side.
    // A rank-deficient Jacobian (f0_stddev infinite) stays flagged whatever the profile says.
    const double r = options.poorly_determined_rel_stddev;
    out.f0_poorly_determined =
        !std::isfinite(out.f0_stddev_px) ||
        !(out.f0_interval_high_px <= (1.0 + r) * f0 && out.f0_interval_low_px >= (1.0 - r) * f0);
  }
  return out;
}

Result<PanTiltRefineResult> CalibratePanTilt(std::span<const PanTiltFrameMatches> frames,
                                             const PanTiltRefineOptions& options) {
  if (frames.empty()) return MakeError(Errc::kInvalidArgument, "no frames to calibrate");
  PanTiltPointsOptions cf_options;
  cf_options.closed_form.nominal_f0_px = options.nominal_f0_px;
  std::vector<PanTiltCalibration> cf;
  std::vector<double> f0s;
  for (size_t i = 0; i < frames.size(); ++i) {
    auto r = PanTiltFromPoints(frames[i].points, options.image_size, cf_options);
    if (!r) {
      Error e = r.error();
      e.message = "frame " + std::to_string(i) + " closed form: " + e.message;
      return std::unexpected(e);
    }
    cf.push_back(r->calibration);
    if (r->calibration.focal_observable) f0s.push_back(r->calibration.f0_px);
  }
  double f0 = cf_options.closed_form.nominal_f0_px;
  if (!f0s.empty()) {
    std::nth_element(f0s.begin(), f0s.begin() + f0s.size() / 2, f0s.end());
    f0 = f0s[f0s.size() / 2];
  }
  std::vector<PanTiltFrameParams> initial;
  for (const auto& c : cf) {
    const double fk = f0 * c.focal_ratio;
    if (options.composition == PanTiltComposition::kKimHong)
      initial.push_back({fk, c.alpha_rad, c.beta_rad});
    else
      initial.push_back({fk, DegToRad(c.angles.pan_deg), DegToRad(c.angles.tilt_deg)});
  }
  return RefinePanTilt(frames, f0, initial, options);
}

}  // namespace ptzcal::calib
