// Derivatives of every bundle residual, for every distortion model: Ceres' automatic derivatives
// against central finite differences, written out here so that the tolerance and the step are
// visible (ceres::GradientChecker's report on the quaternion block disagreed, independently of the
// step, with a plain central difference that agrees with autodiff; not investigated further).
#include <ceres/ceres.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <sstream>
#include <random>
#include <vector>

#include "calib/bundle/bundle_costs.h"

namespace ptzcal::calib {
namespace {

using bundle_internal::IntrinsicsLayout;

struct ModelCase {
  DistortionModel model;
  std::array<double, kMaxDistortionCoeffs> coeffs;
  double r2;
};

const std::vector<ModelCase> kModels = {
    {DistortionModel::kNone, {0.0, 0.0, 0.0}, 0.0},
    {DistortionModel::kPoly, {-0.21, 0.07, 0.0}, 0.0},
    {DistortionModel::kAnalytic, {-0.09, -0.03, 0.0}, 0.0},
    // r2 = 0.6: the rays below land on both segments (r1 = 0.3).
    {DistortionModel::kPiecewise, {0.98, -0.07, 0.95}, 0.6},
};

// Central differences (Ridders-free, step 1e-6 of the parameter's scale) against the cost
// function's own Jacobians, every block and component. A component passes when
// |analytic - numeric| <= 1e-6 * (1 + largest |entry| of that residual row).
bool Check(const ceres::CostFunction& cost, const std::vector<const double*>& params, std::string* log) {
  const int nres = cost.num_residuals();
  const auto& sizes = cost.parameter_block_sizes();
  std::vector<std::vector<double>> values;
  for (size_t b = 0; b < sizes.size(); ++b) values.emplace_back(params[b], params[b] + sizes[b]);
  std::vector<std::vector<double>> jac(sizes.size());
  std::vector<double*> jac_ptrs;
  for (size_t b = 0; b < sizes.size(); ++b) {
    jac[b].assign(nres * sizes[b], 0.0);
    jac_ptrs.push_back(jac[b].data());
  }
  std::vector<double> res(nres);
  std::vector<const double*> ptrs;
  for (auto& v : values) ptrs.push_back(v.data());
  if (!cost.Evaluate(ptrs.data(), res.data(), jac_ptrs.data())) {
    *log = "evaluation failed";
    return false;
  }
  std::vector<double> row_scale(nres, 0.0);
  for (size_t b = 0; b < sizes.size(); ++b)
    for (int r = 0; r < nres; ++r)
      for (int j = 0; j < sizes[b]; ++j) row_scale[r] = std::max(row_scale[r], std::abs(jac[b][r * sizes[b] + j]));
  bool ok = true;
  std::ostringstream os;
  for (size_t b = 0; b < sizes.size(); ++b) {
    for (int j = 0; j < sizes[b]; ++j) {
      const double x0 = values[b][j];
      const double h = 1e-6 * std::max(std::abs(x0), 1e-2);
      std::vector<double> plus(nres), minus(nres);
      values[b][j] = x0 + h;
      const bool okp = cost.Evaluate(ptrs.data(), plus.data(), nullptr);
      values[b][j] = x0 - h;
      const bool okm = cost.Evaluate(ptrs.data(), minus.data(), nullptr);
      values[b][j] = x0;
      if (!okp || !okm) {
        os << "evaluation failed near block " << b << " component " << j << "\n";
        ok = false;
        continue;
      }
      for (int r = 0; r < nres; ++r) {
        const double numeric = (plus[r] - minus[r]) / (2.0 * h);
        const double analytic = jac[b][r * sizes[b] + j];
        if (std::abs(numeric - analytic) > 1e-6 * (1.0 + row_scale[r])) {
          os << "block " << b << " component " << j << " residual " << r << ": analytic " << analytic
             << " numeric " << numeric << "\n";
          ok = false;
        }
      }
    }
  }
  *log = os.str();
  return ok;
}

// Rays at several radii (inside the first piecewise segment, the second, near the centre).
std::vector<std::array<double, 3>> TestRays() {
  return {{0.05, -0.03, 1.0}, {0.18, 0.12, 1.0}, {-0.31, 0.22, 1.0}, {0.41, -0.25, 1.0}, {1e-3, 2e-3, 1.0}};
}

TEST(BundleGradientCheck, ReprojectionGeneralEveryModel) {
  std::array<double, 5> group_k{810.0, 795.0, 1.5, 322.0, 241.0};
  std::array<double, 5> shared_k{790.0, 805.0, 0.0, 318.0, 236.0};
  // Quaternion of a 12 deg rotation about a skew axis (Eigen order x, y, z, w).
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.21, Eigen::Vector3d(0.3, 0.9, 0.2).normalized()));
  std::array<double, 4> quat{q.x(), q.y(), q.z(), q.w()};
  for (bool square : {false, true}) {
    for (const auto& shared : {std::array<bool, 5>{false, false, false, false, false},
                               std::array<bool, 5>{false, false, true, true, true}}) {
      IntrinsicsLayout layout{shared, square};
      for (const ModelCase& m : kModels) {
        std::array<double, kMaxDistortionCoeffs> dist = m.coeffs;
        for (auto ray : TestRays()) {
          const Eigen::Vector3d r = q.toRotationMatrix() * Eigen::Vector3d(ray[0], ray[1], ray[2]).normalized();
          std::array<double, 3> ray_ref{r.x(), r.y(), r.z()};
          std::unique_ptr<ceres::CostFunction> cost(bundle_internal::ReprojectionCostGeneral::Create(
              layout, m.model, m.r2, Eigen::Vector2d(300.0, 200.0)));
          std::string log;
          EXPECT_TRUE(Check(*cost, {group_k.data(), shared_k.data(), dist.data(), quat.data(), ray_ref.data()}, &log))
              << ToString(m.model) << " square " << square << "\n" << log;
          if (shared[2]) continue;  // the unshared form is for layouts that share nothing
          std::unique_ptr<ceres::CostFunction> unshared(bundle_internal::CreateGeneralUnshared(
              layout, m.model, m.r2, Eigen::Vector2d(300.0, 200.0)));
          EXPECT_TRUE(Check(*unshared, {group_k.data(), dist.data(), quat.data(), ray_ref.data()}, &log))
              << "unshared " << ToString(m.model) << " square " << square << "\n" << log;
        }
      }
    }
  }
}

