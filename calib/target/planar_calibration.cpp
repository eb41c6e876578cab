#include "calib/target/planar_calibration.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <memory>
#include <string>

#include "calib/core/distortion_inverse.h"
#include "calib/geometry/homography.h"
#include "calib/target/planar_residual.h"

namespace ptzcal::calib {
namespace {

// Hartley-Zisserman conditioning of the image points: centroid to 0, mean distance sqrt(2).
Eigen::Matrix3d ImageConditioning(const std::vector<std::vector<Eigen::Vector2d>>& images) {
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
  size_t n = 0;
  for (const auto& im : images)
    for (const auto& p : im) {
      centroid += p;
      ++n;
    }
  centroid /= static_cast<double>(n);
  double mean = 0.0;
  for (const auto& im : images)
    for (const auto& p : im) mean += (p - centroid).norm();
  mean /= static_cast<double>(n);
  const double s = mean > 0.0 ? std::sqrt(2.0) / mean : 1.0;
  Eigen::Matrix3d t;
  t << s, 0.0, -s * centroid.x(), 0.0, s, -s * centroid.y(), 0.0, 0.0, 1.0;
  return t;
}

// Zhang's v_ij (Section 3.1) of the homography columns i and j.
Eigen::Matrix<double, 6, 1> ZhangV(const Eigen::Matrix3d& h, int i, int j) {
  Eigen::Matrix<double, 6, 1> v;
  v << h(0, i) * h(0, j), h(0, i) * h(1, j) + h(1, i) * h(0, j), h(1, i) * h(1, j),
      h(2, i) * h(0, j) + h(0, i) * h(2, j), h(2, i) * h(1, j) + h(1, i) * h(2, j),
      h(2, i) * h(2, j);
  return v;
}

// Camera coordinates of every target point under the current pose.
Eigen::Vector3d CamPoint(const double* pose, const Eigen::Vector2d& model) {
  const double point[3] = {model.x(), model.y(), 0.0};
  double cam[3];
  ceres::AngleAxisRotatePoint(pose, point, cam);
  return {cam[0] + pose[3], cam[1] + pose[4], cam[2] + pose[5]};
}

// Ma Section IV: r2 is the largest undistorted normalised radius over all points and images.
double MaxUndistortedRadius(const std::vector<std::array<double, kPlanarPoseParams>>& poses,
                            const std::vector<Eigen::Vector2d>& model) {
  double r_max = 0.0;
  for (const auto& pose : poses)
    for (const auto& m : model) {
      const Eigen::Vector3d c = CamPoint(pose.data(), m);
      r_max = std::max(r_max, std::hypot(c.x() / c.z(), c.y() / c.z()));
    }
  return r_max;
}

std::string ViewPrefix(size_t i) { return "image " + std::to_string(i + 1) + ": "; }

}  // namespace

Eigen::Matrix3d TargetPose::Rotation() const {
  Eigen::Matrix3d r;
  ceres::AngleAxisToRotationMatrix(cam_from_target_angle_axis.data(),
                                   ceres::ColumnMajorAdapter3x3(r.data()));
  return r;
}

Result<Intrinsics> ZhangIntrinsicsFromHomographies(std::span<const Eigen::Matrix3d> image_from_plane,
                                                   const Eigen::Matrix3d& conditioning) {
  if (image_from_plane.size() < 3)
    return MakeError(Errc::kTooFewPoints,
                     "Zhang's closed form with skew needs at least 3 views, got " +
                         std::to_string(image_from_plane.size()));
  if (!conditioning.allFinite() || conditioning.determinant() == 0.0)
    return MakeError(Errc::kInvalidArgument, "conditioning matrix is singular or not finite");
  const int n = static_cast<int>(image_from_plane.size());
  Eigen::MatrixXd v(2 * n, 6);
  for (int i = 0; i < n; ++i) {
    if (!image_from_plane[i].allFinite())
      return MakeError(Errc::kNonFinite, ViewPrefix(i) + "homography is not finite");
    Eigen::Matrix3d h = conditioning * image_from_plane[i];
    const double norm = h.norm();
    if (!(norm > 0.0)) return MakeError(Errc::kDegenerateInput, ViewPrefix(i) + "zero homography");
    h /= norm;
    v.row(2 * i) = ZhangV(h, 0, 1).transpose();
    v.row(2 * i + 1) = (ZhangV(h, 0, 0) - ZhangV(h, 1, 1)).transpose();
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(v, Eigen::ComputeFullV);
  const Eigen::VectorXd sv = svd.singularValues();
  // A one-dimensional null space is what determines B; a second tiny singular value means the
  // views repeat the same constraint (e.g. parallel target planes).
  if (!(sv(4) > 1e-9 * sv(0)))
    return MakeError(Errc::kDegenerateMotion,
                     "the target poses do not determine K (the views give dependent constraints, "
                     "e.g. parallel target planes)");
  const Eigen::Matrix<double, 6, 1> b = svd.matrixV().col(5);
  Eigen::Matrix3d bm;
  bm << b(0), b(1), b(3), b(1), b(2), b(4), b(3), b(4), b(5);
  if (bm(0, 0) < 0.0) bm = -bm;
  const Eigen::LLT<Eigen::Matrix3d> llt(bm);
  if (llt.info() != Eigen::Success)
    return MakeError(Errc::kNotPositiveDefinite,
                     "the estimated B = K^-T K^-1 is not positive definite");
  // B = L L^T with L = K^-T (lower triangular), so K = (L^T)^-1.
  const Eigen::Matrix3d lt = llt.matrixU();
  Eigen::Matrix3d k_cond = lt.inverse();
  k_cond /= k_cond(2, 2);
  Eigen::Matrix3d k = conditioning.inverse() * k_cond;
  k /= k(2, 2);
  const Intrinsics out = Intrinsics::FromK(k);
  if (!out.IsFinite() || !(out.fx > 0.0) || !(out.fy > 0.0))
    return MakeError(Errc::kNotPositiveDefinite, "the closed form gave no valid focal lengths");
  return out;
}

Result<TargetPose> PoseFromHomography(const Intrinsics& intrinsics,
                                      const Eigen::Matrix3d& image_from_plane) {
  if (!intrinsics.IsFinite() || !image_from_plane.allFinite())
    return MakeError(Errc::kNonFinite, "intrinsics or homography not finite");
  const Eigen::Matrix3d m = intrinsics.K().inverse() * image_from_plane;
  const double n1 = m.col(0).norm(), n2 = m.col(1).norm();
  if (!(n1 > 0.0) || !(n2 > 0.0))
    return MakeError(Errc::kDegenerateInput, "singular plane homography");
  double lambda = 2.0 / (n1 + n2);
  if (m(2, 2) * lambda < 0.0) lambda = -lambda;  // the target lies in front of the camera
  Eigen::Matrix3d r;
  r.col(0) = lambda * m.col(0);
  r.col(1) = lambda * m.col(1);
  r.col(2) = r.col(0).cross(r.col(1));
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(r, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d rot = svd.matrixU() * svd.matrixV().transpose();
  if (rot.determinant() < 0.0) {
    Eigen::Matrix3d u = svd.matrixU();
    u.col(2) = -u.col(2);
    rot = u * svd.matrixV().transpose();
  }
  TargetPose pose;
  const Eigen::AngleAxisd aa(rot);
  pose.cam_from_target_angle_axis = aa.angle() * aa.axis();
  pose.cam_from_target_translation = lambda * m.col(2);
  return pose;
}

Result<PlanarCalibrationResult> CalibratePlanarTarget(const PlanarTargetObservations& obs,
                                                      const PlanarCalibrationOptions& options) {
  // Everything is checked before a Problem is built: Ceres aborts on misuse.
  if (auto ok = ValidateDistortion(Distortion::Identity(options.model)); !ok)
    return std::unexpected(ok.error());
  if (options.max_iterations <= 0 || options.max_r2_updates < 0 || !(options.r2_tolerance > 0.0))
    return MakeError(Errc::kInvalidArgument,
                     "max_iterations > 0, max_r2_updates >= 0 and r2_tolerance > 0 are required");
  const size_t num_points = obs.model_points.size();
  if (num_points < 4)
    return MakeError(Errc::kTooFewPoints, "a plane homography needs at least 4 model points, got " +
                                              std::to_string(num_points));
  if (obs.images.size() < 3)
    return MakeError(Errc::kTooFewPoints,
                     "planar calibration with skew needs at least 3 images, got " +
                         std::to_string(obs.images.size()));
  for (size_t j = 0; j < num_points; ++j)
    if (!obs.model_points[j].allFinite())
      return MakeError(Errc::kNonFinite, "model point " + std::to_string(j + 1) + " is not finite");
  for (size_t i = 0; i < obs.images.size(); ++i) {
    if (obs.images[i].size() != num_points)
      return MakeError(Errc::kInvalidArgument,
                       ViewPrefix(i) + std::to_string(obs.images[i].size()) +
                           " points, but the model has " + std::to_string(num_points));
    for (size_t j = 0; j < num_points; ++j)
      if (!obs.images[i][j].allFinite())
        return MakeError(Errc::kNonFinite,
                         ViewPrefix(i) + "point " + std::to_string(j + 1) + " is not finite");
  }

  // Closed-form start: homographies, K, poses.
  std::vector<Eigen::Matrix3d> homographies;
  for (size_t i = 0; i < obs.images.size(); ++i) {
    std::vector<Eigen::Vector4d> pairs;
    pairs.reserve(num_points);
    for (size_t j = 0; j < num_points; ++j)
      pairs.emplace_back(obs.model_points[j].x(), obs.model_points[j].y(), obs.images[i][j].x(),
                         obs.images[i][j].y());
    auto h = HomographyFromPoints(pairs);
    if (!h) return MakeError(h.error().code, ViewPrefix(i) + h.error().message);
    homographies.push_back(*h);
  }
  auto k0 = ZhangIntrinsicsFromHomographies(homographies, ImageConditioning(obs.images));
  if (!k0) return std::unexpected(k0.error());

  std::array<double, Intrinsics::kNumParams> k = {k0->fx, k0->fy, k0->skew, k0->cx, k0->cy};
  std::vector<std::array<double, kPlanarPoseParams>> poses(obs.images.size());
  for (size_t i = 0; i < obs.images.size(); ++i) {
    auto pose = PoseFromHomography(*k0, homographies[i]);
    if (!pose) return MakeError(pose.error().code, ViewPrefix(i) + pose.error().message);
    for (int a = 0; a < 3; ++a) {
      poses[i][a] = pose->cam_from_target_angle_axis[a];
      poses[i][3 + a] = pose->cam_from_target_translation[a];
    }
    for (size_t j = 0; j < num_points; ++j)
      if (!(CamPoint(poses[i].data(), obs.model_points[j]).z() > 0.0))
        return MakeError(Errc::kDegenerateMotion,
                         ViewPrefix(i) + "the closed-form pose puts target points behind the camera");
  }

  // Distortion start. Models (6) and (7): Zhang's linear least squares for the coefficients
  // with K and the poses held (u_d - u = (u - u0) (k1 phi1(r) + k2 phi2(r))). Piecewise: Ma's
  // initial values (1, 0, 1).
  const DistortionModel model = options.model;
  const int nc = NumDistortionCoeffs(model);
  Distortion distortion = Distortion::Identity(model);
  double r2 = MaxUndistortedRadius(poses, obs.model_points);
  if (model == DistortionModel::kPoly || model == DistortionModel::kAnalytic) {
    const int rows = static_cast<int>(2 * obs.images.size() * num_points);
    Eigen::MatrixXd a(rows, 2);
    Eigen::VectorXd rhs(rows);
    int row = 0;
    for (size_t i = 0; i < obs.images.size(); ++i)
      for (size_t j = 0; j < num_points; ++j) {
        const Eigen::Vector3d c = CamPoint(poses[i].data(), obs.model_points[j]);
        const double x = c.x() / c.z(), y = c.y() / c.z();
        const double r = std::hypot(x, y);
        const double phi1 = model == DistortionModel::kPoly ? r * r : r;
        const double phi2 = model == DistortionModel::kPoly ? r * r * r * r : r * r;
        const double u = k[0] * x + k[2] * y + k[3], v = k[1] * y + k[4];
        a.row(row) << (u - k[3]) * phi1, (u - k[3]) * phi2;
        rhs(row++) = obs.images[i][j].x() - u;
        a.row(row) << (v - k[4]) * phi1, (v - k[4]) * phi2;
        rhs(row++) = obs.images[i][j].y() - v;
      }
    const Eigen::Vector2d kd = a.colPivHouseholderQr().solve(rhs);
    if (kd.allFinite()) distortion.coeffs = {kd(0), kd(1), 0.0};
  }
  if (model == DistortionModel::kPiecewise) distortion.r2 = r2;

  ceres::Problem problem;
  for (size_t i = 0; i < obs.images.size(); ++i)
    for (size_t j = 0; j < num_points; ++j) {
      ceres::CostFunction* cost = MakePlanarReprojectionCost(obs.model_points[j], obs.images[i][j], model, &r2);
      if (nc > 0) {
        problem.AddResidualBlock(cost, nullptr, k.data(), poses[i].data(), distortion.coeffs.data());
      } else {
        problem.AddResidualBlock(cost, nullptr, k.data(), poses[i].data());
      }
    }

  ceres::Solver::Options solver_options;
  solver_options.linear_solver_type = ceres::DENSE_QR;
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.function_tolerance = 1e-15;
  solver_options.parameter_tolerance = 1e-14;
  solver_options.gradient_tolerance = 1e-14;
  solver_options.logging_type = ceres::SILENT;
  solver_options.num_threads = 1;

  PlanarCalibrationResult result;
  result.closed_form_intrinsics = *k0;
  ceres::Solver::Summary summary;
  for (int round = 0;; ++round) {
    ceres::Solve(solver_options, &problem, &summary);
    result.iterations += static_cast<int>(summary.iterations.size());
    if (summary.termination_type == ceres::FAILURE || summary.termination_type == ceres::USER_FAILURE)
      return MakeError(Errc::kSolverFailure, "Ceres: " + summary.message);
    if (model != DistortionModel::kPiecewise) break;
    // r2 follows the estimate; the next solve starts where this one ended.
    const double next_r2 = MaxUndistortedRadius(poses, obs.model_points);
    const double change = std::abs(next_r2 - r2);
    r2 = next_r2;
    if (change <= options.r2_tolerance) break;
    if (round >= options.max_r2_updates)
      return MakeError(Errc::kNoConvergence,
                       "r2 of the piecewise model still moved by " + std::to_string(change) +
                           " after " + std::to_string(round + 1) + " solves");
    ++result.r2_updates;
  }
  result.termination = summary.message;

  // J of the final parameters with the final r2 (Ma eq 8), evaluated here, not taken from the
  // solver, so that it is consistent with the r2 reported.
  double cost = 0.0;
  problem.Evaluate(ceres::Problem::EvaluateOptions(), &cost, nullptr, nullptr, nullptr);
  result.J = 2.0 * cost;
  result.num_observations = static_cast<int>(obs.images.size() * num_points);
  result.num_parameters = Intrinsics::kNumParams + kPlanarPoseParams * static_cast<int>(obs.images.size()) + nc;
  result.rms_px = std::sqrt(result.J / result.num_observations);
  const int dof = 2 * result.num_observations - result.num_parameters;
  result.residual_sigma_px = dof > 0 ? std::sqrt(result.J / dof) : 0.0;
  result.intrinsics = {k[0], k[1], k[2], k[3], k[4]};
  distortion.r2 = model == DistortionModel::kPiecewise ? r2 : 0.0;
  result.distortion = distortion;
  for (const auto& p : poses) {
    TargetPose pose;
    pose.cam_from_target_angle_axis = {p[0], p[1], p[2]};
    pose.cam_from_target_translation = {p[3], p[4], p[5]};
    result.poses.push_back(pose);
  }
  if (!result.intrinsics.IsFinite())
    return MakeError(Errc::kNonFinite, "the refinement ended at non-finite intrinsics");

  if (options.compute_stddev && dof > 0) {
    // SPARSE_QR (SuiteSparse) rather than DENSE_SVD: it fails cleanly on a rank-deficient
    // Jacobian, and it keeps Eigen's dense SVD out of the statically linked Ceres, whose inlined
    // copy frees memory that an ASan-built copy of the same template allocated with Eigen's
    // handmade aligned malloc (Eigen drops EIGEN_MALLOC_ALREADY_ALIGNED under ASan).
    ceres::Covariance::Options cov_options;
    cov_options.algorithm_type = ceres::SPARSE_QR;
    cov_options.num_threads = 1;
    ceres::Covariance covariance(cov_options);
    std::vector<std::pair<const double*, const double*>> blocks = {{k.data(), k.data()}};
    if (nc > 0) blocks.emplace_back(distortion.coeffs.data(), distortion.coeffs.data());
    if (covariance.Compute(blocks, &problem)) {
      const double variance = result.J / dof;
      double ck[Intrinsics::kNumParams * Intrinsics::kNumParams];
      covariance.GetCovarianceBlock(k.data(), k.data(), ck);
      auto sd = [&](const double* c, int n, int i) { return std::sqrt(std::max(0.0, c[i * n + i] * variance)); };
      result.intrinsics_stddev = IntrinsicsStddevs{sd(ck, 5, 0), sd(ck, 5, 1), sd(ck, 5, 2),
                                                   sd(ck, 5, 3), sd(ck, 5, 4)};
      if (nc > 0) {
        double cd[kMaxDistortionCoeffs * kMaxDistortionCoeffs];
        covariance.GetCovarianceBlock(distortion.coeffs.data(), distortion.coeffs.data(), cd);
        std::array<double, kMaxDistortionCoeffs> d{0.0, 0.0, 0.0};
        for (int i = 0; i < nc; ++i) d[i] = sd(cd, nc, i);
        result.distortion_stddev = d;
      }
    }
  }
  return result;
}

}  // namespace ptzcal::calib
