// Pointing with the head model, noise-free, on a head with every error term non-zero and a lens
// with distortion, skew and an off-centre principal point: each map and its inverse to near
// machine precision, and the meaning of each answer checked through the other maps.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "calib/head/head_model.h"

namespace ptzcal::calib {
namespace {

HeadGeometry FaultyHead() {
  HeadGeometry h;
  h.pan_scale = 1.0 / 1.004;
  h.tilt_scale = 1.0 / 0.997;
  h.tilt_offset_deg = -0.7 / 0.997;
  h.collimation_deg = 0.3;
  h.trunnion_deg = 0.2;
  h.camera_roll_deg = 0.5;
  return h;
}

LensAt WideLens() {
  LensAt l;
  l.image_size = {640, 480};
  l.intrinsics = {705.0, 702.0, 0.4, 331.5, 229.25};
  l.distortion.model = DistortionModel::kPoly;
  l.distortion.coeffs = {-0.08, 0.01, 0.0};
  return l;
}

LensAt TeleLens() {
  LensAt l;
  l.image_size = {640, 480};
  l.intrinsics = Intrinsics::SquarePixels(21000.0, 330.0, 232.0);
  return l;
}

TEST(HeadModel, IdealHeadIsThePhysicalPanTilt) {
  const HeadGeometry ideal;
  for (double p : {-120.0, 0.0, 33.0})
    for (double t : {-25.0, 0.0, 60.0})
      EXPECT_NEAR((ideal.BaseFromCam(p, t) - OrientationFromPanTiltRollDeg({p, t, 0.0})).norm(), 0.0, 1e-15);
}

TEST(HeadModel, TermsComposeAsTheTheodoliteDoes) {
  const HeadGeometry h = FaultyHead();
  const double p = 17.0, t = -8.0;
  const Eigen::Matrix3d expected = RotY(DegToRad(h.pan_scale * p)) * RotZ(DegToRad(0.2)) *
                                   RotX(DegToRad(h.tilt_scale * t + h.tilt_offset_deg)) * RotY(DegToRad(0.3)) *
                                   RotZ(DegToRad(0.5));
  EXPECT_NEAR((h.BaseFromCam(p, t) - expected).norm(), 0.0, 1e-15);
  const HeadGeometry back = HeadGeometry::FromBlock(h.ToBlock().data());
  EXPECT_NEAR(back.collimation_deg, 0.3, 1e-14);
  EXPECT_NEAR(back.tilt_offset_deg, h.tilt_offset_deg, 1e-14);
}

TEST(HeadPointing, PixelDirectionRoundTrip) {
  const HeadGeometry h = FaultyHead();
  for (const LensAt& lens : {WideLens(), TeleLens()}) {
    for (const ReportedPose& pose : {ReportedPose{0.0, 0.0}, ReportedPose{-47.5, 21.0}, ReportedPose{160.0, -28.0}}) {
      for (double u = 0.5; u < 640.0; u += 79.0) {
        for (double v = 0.5; v < 480.0; v += 59.0) {
          auto d = DirectionOfPixel(h, lens, pose, {u, v});
          ASSERT_TRUE(d) << d.error().ToString();
          EXPECT_NEAR(d->norm(), 1.0, 1e-15);
          auto px = PixelOfDirection(h, lens, pose, *d);
          ASSERT_TRUE(px);
          EXPECT_NEAR(px->x(), u, 1e-9);
          EXPECT_NEAR(px->y(), v, 1e-9);
        }
      }
    }
  }
}

TEST(HeadPointing, CentringPutsTheOpticalAxisOnTheDirection) {
  const HeadGeometry h = FaultyHead();
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> pan(-180.0, 180.0), tilt(-80.0, 80.0);
  for (int i = 0; i < 200; ++i) {
    const double p = pan(rng), t = tilt(rng);
    const Eigen::Vector3d dir = OrientationFromPanTiltRollDeg({p, t, 0.0}).col(2);
    auto pose = PoseCentring(h, dir, p);
    ASSERT_TRUE(pose) << pose.error().ToString();
    EXPECT_NEAR((h.BaseFromCam(pose->pan_deg, pose->tilt_deg).col(2) - dir).norm(), 0.0, 1e-13);
    EXPECT_LT(std::abs(pose->pan_deg - p), 5.0);  // nearest the hint, not 360 deg away
  }
}

TEST(HeadPointing, CentringChoosesThePanNearestTheHint) {
  const HeadGeometry h = FaultyHead();
  const Eigen::Vector3d dir = OrientationFromPanTiltRollDeg({-170.0, 5.0, 0.0}).col(2);
  auto a = PoseCentring(h, dir, -170.0);
  auto b = PoseCentring(h, dir, 170.0);
  ASSERT_TRUE(a && b);
  EXPECT_NEAR(b->pan_deg - a->pan_deg, 360.0 / h.pan_scale, 1e-9);
  EXPECT_NEAR(a->tilt_deg, b->tilt_deg, 1e-12);
}

// The scene point seen at (u, v) lands on the principal point after the move, and the optical axis
// of the target pose appears, in the current view, at (u, v).
TEST(HeadPointing, CentringAPixelAndProjectingTheAxisAgree) {
  const HeadGeometry h = FaultyHead();
  for (const LensAt& lens : {WideLens(), TeleLens()}) {
    const ReportedPose current{12.0, 9.0};
    for (const Eigen::Vector2d& pixel : {Eigen::Vector2d(20.5, 30.5), Eigen::Vector2d(600.25, 440.75),
                                        Eigen::Vector2d(331.5, 229.25), Eigen::Vector2d(100.0, 400.0)}) {
      auto target = PoseCentringPixel(h, lens, current, pixel);
      ASSERT_TRUE(target) << target.error().ToString();
      const Eigen::Vector3d scene = *DirectionOfPixel(h, lens, current, pixel);
      const Eigen::Vector2d landed = *PixelOfDirection(h, lens, *target, scene);
      EXPECT_NEAR(landed.x(), lens.intrinsics.cx, 1e-8);
      EXPECT_NEAR(landed.y(), lens.intrinsics.cy, 1e-8);
      auto axis = ProjectOpticalAxis(h, lens, current, *target);
      ASSERT_TRUE(axis);
      EXPECT_NEAR(axis->x(), pixel.x(), 1e-8);
      EXPECT_NEAR(axis->y(), pixel.y(), 1e-8);
    }
    auto self = ProjectOpticalAxis(h, lens, current, current);
    ASSERT_TRUE(self);
    EXPECT_NEAR(self->x(), lens.intrinsics.cx, 1e-9);
    EXPECT_NEAR(self->y(), lens.intrinsics.cy, 1e-9);
  }
}

TEST(HeadPointing, AxisOutsideTheViewHasNoPixel) {
  const HeadGeometry h = FaultyHead();
  EXPECT_FALSE(ProjectOpticalAxis(h, WideLens(), {0.0, 0.0}, {90.0, 0.0}));
  EXPECT_FALSE(ProjectOpticalAxis(h, WideLens(), {0.0, 0.0}, {180.0, 0.0}));  // behind
  EXPECT_FALSE(ProjectOpticalAxis(h, TeleLens(), {0.0, 0.0}, {1.0, 0.0}));    // 1 deg is outside 1.7 deg
  EXPECT_TRUE(ProjectOpticalAxis(h, TeleLens(), {0.0, 0.0}, {0.3, 0.2}));
}

TEST(HeadPointing, BadInputIsRefused) {
  const HeadGeometry h = FaultyHead();
  EXPECT_EQ(DirectionOfPixel(h, WideLens(), {0.0, std::nan("")}, {1.0, 1.0}).error().code, Errc::kNonFinite);
  LensAt bad = WideLens();
  bad.intrinsics.fx = 0.0;
  EXPECT_EQ(DirectionOfPixel(h, bad, {0.0, 0.0}, {1.0, 1.0}).error().code, Errc::kInvalidArgument);
  EXPECT_EQ(PoseCentring(h, Eigen::Vector3d::Zero()).error().code, Errc::kInvalidArgument);
  // Straight down the pan axis, a collimated camera cannot look.
  HeadGeometry c = h;
  c.collimation_deg = 2.0;
  EXPECT_EQ(PoseCentring(c, Eigen::Vector3d(0.0, -1.0, 0.0)).error().code, Errc::kInvalidArgument);
}

}  // namespace
}  // namespace ptzcal::calib