TEST(BundleGradientCheck, ReprojectionPanTiltEveryModel) {
  std::array<double, 5> group_k{810.0, 795.0, 1.5, 322.0, 241.0};
  std::array<double, 5> shared_k{0.0, 0.0, 0.0, 0.0, 0.0};
  std::array<double, 2> angles{DegToRad(33.0), DegToRad(-27.0)};
  const Eigen::Matrix3d rot = OrientationFromPanTiltRoll(angles[0], angles[1], 0.0);
  const IntrinsicsLayout layout;
  for (const ModelCase& m : kModels) {
    std::array<double, kMaxDistortionCoeffs> dist = m.coeffs;
    for (auto ray : TestRays()) {
      const Eigen::Vector3d r = rot * Eigen::Vector3d(ray[0], ray[1], ray[2]).normalized();
      std::array<double, 3> ray_ref{r.x(), r.y(), r.z()};
      std::unique_ptr<ceres::CostFunction> cost(
          bundle_internal::ReprojectionCostPanTilt::Create(layout, m.model, m.r2, Eigen::Vector2d(300.0, 200.0)));
      std::string log;
      EXPECT_TRUE(Check(*cost, {group_k.data(), shared_k.data(), dist.data(), angles.data(), ray_ref.data()}, &log))
          << ToString(m.model) << "\n" << log;
      std::unique_ptr<ceres::CostFunction> unshared(
          bundle_internal::CreatePanTiltUnshared(layout, m.model, m.r2, Eigen::Vector2d(300.0, 200.0)));
      EXPECT_TRUE(Check(*unshared, {group_k.data(), dist.data(), angles.data(), ray_ref.data()}, &log))
          << "unshared " << ToString(m.model) << "\n" << log;
      // Both forms give the same residual.
      double a[2], b[2];
      const double* with[] = {group_k.data(), shared_k.data(), dist.data(), angles.data(), ray_ref.data()};
      const double* without[] = {group_k.data(), dist.data(), angles.data(), ray_ref.data()};
      ASSERT_TRUE(cost->Evaluate(with, a, nullptr) && unshared->Evaluate(without, b, nullptr));
      EXPECT_EQ(a[0], b[0]);
      EXPECT_EQ(a[1], b[1]);
    }
  }
}

