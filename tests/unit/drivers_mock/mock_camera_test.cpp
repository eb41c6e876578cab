// The mock camera's lens over zoom (focal table, principal-point shift, distortion at tele) and
// its mounting on the head (collimation, trunnion, camera roll), on a 30x lens unlike the default.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include <cmath>

#include "calib/core/rotation.h"
#include "calib/vision/frame_renderer.h"
#include "drivers/mock/synthetic_frame_source.h"
#include "drivers/common/image_cv.h"

namespace ptzcal::drivers {
namespace {

using calib::DegToRad;

SyntheticCamera ThirtyTimes() {
  SyntheticCamera c;
  c.zoom_focal_table = {{0.0, 700.0}, {0.3, 2000.0}, {0.6, 7000.0}, {1.0, 21000.0}};
  c.cx = 322.0;
  c.cy = 238.0;
  c.principal_point_shift_px = {8.0, -6.0};
  c.distortion.model = calib::DistortionModel::kPoly;
  c.distortion.coeffs = {-0.10, 0.0, 0.0};
  c.distortion_tele_coeffs = std::array<double, 3>{0.0, 0.02, 0.0};
  return c;
}

TEST(MockCamera, FocalTableIsLinearInLogFocal) {
  const SyntheticCamera c = ThirtyTimes();
  EXPECT_DOUBLE_EQ(c.FocalAt(0.0), 700.0);
  EXPECT_NEAR(c.FocalAt(0.3), 2000.0, 1e-9);
  EXPECT_NEAR(c.FocalAt(1.0), 21000.0, 1e-9);
  EXPECT_NEAR(c.FocalAt(0.15), std::sqrt(700.0 * 2000.0), 1e-9);
  EXPECT_NEAR(c.FocalAt(0.8), std::sqrt(7000.0 * 21000.0), 1e-9);
  EXPECT_NEAR(c.FocalAt(0.4), std::pow(2000.0, 2.0 / 3.0) * std::pow(7000.0, 1.0 / 3.0), 1e-9);
}

TEST(MockCamera, DefaultIsTheGeometricThreeTimesLens) {
  const SyntheticCamera c;
  EXPECT_DOUBLE_EQ(c.FocalAt(0.5), 700.0 * std::sqrt(3.0));
  EXPECT_TRUE(c.Validate().empty());
}

TEST(MockCamera, PrincipalPointAndDistortionMoveLinearlyInZoom) {
  const SyntheticCamera c = ThirtyTimes();
  const calib::Intrinsics k = c.IntrinsicsAt(0.25);
  EXPECT_DOUBLE_EQ(k.cx, 324.0);
  EXPECT_DOUBLE_EQ(k.cy, 236.5);
  EXPECT_DOUBLE_EQ(c.IntrinsicsAt(1.0).cx, 330.0);
  EXPECT_DOUBLE_EQ(c.IntrinsicsAt(1.0).cy, 232.0);
  const calib::Distortion d = c.DistortionAt(0.25);
  EXPECT_NEAR(d.coeffs[0], -0.075, 1e-15);
  EXPECT_NEAR(d.coeffs[1], 0.005, 1e-15);
  EXPECT_EQ(d.model, calib::DistortionModel::kPoly);
}

TEST(MockCamera, RefusesABadFocalTable) {
  SyntheticCamera c = ThirtyTimes();
  c.zoom_focal_table = {{0.0, 700.0}, {0.5, 600.0}, {1.0, 2000.0}};
  EXPECT_NE(c.Validate().find("monotone"), std::string::npos);
  c.zoom_focal_table = {{0.1, 700.0}, {1.0, 2000.0}};
  EXPECT_NE(c.Validate().find("zoom 0"), std::string::npos);
  SyntheticFrameSource source(c, [] { return MockPose{}; });
  auto r = source.Open();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kInvalidArgument);
}

// The surveyor's meaning of each term, checked on the matrix itself.
TEST(MockCamera, MountingTermsMeanWhatASurveyorMeans) {
  SyntheticCamera c;
  c.collimation_deg = 0.3;
  c.trunnion_deg = 0.2;
  c.camera_roll_deg = 0.5;
  const Eigen::Vector3d tilt_axis = calib::RotZ(DegToRad(0.2)) * Eigen::Vector3d::UnitX();
  for (double tilt : {-20.0, 0.0, 35.0}) {
    const Eigen::Matrix3d r = c.BaseFromCam(0.0, tilt);
    // Collimation: the optical axis is off perpendicular to the tilt axis by 0.3 deg, at any tilt.
    EXPECT_NEAR(std::asin(r.col(2).dot(tilt_axis)), DegToRad(0.3), 1e-12);
    EXPECT_NEAR((r.transpose() * r - Eigen::Matrix3d::Identity()).norm(), 0.0, 1e-14);
  }
  // Trunnion: the tilt axis leans out of the horizontal (the base's x-z plane) by 0.2 deg.
  EXPECT_NEAR(std::asin(tilt_axis.y()), DegToRad(0.2), 1e-15);
  // Camera roll: with the other terms zero, the roll of the project's convention.
  SyntheticCamera rolled;
  rolled.camera_roll_deg = 0.5;
  const calib::PanTiltRoll a = calib::PanTiltRollFromOrientation(rolled.BaseFromCam(12.0, -7.0));
  EXPECT_NEAR(a.pan_deg, 12.0, 1e-12);
  EXPECT_NEAR(a.tilt_deg, -7.0, 1e-12);
  EXPECT_NEAR(a.roll_deg, 0.5, 1e-12);
}

// The frames themselves: the source renders through the zoom-dependent lens and the mounting.
// With pan only, collimation adds to pan (R_y(p) R_y(c)); at zero angles, trunnion and camera roll
// are both a roll. Each grab is compared with a frame rendered from the test's own numbers.
class MockCameraFrames : public ::testing::Test {
 protected:
  static cv::Mat Grab(const SyntheticCamera& camera, MockPose pose) {
    FakeClock clock;
    SyntheticFrameSource source(camera, [pose] { return pose; }, &clock);
    EXPECT_TRUE(source.Open());
    EXPECT_TRUE(source.Start());
    auto f = source.Grab(1000);
    EXPECT_TRUE(f);
    return f ? drivers::AsMat(f->grey).clone() : cv::Mat();
  }
  static cv::Mat Render(const SyntheticCamera& camera, double f, double cx, double cy,
                        const calib::Distortion& d, calib::PanTiltRoll angles) {
    calib::vision::SceneOptions scene;
    scene.seed = camera.scene_seed;
    scene.panorama_width = camera.panorama_width;
    auto renderer = calib::vision::FrameRenderer::Create(scene);
    EXPECT_TRUE(renderer);
    calib::vision::FrameSpec spec;
    spec.image_size = camera.image_size;
    spec.intrinsics = calib::Intrinsics::SquarePixels(f, cx, cy);
    spec.distortion = d;
    spec.angles = angles;
    spec.supersample = camera.supersample;
    auto frame = renderer->Render(spec);
    EXPECT_TRUE(frame);
    return frame->grey;
  }
  static double MeanAbsDiff(const cv::Mat& a, const cv::Mat& b) {
    cv::Mat d;
    cv::absdiff(a, b, d);
    return cv::mean(d)[0];
  }
};

TEST_F(MockCameraFrames, RenderThroughTheZoomLensAndTheMounting) {
  SyntheticCamera c = ThirtyTimes();
  c.noise_sigma = 0.0;
  c.panorama_width = 1024;
  c.image_size = {160, 120};
  c.collimation_deg = 1.5;
  const calib::Distortion d = c.DistortionAt(0.15);
  const double f = std::sqrt(700.0 * 2000.0);
  const cv::Mat grabbed = Grab(c, {10.0, 0.0, 0.15});
  const cv::Mat expected = Render(c, f, 322.0 + 0.15 * 8.0, 238.0 - 0.15 * 6.0, d, {11.5, 0.0, 0.0});
  EXPECT_LT(MeanAbsDiff(grabbed, expected), 0.02);
  // ... and differs visibly from the frame without collimation.
  EXPECT_GT(MeanAbsDiff(grabbed, Render(c, f, 323.2, 237.1, d, {10.0, 0.0, 0.0})), 2.0);

  SyntheticCamera r = c;
  r.collimation_deg = 0.0;
  r.trunnion_deg = 2.0;
  r.camera_roll_deg = 3.0;
  EXPECT_LT(MeanAbsDiff(Grab(r, {0.0, 0.0, 0.15}), Render(r, f, 323.2, 237.1, d, {0.0, 0.0, 5.0})), 0.02);
}

}  // namespace
}  // namespace ptzcal::drivers

