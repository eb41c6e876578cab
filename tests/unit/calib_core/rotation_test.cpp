#include "calib/core/rotation.h"

#include <gtest/gtest.h>

#include <random>

#include "calib/core/camera_model.h"
#include "calib/synthetic/synthetic_scene.h"
#include "tests/support/eigen_matchers.h"

namespace ptzcal::calib {
namespace {

using ptzcal::testing::EigenNear;

// Pan to the right must move the optical axis toward +x; tilt up toward -y (y points down).
TEST(RotationConvention, PanRightTiltUp) {
  const Eigen::Vector3d z(0, 0, 1);
  const Eigen::Vector3d panned = OrientationFromPanTiltRollDeg({10.0, 0.0, 0.0}) * z;
  EXPECT_GT(panned.x(), 0.17);
  EXPECT_NEAR(panned.y(), 0.0, 1e-15);
  const Eigen::Vector3d tilted = OrientationFromPanTiltRollDeg({0.0, 10.0, 0.0}) * z;
  EXPECT_LT(tilted.y(), -0.17);
  EXPECT_NEAR(tilted.x(), 0.0, 1e-15);
}

// A scene point to the right of the reference centre appears at the image centre after panning
// right by its bearing: the homography convention H = K R^T K^-1 agrees with the sign convention.
TEST(RotationConvention, PanningRightCentresAPointOnTheRight) {
  const Intrinsics k{800, 800, 0, 320, 240};
  SyntheticView view{"v", k, OrientationFromPanTiltRollDeg({20.0, 0.0, 0.0}), {}};
  const Eigen::Vector3d ray(std::sin(DegToRad(20.0)), 0.0, std::cos(DegToRad(20.0)));
  Eigen::Vector2d px;
  ASSERT_TRUE(ProjectRay(view, ray, &px));
  EXPECT_THAT(px, EigenNear(Eigen::Vector2d(320, 240), 1e-9));
}

TEST(RotationConvention, PanTiltRollRoundTrip) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> pan(-179.0, 179.0), tilt(-89.0, 89.0), roll(-179.0, 179.0);
  for (int i = 0; i < 1000; ++i) {
    const PanTiltRoll a{pan(rng), tilt(rng), roll(rng)};
    const PanTiltRoll b = PanTiltRollFromOrientation(OrientationFromPanTiltRollDeg(a));
    EXPECT_NEAR(a.pan_deg, b.pan_deg, 1e-9);
    EXPECT_NEAR(a.tilt_deg, b.tilt_deg, 1e-9);
    EXPECT_NEAR(a.roll_deg, b.roll_deg, 1e-9);
  }
}

// Kim-Hong eq 11 written out: its R (camera k from reference) is R_y(-beta) R_x(-alpha).
TEST(RotationConvention, KimHongEq11Composition) {
  const double a = DegToRad(3.0), b = DegToRad(-5.0);
  const double ca = std::cos(a), sa = std::sin(a), cb = std::cos(b), sb = std::sin(b);
  Eigen::Matrix3d eq11;
  // Eq 11 is H = diag(fk, fk, 1) R diag(1/f0, 1/f0, 1) up to scale; with f0 = fk = 1 it is R.
  eq11 << cb, sa * sb, -ca * sb,  //
      0, ca, sa,                  //
      sb, -sa * cb, ca * cb;
  EXPECT_THAT(Eigen::Matrix3d(KimHongToOrientation(a, b).transpose()), EigenNear(eq11, 1e-15));
}

TEST(SyntheticScene, ObservationsAreExactProjectionsWithoutNoise) {
  const Intrinsics k{1000, 1000, 0, 320, 240};
  std::vector<SyntheticView> views = {
      {"f0", k, Eigen::Matrix3d::Identity(), {}},
      {"f1", k, OrientationFromPanTiltRollDeg({5.0, 2.0, 0.0}), {}}};
  SyntheticSceneOptions opt;
  opt.points_per_view = 50;
  const SyntheticScene scene = MakeRotatingScene(views, opt);
  const auto corr = scene.Correspondences(0, 1);
  ASSERT_GT(corr.size(), 20u);
  // u1 ~ K R1^T K^-1 u0
  const Eigen::Matrix3d h = k.K() * views[1].ref_from_cam.transpose() * k.K().inverse();
  for (const Eigen::Vector4d& c : corr) {
    const Eigen::Vector3d p = h * Eigen::Vector3d(c[0], c[1], 1.0);
    EXPECT_NEAR(p.x() / p.z(), c[2], 1e-9);
    EXPECT_NEAR(p.y() / p.z(), c[3], 1e-9);
  }
}

}  // namespace
}  // namespace ptzcal::calib
