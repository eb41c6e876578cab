// The bootstrap measurements (daemon/ptzcald/zoom_bootstrap.h) on rendered frames of a known
// camera: the pure-zoom fit's ratio and principal point, and the probe's focal length, at lenses
// unlike the mock's default.
#include "daemon/ptzcald/zoom_bootstrap.h"

#include <gtest/gtest.h>

#include "calib/vision/frame_renderer.h"

namespace ptzcal::daemon {
namespace {

namespace v = calib::vision;

class Bootstrap : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    v::SceneOptions so;
    so.panorama_width = 4096;
    so.seed = 3;
    auto r = v::FrameRenderer::Create(so);
    ASSERT_TRUE(r);
    renderer_ = new v::FrameRenderer(std::move(*r));
  }
  static void TearDownTestSuite() {
    delete renderer_;
    renderer_ = nullptr;
  }
  static v::Features Render(const calib::Intrinsics& k, const calib::Distortion& d, double pan, double tilt, int index) {
    v::FrameSpec s;
    s.frame_index = index;
    s.intrinsics = k;
    s.distortion = d;
    s.angles = {pan, tilt, 0.0};
    s.noise_sigma = 1.0;
    s.noise_seed = 7;
    auto f = renderer_->Render(s);
    EXPECT_TRUE(f);
    auto feats = BootstrapFeatures(f->grey);
    EXPECT_TRUE(feats);
    return *feats;
  }
  static v::FrameRenderer* renderer_;
};
v::FrameRenderer* Bootstrap::renderer_ = nullptr;

TEST_F(Bootstrap, PureZoomGivesTheRatioAndTheZoomCentre) {
  calib::Distortion d;
  d.model = calib::DistortionModel::kPoly;
  d.coeffs[0] = -0.08;
  const calib::Intrinsics k0 = calib::Intrinsics::SquarePixels(700.0, 322.0, 238.0);
  // A lens whose centre does not move: the zoom centre is the principal point, measured without
  // the first setting's (given wrong); the carried principal point t + s c0 inherits s times the
  // first setting's error.
  const calib::Intrinsics k1 = calib::Intrinsics::SquarePixels(1100.0, 322.0, 238.0);
  calib::Intrinsics k0_wrong = k0;
  k0_wrong.cx += 6;
  k0_wrong.cy -= 5;
  calib::Distortion d1 = d;
  d1.coeffs[0] = -0.05;
  const v::Features a = Render(k0, d, 0, 0, 0);
  const v::Features b = Render(k1, d1, 0, 0, 1);
  const ZoomStepMeasurement m = MeasureZoomStep(a, b, {640, 480}, k0_wrong, d);
  ASSERT_TRUE(m.registered) << m.reason;
  const double s = 1100.0 / 700.0;
  EXPECT_NEAR(m.focal_ratio, s, 0.01 * s);
  ASSERT_TRUE(m.zoom_centre_px);
  EXPECT_NEAR(m.zoom_centre_px->x(), 322.0, 1.5);
  EXPECT_NEAR(m.zoom_centre_px->y(), 238.0, 1.5);
  EXPECT_NEAR(m.principal_point.x(), 322.0 + s * 6, 1.5);
  EXPECT_NEAR(m.principal_point.y(), 238.0 - s * 5, 1.5);
}

