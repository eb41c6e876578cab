// center/project planning (daemon/ptzcald/pointing.h) with a head whose every term is off ideal.
#include "daemon/ptzcald/pointing.h"

#include <gtest/gtest.h>

namespace ptzcal::daemon {
namespace {

CalibrationRecord Record() {
  CalibrationRecord r;
  r.image_size = {640, 480};
  for (double zoom : {0.0, 1.0}) {
    ZoomCalibration z;
    z.zoom = zoom;
    z.zoom_raw = zoom * 16384;
    z.intrinsics = calib::Intrinsics::SquarePixels(700.0 * (1 + 5 * zoom), 322 + 8 * zoom, 238 - 6 * zoom);
    z.distortion.model = calib::DistortionModel::kPoly;
    z.distortion.coeffs[0] = -0.08 * (1 - zoom);
    r.zooms.push_back(z);
  }
  HeadRecord h;
  h.geometry = {0.99602, 1.00301, -0.7021, 0.3, 0.2, 0.5};
  for (auto& u : h.uncertainty) u.stddev = 0.001;
  r.head = h;
  return r;
}

drivers::PtzPosition At(double pan, double tilt) {
  drivers::PtzPosition p;
  p.pan_deg = pan;
  p.tilt_deg = tilt;
  return p;
}

TEST(PlanCenter, TheTargetBringsThePixelsDirectionToThePrincipalPoint) {
  auto model = PointingModelAt(Record(), 0.0);
  ASSERT_TRUE(model) << model.error();
  const drivers::PtzPosition now = At(10.0, 5.0);
  const Eigen::Vector2d pixel(100.25, 400.5);
  auto c = PlanCenter(*model, now, pixel, 0.0, 0.0);
  ASSERT_TRUE(c);
  auto dir = calib::DirectionOfPixel(model->head, model->lens, {now.pan_deg, now.tilt_deg}, pixel);
  ASSERT_TRUE(dir);
  auto landed = calib::PixelOfDirection(model->head, model->lens, c->target, *dir);
  ASSERT_TRUE(landed);
  EXPECT_NEAR(landed->x(), 322.0, 1e-6);
  EXPECT_NEAR(landed->y(), 238.0, 1e-6);
  EXPECT_NEAR(c->predicted_residual_px, 0.0, 1e-6);
  // Left and down in the image: pan decreases, tilt decreases.
  EXPECT_LT(c->target.pan_deg, now.pan_deg);
  EXPECT_LT(c->target.tilt_deg, now.tilt_deg);
  // With an encoder step, the rounding leaves a residual of at most about a step's worth of pixels.
  auto q = PlanCenter(*model, now, pixel, 0.01, 0.01);
  ASSERT_TRUE(q);
  EXPECT_GT(q->predicted_residual_px, 0.0);
  EXPECT_LT(q->predicted_residual_px, 700.0 * 0.01 * M_PI / 180);
}

TEST(PlanCenter, APixelOutsideTheFrameIsRefused) {
  auto model = PointingModelAt(Record(), 0.0);
  ASSERT_TRUE(model);
  for (const Eigen::Vector2d& p : {Eigen::Vector2d(-0.1, 10), Eigen::Vector2d(640.5, 10), Eigen::Vector2d(10, 480.01)}) {
    auto c = PlanCenter(*model, At(0, 0), p, 0, 0);
    ASSERT_FALSE(c);
    EXPECT_EQ(c.error().first, CenterError::kPixelOutsideFrame);
  }
  EXPECT_TRUE(PlanCenter(*model, At(0, 0), {640.0, 480.0}, 0, 0));  // the far corner is inside
}

TEST(ProjectPose, TheCurrentAxisIsThePrincipalPointAndAFarPoseIsOutside) {
  auto model = PointingModelAt(Record(), 16384.0);
  ASSERT_TRUE(model);
  auto p = ProjectPose(*model, At(3, 4), {3, 4});
  ASSERT_TRUE(p);
  EXPECT_NEAR(p->x(), 330.0, 1e-6);
  EXPECT_NEAR(p->y(), 232.0, 1e-6);
  EXPECT_FALSE(ProjectPose(*model, At(3, 4), {60, 4}));
}

TEST(PointingModelAt, WithoutAHeadTheNearestSettingsScales) {
  CalibrationRecord r = Record();
  r.head.reset();
  r.zooms[1].pan_scale = 0.99;
  auto m = PointingModelAt(r, 16000.0);
  ASSERT_TRUE(m);
  EXPECT_DOUBLE_EQ(m->head.pan_scale, 0.99);
  EXPECT_DOUBLE_EQ(m->head.collimation_deg, 0.0);
}

}  // namespace
}  // namespace ptzcal::daemon