namespace ptzcal::drivers {
namespace {

// At rest the picture is the same and only the sensor noise is new: two grabs differ by noise of
// the configured sigma (their difference has sd sigma * sqrt(2)), and a move changes the picture.
TEST(MockCameraAtRest, GrabsTheSamePictureWithFreshNoise) {
  SyntheticCamera c;
  c.image_size = {160, 120};
  c.noise_sigma = 2.0;
  c.frame_interval_ms = 1;
  FakeClock clock;
  MockPose pose{3.0, 1.0, 0.2};
  SyntheticFrameSource source(c, [&pose] { return pose; }, &clock);
  ASSERT_TRUE(source.Open());
  ASSERT_TRUE(source.Start());
  auto a = source.Grab(1000);
  auto b = source.Grab(1000);
  ASSERT_TRUE(a && b);
  cv::Mat fa, fb, d;
  drivers::AsMat(a->grey).convertTo(fa, CV_32F);
  drivers::AsMat(b->grey).convertTo(fb, CV_32F);
  cv::Scalar mean, sd;
  cv::meanStdDev(fa - fb, mean, sd);
  EXPECT_NEAR(mean[0], 0.0, 0.1);
  EXPECT_NEAR(sd[0], 2.0 * std::sqrt(2.0), 0.25);  // 19200 pixels; rounding adds 1/6 to the variance
  pose.pan_deg = 4.0;
  auto moved = source.Grab(1000);
  ASSERT_TRUE(moved);
  drivers::AsMat(moved->grey).convertTo(d, CV_32F);
  cv::meanStdDev(d - fb, mean, sd);
  EXPECT_GT(sd[0], 10.0);
}

}  // namespace
}  // namespace ptzcal::drivers
