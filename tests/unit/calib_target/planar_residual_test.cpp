#include "calib/target/planar_residual.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

namespace ptzcal::calib {
namespace {

struct ResidualCase {
  DistortionModel model;
  std::array<double, 3> coeffs;
  Eigen::Vector2d model_point;  // chosen so that the piecewise case lands in either segment
};

class TargetResidualGradient : public ::testing::TestWithParam<ResidualCase> {};

// The autodiff Jacobian of the reprojection residual, for every distortion model, against central
// finite differences at a Zhang-like configuration. (Through CostFunction::Evaluate with raw
// arrays rather than ceres::GradientChecker, whose Eigen results are allocated inside the static
// libceres.a and freed here: under ASan, Eigen's aligned allocator differs between the two.)
TEST_P(TargetResidualGradient, MatchesFiniteDifferences) {
  const ResidualCase& c = GetParam();
  double r2 = 0.426;
  std::unique_ptr<ceres::CostFunction> cost(
      MakePlanarReprojectionCost(c.model_point, Eigen::Vector2d(300.0, 200.0), c.model, &r2));
  std::vector<std::vector<double>> blocks = {{832.5, 832.53, 0.2, 303.96, 206.59},
                                             {-0.10, 0.12, 0.02, -3.84, 3.65, 12.79}};
  const int nc = NumDistortionCoeffs(c.model);
  if (nc > 0) blocks.emplace_back(c.coeffs.begin(), c.coeffs.begin() + nc);
  ASSERT_EQ(cost->parameter_block_sizes().size(), blocks.size());
  ASSERT_EQ(cost->num_residuals(), 2);

  auto evaluate = [&](double* residual, double** jacobians) {
    std::vector<const double*> params;
    for (const auto& b : blocks) params.push_back(b.data());
    return cost->Evaluate(params.data(), residual, jacobians);
  };
  std::vector<std::vector<double>> jac(blocks.size());
  std::vector<double*> jac_ptr;
  for (size_t b = 0; b < blocks.size(); ++b) {
    jac[b].assign(2 * blocks[b].size(), 0.0);
    jac_ptr.push_back(jac[b].data());
  }
  double residual[2];
  ASSERT_TRUE(evaluate(residual, jac_ptr.data()));
  ASSERT_TRUE(std::isfinite(residual[0]) && std::isfinite(residual[1]));

  double worst = 0.0;
  for (size_t b = 0; b < blocks.size(); ++b) {
    for (size_t p = 0; p < blocks[b].size(); ++p) {
      const double x = blocks[b][p];
      const double h = 1e-6 * std::max(1.0, std::abs(x));
      double plus[2], minus[2];
      blocks[b][p] = x + h;
      ASSERT_TRUE(evaluate(plus, nullptr));
      blocks[b][p] = x - h;
      ASSERT_TRUE(evaluate(minus, nullptr));
      blocks[b][p] = x;
      for (int r = 0; r < 2; ++r) {
        const double fd = (plus[r] - minus[r]) / (2.0 * h);
        const double ad = jac[b][r * blocks[b].size() + p];  // row-major, residual by parameter
        const double err = std::abs(fd - ad) / std::max(1.0, std::abs(ad));
        worst = std::max(worst, err);
        EXPECT_LT(err, 1e-6) << "block " << b << " parameter " << p << " residual " << r
                             << ": autodiff " << ad << ", finite differences " << fd;
      }
    }
  }
  // The Jacobian is not trivially zero: d u / d fx is the distorted x.
  EXPECT_GT(std::abs(jac[0][0]), 0.01);
}

INSTANTIATE_TEST_SUITE_P(
    Models, TargetResidualGradient,
    ::testing::Values(
        ResidualCase{DistortionModel::kNone, {0, 0, 0}, {3.0, -3.0}},
        ResidualCase{DistortionModel::kPoly, {-0.2286, 0.1905, 0}, {6.5, -6.5}},
        ResidualCase{DistortionModel::kAnalytic, {-0.0215, -0.1566, 0}, {6.5, -6.5}},
        // Near the target centre (r below r1 = 0.213) and at its corner (second segment).
        ResidualCase{DistortionModel::kPiecewise, {0.9908, -0.0936, 0.9653}, {3.5, -3.5}},
        ResidualCase{DistortionModel::kPiecewise, {0.9908, -0.0936, 0.9653}, {6.7, -6.7}}),
    [](const ::testing::TestParamInfo<ResidualCase>& info) {
      return std::string(ToString(info.param.model)) + "_" + std::to_string(info.index);
    });

}  // namespace
}  // namespace ptzcal::calib