// The chain-rule reprojection (the unshared costs the bundle uses) against the autodiff functor
// it replaces: the same residual bit for bit without Jacobians, and the same residual and
// Jacobian to rounding with them, for every distortion model, both rotation models, square
// pixels or not, and with some Jacobian blocks not asked for (constant blocks).
TEST(BundleGradientCheck, ChainRuleReprojectionMatchesAutoDiff) {
  std::array<double, 5> k{810.0, 795.0, 1.5, 322.0, 241.0};
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.21, Eigen::Vector3d(0.3, 0.9, 0.2).normalized()));
  // Off the unit sphere on purpose: the functor normalises, and so must the chain rule.
  std::array<double, 4> quat{1.1 * q.x(), 1.1 * q.y(), 1.1 * q.z(), 1.1 * q.w()};
  std::array<double, 2> angles{DegToRad(33.0), DegToRad(-27.0)};
  int compared = 0;
  for (bool general : {true, false}) {
    const Eigen::Matrix3d rot = general ? q.toRotationMatrix() : OrientationFromPanTiltRoll(angles[0], angles[1], 0.0);
    const double* rotation = general ? quat.data() : angles.data();
    const int rot_size = general ? 4 : 2;
    for (bool square : {false, true}) {
      const IntrinsicsLayout layout{{false, false, false, false, false}, square};
      for (const ModelCase& m : kModels) {
        std::array<double, kMaxDistortionCoeffs> dist = m.coeffs;
        for (auto ray : TestRays()) {
          SCOPED_TRACE(::testing::Message() << (general ? "general " : "pan-tilt ") << ToString(m.model) << " square "
                                            << square << " ray " << ray[0] << "," << ray[1]);
          const Eigen::Vector3d r = rot * Eigen::Vector3d(ray[0], ray[1], ray[2]).normalized();
          std::array<double, 3> ray_ref{r.x(), r.y(), r.z()};
          const Eigen::Vector2d observed(300.0, 200.0);
          std::unique_ptr<ceres::CostFunction> chain(
              general ? bundle_internal::CreateGeneralUnshared(layout, m.model, m.r2, observed)
                      : bundle_internal::CreatePanTiltUnshared(layout, m.model, m.r2, observed));
          std::unique_ptr<ceres::CostFunction> autodiff(
              general ? bundle_internal::CreateUnsharedAutoDiff<bundle_internal::GeneralRotation>(layout, m.model, m.r2, observed)
                      : bundle_internal::CreateUnsharedAutoDiff<bundle_internal::PanTiltRotation>(layout, m.model, m.r2, observed));
          const double* params[] = {k.data(), dist.data(), rotation, ray_ref.data()};
          double ra[2], rb[2];
          ASSERT_TRUE(chain->Evaluate(params, ra, nullptr) && autodiff->Evaluate(params, rb, nullptr));
          EXPECT_EQ(ra[0], rb[0]);
          EXPECT_EQ(ra[1], rb[1]);
          const int sizes[] = {5, kMaxDistortionCoeffs, rot_size, 3};
          for (int skip = -1; skip < 4; ++skip) {
            std::vector<std::vector<double>> ja(4), jb(4);
            double* pa[4];
            double* pb[4];
            for (int b = 0; b < 4; ++b) {
              ja[b].assign(2 * sizes[b], -7.0);
              jb[b].assign(2 * sizes[b], -7.0);
              pa[b] = b == skip ? nullptr : ja[b].data();
              pb[b] = b == skip ? nullptr : jb[b].data();
            }
            ASSERT_TRUE(chain->Evaluate(params, ra, pa) && autodiff->Evaluate(params, rb, pb));
            EXPECT_NEAR(ra[0], rb[0], 1e-12 * std::abs(rb[0]) + 1e-12);
            EXPECT_NEAR(ra[1], rb[1], 1e-12 * std::abs(rb[1]) + 1e-12);
            for (int b = 0; b < 4; ++b) {
              if (b == skip) continue;
              double scale = 0.0;
              for (double v : jb[b]) scale = std::max(scale, std::abs(v));
              for (int e = 0; e < 2 * sizes[b]; ++e)
                EXPECT_NEAR(ja[b][e], jb[b][e], 1e-12 * (1.0 + scale)) << "block " << b << " entry " << e;
              ++compared;
            }
          }
        }
      }
    }
  }
  EXPECT_EQ(compared, 2 * 2 * static_cast<int>(kModels.size()) * static_cast<int>(TestRays().size()) * 16);
}

