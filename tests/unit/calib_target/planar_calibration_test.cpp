#include "calib/target/planar_calibration.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <random>
#include <string>

#include "calib/geometry/homography.h"
#include "calib/target/point_file.h"

namespace ptzcal::calib {
namespace {

// ---- Helpers written for the tests, independently of the library's projection ----------------

// f(r) of each model, from the paper's formulas: (6), (7), and (12) with eq (14) for the segments.
double RadialFactorByHand(const Distortion& d, double r) {
  const auto& c = d.coeffs;
  switch (d.model) {
    case DistortionModel::kNone:
      return 1.0;
    case DistortionModel::kPoly:
      return 1.0 + c[0] * r * r + c[1] * r * r * r * r;
    case DistortionModel::kAnalytic:
      return 1.0 + c[0] * r + c[1] * r * r;
    case DistortionModel::kPiecewise: {
      const double f1 = c[0], d1 = c[1], f2 = c[2], r2 = d.r2, r1 = r2 / 2.0;
      if (r <= r1) {
        const double a1 = (-2.0 - r1 * d1 + 2.0 * f1) / r1;
        const double a2 = (1.0 + r1 * d1 - f1) / (r1 * r1);
        return 1.0 + a1 * r + a2 * r * r;
      }
      const double b2 = (f2 - f1 + r1 * d1 - r2 * d1) / ((r1 - r2) * (r1 - r2));
      const double b1 = d1 - 2.0 * b2 * r1;
      const double b0 = f1 - d1 * r1 + b2 * r1 * r1;
      return b0 + b1 * r + b2 * r * r;
    }
  }
  return 1.0;
}

Eigen::Vector3d CameraPoint(const TargetPose& pose, const Eigen::Vector2d& m) {
  const Eigen::Vector3d aa = pose.cam_from_target_angle_axis;
  const double angle = aa.norm();
  const Eigen::Matrix3d r = angle > 0.0 ? Eigen::AngleAxisd(angle, aa / angle).toRotationMatrix()
                                        : Eigen::Matrix3d::Identity();
  return r * Eigen::Vector3d(m.x(), m.y(), 0.0) + pose.cam_from_target_translation;
}

Eigen::Vector2d ProjectByHand(const Intrinsics& k, const Distortion& d, const TargetPose& pose,
                              const Eigen::Vector2d& m) {
  const Eigen::Vector3d c = CameraPoint(pose, m);
  const double x = c.x() / c.z(), y = c.y() / c.z();
  const double f = RadialFactorByHand(d, std::hypot(x, y));
  return {k.fx * x * f + k.skew * y * f + k.cx, k.fy * y * f + k.cy};
}

double JByHand(const PlanarTargetObservations& obs, const PlanarCalibrationResult& r) {
  double j = 0.0;
  for (size_t i = 0; i < obs.images.size(); ++i)
    for (size_t p = 0; p < obs.model_points.size(); ++p)
      j += (ProjectByHand(r.intrinsics, r.distortion, r.poses[i], obs.model_points[p]) -
            obs.images[i][p])
               .squaredNorm();
  return j;
}

double MaxRadiusByHand(const PlanarTargetObservations& obs, const std::vector<TargetPose>& poses) {
  double r = 0.0;
  for (const auto& pose : poses)
    for (const auto& m : obs.model_points) {
      const Eigen::Vector3d c = CameraPoint(pose, m);
      r = std::max(r, std::hypot(c.x() / c.z(), c.y() / c.z()));
    }
  return r;
}

PlanarTargetObservations LoadZhang() {
  const std::string dir = std::string(PTZCAL_TEST_DATA_DIR) + "/zhang/";
  PlanarTargetObservations obs;
  auto model = ReadPointPairsFile(dir + "Model.txt");
  EXPECT_TRUE(model.has_value()) << model.error().ToString();
  if (model) obs.model_points = *model;
  for (int i = 1; i <= 5; ++i) {
    auto im = ReadPointPairsFile(dir + "data" + std::to_string(i) + ".txt");
    EXPECT_TRUE(im.has_value()) << im.error().ToString();
    if (im) obs.images.push_back(*im);
  }
  return obs;
}

// ---- Ma, Chen & Moore Table II, "Public" rows ---------------------------------------------------

struct TableIIRow {
  DistortionModel model;
  double j;
  std::array<double, 3> coeffs;  // (k1, k2) or (f1, d1, f2)
  // The table's order: alpha, gamma, u0, beta, v0.
  double alpha, gamma, u0, beta, v0;
};

const TableIIRow kTableII[] = {
    {DistortionModel::kPoly, 144.8802, {-0.2286, 0.1905, 0.0}, 832.4860, 0.2042, 303.9605, 832.5157,
     206.5811},
    {DistortionModel::kAnalytic, 145.6592, {-0.0215, -0.1566, 0.0}, 833.6508, 0.2075, 303.9847,
     833.6866, 206.5553},
    {DistortionModel::kPiecewise, 144.8874, {0.9908, -0.0936, 0.9653}, 831.7068, 0.2047, 303.9738,
     831.7362, 206.5670},
};

class TargetTableII : public ::testing::TestWithParam<TableIIRow> {
 protected:
  static void SetUpTestSuite() { zhang_ = new PlanarTargetObservations(LoadZhang()); }
  static void TearDownTestSuite() {
    delete zhang_;
    zhang_ = nullptr;
  }
  static PlanarTargetObservations* zhang_;
};
PlanarTargetObservations* TargetTableII::zhang_ = nullptr;

TEST_P(TargetTableII, ReproducesThePublishedRow) {
  const TableIIRow& row = GetParam();
  ASSERT_EQ(zhang_->images.size(), 5u);
  ASSERT_EQ(zhang_->model_points.size(), 256u);
  PlanarCalibrationOptions options;
  options.model = row.model;
  const auto r = CalibratePlanarTarget(*zhang_, options);
  ASSERT_TRUE(r.has_value()) << r.error().ToString();

  EXPECT_EQ(r->num_observations, 5 * 256);
  EXPECT_NEAR(r->J, row.j, 1e-4 * row.j) << "J relative error " << (r->J - row.j) / row.j;
  EXPECT_NEAR(r->intrinsics.fx, row.alpha, 0.05);
  EXPECT_NEAR(r->intrinsics.skew, row.gamma, 0.05);
  EXPECT_NEAR(r->intrinsics.cx, row.u0, 0.05);
  EXPECT_NEAR(r->intrinsics.fy, row.beta, 0.05);
  EXPECT_NEAR(r->intrinsics.cy, row.v0, 0.05);
  EXPECT_EQ(r->distortion.model, row.model);
  for (int i = 0; i < NumDistortionCoeffs(row.model); ++i)
    EXPECT_NEAR(r->distortion.coeffs[i], row.coeffs[i], 1e-3) << "coefficient " << i;

  // The J reported is that of the parameters reported (with the r2 reported).
  EXPECT_NEAR(JByHand(*zhang_, *r), r->J, 1e-9 * r->J);
  if (row.model == DistortionModel::kPiecewise) {
    EXPECT_NEAR(r->distortion.r2, MaxRadiusByHand(*zhang_, r->poses), 1e-12);
  }

  // Standard deviations exist and are plausible: tenths of a pixel to a pixel or two for 1280
  // points at 0.24 px residual (Zhang reports about 0.3-0.7 px for his own estimate).
  ASSERT_TRUE(r->intrinsics_stddev.has_value());
  for (const double sd : {r->intrinsics_stddev->fx, r->intrinsics_stddev->fy,
                          r->intrinsics_stddev->cx, r->intrinsics_stddev->cy,
                          r->intrinsics_stddev->skew}) {
    EXPECT_GT(sd, 0.01);
    EXPECT_LT(sd, 5.0);
  }
  ASSERT_TRUE(r->distortion_stddev.has_value());
  for (int i = 0; i < NumDistortionCoeffs(row.model); ++i) {
    EXPECT_GT((*r->distortion_stddev)[i], 0.0);
    EXPECT_LT((*r->distortion_stddev)[i], 0.05);
  }
  EXPECT_NEAR(r->residual_sigma_px, std::sqrt(r->J / (2.0 * 1280 - r->num_parameters)), 1e-12);
}

INSTANTIATE_TEST_SUITE_P(Public, TargetTableII, ::testing::ValuesIn(kTableII),
                         [](const ::testing::TestParamInfo<TableIIRow>& info) {
                           return std::string(ToString(info.param.model));
                         });

// ---- Synthetic targets --------------------------------------------------------------------------

struct Synthetic {
  PlanarTargetObservations obs;
  Intrinsics k;
  Distortion d;
  std::vector<TargetPose> poses;
};

// A 10 x 10 grid (0.75 in spacing) seen from five directions at 16-20 in, Zhang-like.
Synthetic MakeSynthetic(DistortionModel model, double noise_px = 0.0, uint64_t seed = 1) {
  Synthetic s;
  s.k = {830.0, 828.0, 0.3, 310.0, 210.0};
  for (int row = 0; row < 10; ++row)
    for (int col = 0; col < 10; ++col) s.obs.model_points.emplace_back(0.75 * col, -0.75 * row);
  const Eigen::Vector3d centre(3.375, -3.375, 0.0);
  const struct {
    Eigen::Vector3d axis;
    double angle_deg, distance;
  } views[] = {{{1, 0, 0}, 25, 18}, {{0, 1, 0}, -25, 17}, {{1, 1, 0}, 30, 19},
               {{1, -1, 0.2}, 20, 16}, {{0.2, 1, 0}, 35, 20}};
  for (const auto& v : views) {
    const Eigen::Matrix3d r =
        Eigen::AngleAxisd(v.angle_deg * std::numbers::pi / 180.0, v.axis.normalized()).toRotationMatrix();
    TargetPose pose;
    const Eigen::AngleAxisd aa(r);
    pose.cam_from_target_angle_axis = aa.angle() * aa.axis();
    pose.cam_from_target_translation = Eigen::Vector3d(0.2, -0.1, v.distance) - r * centre;
    s.poses.push_back(pose);
  }
  switch (model) {
    case DistortionModel::kNone: s.d = Distortion::Identity(model); break;
    case DistortionModel::kPoly: s.d = {model, {-0.2286, 0.1905, 0.0}, 0.0}; break;
    case DistortionModel::kAnalytic: s.d = {model, {-0.0215, -0.1566, 0.0}, 0.0}; break;
    case DistortionModel::kPiecewise:
      s.d = {model, {0.9908, -0.0936, 0.9653}, MaxRadiusByHand(s.obs, s.poses)};
      break;
  }
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, noise_px);
  for (const auto& pose : s.poses) {
    std::vector<Eigen::Vector2d> im;
    for (const auto& m : s.obs.model_points) {
      Eigen::Vector2d px = ProjectByHand(s.k, s.d, pose, m);
      if (noise_px > 0.0) px += Eigen::Vector2d(noise(rng), noise(rng));
      im.push_back(px);
    }
    s.obs.images.push_back(im);
  }
  return s;
}

class TargetSynthetic : public ::testing::TestWithParam<DistortionModel> {};

TEST_P(TargetSynthetic, NoiseFreeRecoversEveryParameter) {
  const Synthetic s = MakeSynthetic(GetParam());
  PlanarCalibrationOptions options;
  options.model = GetParam();
  const auto r = CalibratePlanarTarget(s.obs, options);
  ASSERT_TRUE(r.has_value()) << r.error().ToString();
  EXPECT_LT(r->J, 1e-16);
  EXPECT_NEAR(r->intrinsics.fx, s.k.fx, 1e-8 * s.k.fx);
  EXPECT_NEAR(r->intrinsics.fy, s.k.fy, 1e-8 * s.k.fy);
  EXPECT_NEAR(r->intrinsics.skew, s.k.skew, 1e-8 * s.k.fx);
  EXPECT_NEAR(r->intrinsics.cx, s.k.cx, 1e-8 * s.k.fx);
  EXPECT_NEAR(r->intrinsics.cy, s.k.cy, 1e-8 * s.k.fx);
  for (int i = 0; i < NumDistortionCoeffs(GetParam()); ++i)
    EXPECT_NEAR(r->distortion.coeffs[i], s.d.coeffs[i], 1e-8) << "coefficient " << i;
  if (GetParam() == DistortionModel::kPiecewise) {
    EXPECT_NEAR(r->distortion.r2, s.d.r2, 1e-10);
  }
  for (size_t i = 0; i < s.poses.size(); ++i) {
    EXPECT_LT((r->poses[i].cam_from_target_translation - s.poses[i].cam_from_target_translation).norm(),
              1e-8);
    EXPECT_LT((r->poses[i].Rotation() - Eigen::AngleAxisd(s.poses[i].cam_from_target_angle_axis.norm(),
                                                         s.poses[i].cam_from_target_angle_axis.normalized())
                                            .toRotationMatrix())
                  .norm(),
              1e-9);
  }
}

INSTANTIATE_TEST_SUITE_P(Models, TargetSynthetic,
                         ::testing::Values(DistortionModel::kNone, DistortionModel::kPoly,
                                           DistortionModel::kAnalytic, DistortionModel::kPiecewise),
                         [](const ::testing::TestParamInfo<DistortionModel>& info) {
                           return std::string(ToString(info.param));
                         });

// Zhang's closed form alone, on exact homographies of a distortion-free camera.
TEST(TargetClosedForm, RecoversKFromExactHomographies) {
  const Synthetic s = MakeSynthetic(DistortionModel::kNone);
  std::vector<Eigen::Matrix3d> hs;
  for (const auto& im : s.obs.images) {
    std::vector<Eigen::Vector4d> pairs;
    for (size_t j = 0; j < im.size(); ++j)
      pairs.emplace_back(s.obs.model_points[j].x(), s.obs.model_points[j].y(), im[j].x(), im[j].y());
    auto h = HomographyFromPoints(pairs);
    ASSERT_TRUE(h.has_value()) << h.error().ToString();
    hs.push_back(*h);
  }
  const auto k = ZhangIntrinsicsFromHomographies(hs);
  ASSERT_TRUE(k.has_value()) << k.error().ToString();
  EXPECT_NEAR(k->fx, s.k.fx, 1e-9 * s.k.fx);
  EXPECT_NEAR(k->fy, s.k.fy, 1e-9 * s.k.fy);
  EXPECT_NEAR(k->skew, s.k.skew, 1e-9 * s.k.fx);
  EXPECT_NEAR(k->cx, s.k.cx, 1e-9 * s.k.fx);
  EXPECT_NEAR(k->cy, s.k.cy, 1e-9 * s.k.fx);
  for (size_t i = 0; i < hs.size(); ++i) {
    const auto pose = PoseFromHomography(*k, hs[i]);
    ASSERT_TRUE(pose.has_value());
    EXPECT_LT((pose->cam_from_target_translation - s.poses[i].cam_from_target_translation).norm(), 1e-7);
  }
}

// Noisy data: the reported standard deviation of fx must describe the actual spread over
// repeated trials (30 trials, sigma = 0.5 px, fixed seeds). With 30 samples the empirical standard
// deviation itself is uncertain by about 13%, so the ratio is allowed 0.65-1.5 (about 3 sigma).
TEST(TargetStatistics, ReportedStddevMatchesTheSpread) {
  constexpr int kTrials = 30;
  const double sigma = 0.5;
  std::vector<double> fx, cx;
  double reported_fx_sq = 0.0, reported_cx_sq = 0.0, sigma_sum = 0.0;
  for (int t = 0; t < kTrials; ++t) {
    const Synthetic s = MakeSynthetic(DistortionModel::kPoly, sigma, 1000 + t);
    const auto r = CalibratePlanarTarget(s.obs, {});
    ASSERT_TRUE(r.has_value()) << r.error().ToString();
    ASSERT_TRUE(r->intrinsics_stddev.has_value());
    fx.push_back(r->intrinsics.fx);
    cx.push_back(r->intrinsics.cx);
    reported_fx_sq += r->intrinsics_stddev->fx * r->intrinsics_stddev->fx;
    reported_cx_sq += r->intrinsics_stddev->cx * r->intrinsics_stddev->cx;
    sigma_sum += r->residual_sigma_px;
  }
  auto spread = [](const std::vector<double>& v, double truth) {
    double ss = 0.0;
    for (double x : v) ss += (x - truth) * (x - truth);
    return std::sqrt(ss / v.size());
  };
  const Synthetic truth = MakeSynthetic(DistortionModel::kPoly);
  const double rmse_fx = spread(fx, truth.k.fx), rmse_cx = spread(cx, truth.k.cx);
  const double rep_fx = std::sqrt(reported_fx_sq / kTrials), rep_cx = std::sqrt(reported_cx_sq / kTrials);
  std::printf("fx: RMSE %.4f px, reported %.4f px; cx: RMSE %.4f px, reported %.4f px; sigma %.4f\n",
              rmse_fx, rep_fx, rmse_cx, rep_cx, sigma_sum / kTrials);
  EXPECT_GT(rmse_fx / rep_fx, 0.65) << rmse_fx << " vs " << rep_fx;
  EXPECT_LT(rmse_fx / rep_fx, 1.5) << rmse_fx << " vs " << rep_fx;
  EXPECT_GT(rmse_cx / rep_cx, 0.65) << rmse_cx << " vs " << rep_cx;
  EXPECT_LT(rmse_cx / rep_cx, 1.5) << rmse_cx << " vs " << rep_cx;
  // The residual scale estimates the noise: sqrt(J / (2N - p)) averages to sigma within 2%.
  EXPECT_NEAR(sigma_sum / kTrials, sigma, 0.02 * sigma);
}

// ---- Degenerate input ---------------------------------------------------------------------------

std::optional<Errc> CodeOf(const Result<PlanarCalibrationResult>& r) {
  if (r.has_value()) return std::nullopt;
  return r.error().code;
}

TEST(TargetDegenerate, TooFewImagesOrPoints) {
  Synthetic s = MakeSynthetic(DistortionModel::kPoly);
  PlanarTargetObservations two = s.obs;
  two.images.resize(2);
  EXPECT_EQ(CodeOf(CalibratePlanarTarget(two)), Errc::kTooFewPoints);
  PlanarTargetObservations three_points = s.obs;
  three_points.model_points.resize(3);
  for (auto& im : three_points.images) im.resize(3);
  EXPECT_EQ(CodeOf(CalibratePlanarTarget(three_points)), Errc::kTooFewPoints);
}

TEST(TargetDegenerate, MismatchedCountsAndNonFinite) {
  Synthetic s = MakeSynthetic(DistortionModel::kPoly);
  PlanarTargetObservations short_image = s.obs;
  short_image.images[1].pop_back();
  const auto r = CalibratePlanarTarget(short_image);
  EXPECT_EQ(CodeOf(r), Errc::kInvalidArgument);
  EXPECT_NE(r.error().message.find("image 2"), std::string::npos) << r.error().message;
  PlanarTargetObservations nan_image = s.obs;
  nan_image.images[2][5].x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(CodeOf(CalibratePlanarTarget(nan_image)), Errc::kNonFinite);
  PlanarTargetObservations nan_model = s.obs;
  nan_model.model_points[0].y() = std::numeric_limits<double>::infinity();
  EXPECT_EQ(CodeOf(CalibratePlanarTarget(nan_model)), Errc::kNonFinite);
}

TEST(TargetDegenerate, CollinearTarget) {
  Synthetic s = MakeSynthetic(DistortionModel::kNone);
  PlanarTargetObservations line;
  for (int j = 0; j < 10; ++j) line.model_points.emplace_back(0.5 * j, 0.0);
  for (const auto& pose : s.poses) {
    std::vector<Eigen::Vector2d> im;
    for (const auto& m : line.model_points) im.push_back(ProjectByHand(s.k, s.d, pose, m));
    line.images.push_back(im);
  }
  EXPECT_EQ(CodeOf(CalibratePlanarTarget(line)), Errc::kDegenerateInput);
}

// Three views of the target in the same orientation, only moved: every view gives the same two
// constraints on B (Zhang Section 3.3, parallel planes), so K is not determined.
TEST(TargetDegenerate, ParallelPlanesAreDegenerateMotion) {
  Synthetic s = MakeSynthetic(DistortionModel::kNone);
  PlanarTargetObservations parallel;
  parallel.model_points = s.obs.model_points;
  for (int v = 0; v < 3; ++v) {
    TargetPose pose = s.poses[0];
    pose.cam_from_target_translation += Eigen::Vector3d(0.5 * v, -0.3 * v, 1.0 * v);
    std::vector<Eigen::Vector2d> im;
    for (const auto& m : parallel.model_points) im.push_back(ProjectByHand(s.k, s.d, pose, m));
    parallel.images.push_back(im);
  }
  EXPECT_EQ(CodeOf(CalibratePlanarTarget(parallel)), Errc::kDegenerateMotion);
}

}  // namespace
}  // namespace ptzcal::calib