TEST_F(Bootstrap, ALensWhoseCentreMovesIsCarriedByTheMapNotTheZoomCentre) {
  const calib::Intrinsics k0 = calib::Intrinsics::SquarePixels(1000.0, 322.0, 238.0);
  const calib::Intrinsics k1 = calib::Intrinsics::SquarePixels(1500.0, 326.0, 235.0);
  const ZoomStepMeasurement m = MeasureZoomStep(Render(k0, {}, 0, 0, 0), Render(k1, {}, 0, 0, 1), {640, 480}, k0, {});
  ASSERT_TRUE(m.registered) << m.reason;
  const double s = 1.5;
  EXPECT_NEAR(m.principal_point.x(), 326.0, 1.0);
  EXPECT_NEAR(m.principal_point.y(), 235.0, 1.0);
  // The fixed point of x -> c1 + s (x - c0) is d s / (s - 1) = 3 d from c1: (314, 244).
  ASSERT_TRUE(m.zoom_centre_px);
  EXPECT_NEAR(m.zoom_centre_px->x(), 326.0 - 4.0 * s / (s - 1), 1.5);
  EXPECT_NEAR(m.zoom_centre_px->y(), 235.0 + 3.0 * s / (s - 1), 1.5);
  // What the step adds to a carried principal point's uncertainty: more than nothing, less than
  // a pixel on noise-1 frames.
  EXPECT_GT(m.map_sd_px.minCoeff(), 0.0);
  EXPECT_LT(m.map_sd_px.maxCoeff(), 1.0);
}

TEST_F(Bootstrap, AZoomStepTooLargeToMatchIsReportedNotGuessed) {
  const calib::Intrinsics k0 = calib::Intrinsics::SquarePixels(700.0, 320.0, 240.0);
  const calib::Intrinsics k1 = calib::Intrinsics::SquarePixels(700.0 * 30, 320.0, 240.0);
  const ZoomStepMeasurement m = MeasureZoomStep(Render(k0, {}, 0, 0, 0), Render(k1, {}, 0, 0, 1), {640, 480}, k0, {});
  EXPECT_FALSE(m.registered);
  EXPECT_FALSE(m.reason.empty());
}

// The probe at a narrow and a wide lens: image motion over the reported angle.
class ProbeLens : public Bootstrap, public ::testing::WithParamInterface<double> {};
INSTANTIATE_TEST_SUITE_P(Lenses, ProbeLens, ::testing::Values(320.0, 700.0, 2431.0, 21000.0));

TEST_P(ProbeLens, FocalFromImageMotionOverReportedAngle) {
  const double f = GetParam();
  const calib::Intrinsics k = calib::Intrinsics::SquarePixels(f, 320.0, 240.0);
  // A pan of about 15% of the frame, at a tilt of 20 deg (the pan moves the image by cos(tilt)).
  const double pan = calib::RadToDeg(std::atan(0.15 * 640 / f));
  const v::Features a = Render(k, {}, 0, 20, 0);
  const v::Features b = Render(k, {}, pan, 20, 1);
  const ProbeMeasurement m = MeasureProbe(a, b, {640, 480}, {320, 240}, 0, 20, pan, 20);
  ASSERT_TRUE(m.registered) << m.reason;
  ASSERT_TRUE(m.focal_px);
  EXPECT_NEAR(*m.focal_px / f, 1.0, 0.01);
  EXPECT_GT(m.motion_fraction, 0.1);
  EXPECT_LT(m.motion_fraction, 0.2);
  // And a tilt.
  const ProbeMeasurement t = MeasureProbe(a, Render(k, {}, 0, 20 + pan, 2), {640, 480}, {320, 240}, 0, 20, 0, 20 + pan);
  ASSERT_TRUE(t.registered) << t.reason;
  ASSERT_TRUE(t.focal_px);
  EXPECT_NEAR(*t.focal_px / f, 1.0, 0.01);
}

TEST_F(Bootstrap, TheSmallestProbeStillMeasuresAtTheWideEnd) {
  // 0.1 deg at 320 px is about half a pixel of motion: registered, and the focal follows (loosely).
  const calib::Intrinsics k = calib::Intrinsics::SquarePixels(320.0, 320.0, 240.0);
  const ProbeMeasurement m = MeasureProbe(Render(k, {}, 0, 0, 0), Render(k, {}, 0.1, 0, 1), {640, 480}, {320, 240}, 0, 0, 0.1, 0);
  ASSERT_TRUE(m.registered) << m.reason;
  ASSERT_TRUE(m.focal_px);
  EXPECT_NEAR(*m.focal_px / 320.0, 1.0, 0.2);
  EXPECT_LT(m.motion_fraction, 0.01);
}

}  // namespace
}  // namespace ptzcal::daemon