TEST(BundleGradientCheck, AnglePriors) {
  bundle_internal::PriorSpec spec;
  spec.has_pan = true;
  spec.has_tilt = true;
  spec.pan_rad = DegToRad(24.0);
  spec.tilt_rad = DegToRad(-11.0);
  spec.sigma_rad = DegToRad(0.2);
  std::array<double, 4> enc{1.07, DegToRad(0.8), 0.96, DegToRad(-0.4)};
  std::array<double, 2> angles{DegToRad(26.0), DegToRad(-10.5)};
  std::string log;
  std::unique_ptr<ceres::CostFunction> pt(bundle_internal::AnglePriorCostPanTilt::Create(spec));
  EXPECT_TRUE(Check(*pt, {angles.data(), enc.data()}, &log)) << log;

  // General model: a rotation with some roll, so pan and tilt are read from a full matrix.
  const Eigen::Quaterniond q(OrientationFromPanTiltRoll(DegToRad(26.0), DegToRad(-10.5), DegToRad(3.0)));
  std::array<double, 4> quat{q.x(), q.y(), q.z(), q.w()};
  std::unique_ptr<ceres::CostFunction> gen(bundle_internal::AnglePriorCostGeneral::Create(spec));
  EXPECT_TRUE(Check(*gen, {quat.data(), enc.data()}, &log)) << log;
}

// The residual itself against an independent formula (the gradient check alone would accept a
// consistently wrong function).
TEST(BundleGradientCheck, PriorResidualValue) {
  bundle_internal::PriorSpec spec{true, true, DegToRad(20.0), DegToRad(5.0), DegToRad(0.5)};
  const std::array<double, 4> enc{1.1, DegToRad(1.0), 1.0, 0.0};
  const Eigen::Quaterniond q(OrientationFromPanTiltRoll(DegToRad(24.0), DegToRad(4.0), 0.0));
  const std::array<double, 4> quat{q.x(), q.y(), q.z(), q.w()};
  double r[2];
  const bundle_internal::AnglePriorCostGeneral cost{spec};
  cost(quat.data(), enc.data(), r);
  // pan: 24 - (1.1 * 20 + 1) = 1 deg -> 2 sigma; tilt: 4 - 5 = -1 deg -> -2 sigma.
  EXPECT_NEAR(r[0], 2.0, 1e-12);
  EXPECT_NEAR(r[1], -2.0, 1e-12);
}

}  // namespace
}  // namespace ptzcal::calib
