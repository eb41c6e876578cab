// The mosaic: geometry round trips, errors, and the registration target (0.5 px RMS) on a
// synthetic set calibrated end to end from its images.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <cstdio>

#include "calib/imagecal/image_selfcal.h"
#include "calib/imagecal/synthetic_sets.h"
#include "calib/mosaic/mosaic.h"

namespace ptzcal::calib {
namespace {

TEST(Mosaic, RayPixelRoundTripInEveryProjection) {
  for (MosaicProjection p : {MosaicProjection::kReference, MosaicProjection::kCylindrical, MosaicProjection::kSpherical}) {
    MosaicGeometry g;
    g.projection = p;
    g.focal_px = 700.0;
    g.origin_px = {400.0, 300.0};
    g.ref0_from_ref = OrientationFromPanTiltRoll(0.2, -0.1, 0.05).transpose();
    const Eigen::Vector3d ray = Eigen::Vector3d(0.3, -0.2, 1.0).normalized();
    auto px = MosaicPixelFromRay(g, g.ref0_from_ref.transpose() * ray);
    ASSERT_TRUE(px.has_value());
    EXPECT_LT((RayFromMosaicPixel(g, *px) - g.ref0_from_ref.transpose() * ray).norm(), 1e-12) << ToString(p);
  }
}

TEST(Mosaic, RejectsEmptyMixedAndNonFiniteInput) {
  EXPECT_EQ(BuildMosaic({}).error().code, Errc::kInvalidArgument);
  MosaicFrame a{cv::Mat(48, 64, CV_8UC1, cv::Scalar(9)), Intrinsics::SquarePixels(60, 32, 24), {}, Eigen::Matrix3d::Identity()};
  MosaicFrame b = a;
  b.image = cv::Mat(48, 64, CV_8UC3, cv::Scalar::all(9));
  std::vector<MosaicFrame> mixed{a, b};
  EXPECT_EQ(BuildMosaic(mixed).error().code, Errc::kInvalidArgument);
  MosaicFrame c = a;
  c.intrinsics.fx = std::nan("");
  std::vector<MosaicFrame> bad{a, c};
  EXPECT_EQ(BuildMosaic(bad).error().code, Errc::kInvalidArgument);
  // A frame 120 degrees away cannot be drawn in the reference frame's plane.
  MosaicFrame d = a;
  d.ref_from_cam = OrientationFromPanTiltRoll(DegToRad(120.0), 0.0, 0.0);
  std::vector<MosaicFrame> far{a, d};
  EXPECT_EQ(BuildMosaic(far).error().code, Errc::kInvalidArgument);
  MosaicOptions cyl;
  cyl.projection = MosaicProjection::kCylindrical;
  EXPECT_TRUE(BuildMosaic(far, cyl).has_value());
}

TEST(Mosaic, OneFrameWithItsOwnCalibrationIsThatFrame) {
  // A single undistorted frame in the reference projection at its own focal length is the frame
  // itself, shifted by the origin: every interior pixel is reproduced (bilinear at integer
  // offsets up to the sub-pixel part of the origin, so compare the geometry, then the values).
  cv::Mat img(48, 64, CV_8UC1);
  cv::randu(img, 0, 255);
  MosaicFrame f{img, Intrinsics::SquarePixels(60, 32, 24), {}, Eigen::Matrix3d::Identity()};
  std::vector<MosaicFrame> frames{f};
  auto m = BuildMosaic(frames);
  ASSERT_TRUE(m.has_value());
  const Eigen::Vector2d o = m->geometry.origin_px - Eigen::Vector2d(32, 24);
  EXPECT_NEAR(o.x() - std::round(o.x()), 0.0, 1e-9);
  EXPECT_NEAR(o.y() - std::round(o.y()), 0.0, 1e-9);
  int bad = 0;
  for (int y = 1; y < 47; ++y)
    for (int x = 1; x < 63; ++x)
      bad += m->image.at<uint8_t>(y + static_cast<int>(std::round(o.y())), x + static_cast<int>(std::round(o.x()))) != img.at<uint8_t>(y, x);
  EXPECT_EQ(bad, 0);
}

TEST(Mosaic, SyntheticSetCalibratedFromItsImagesRegistersWithinHalfAPixel) {
  SyntheticSetOptions so;
  SyntheticZoomSetting s;
  s.intrinsics = Intrinsics::SquarePixels(900.0, 330.0, 232.0);
  s.distortion = Distortion::Identity(DistortionModel::kPoly);
  s.distortion.coeffs[0] = -0.15;
  s.offsets_fov = GridOffsets(0.45, 0.45);
  so.settings = {s};
  so.noise_sigma = 2.0;
  so.seed = 7;
  auto set = RenderSyntheticSet(so);
  ASSERT_TRUE(set.has_value()) << set.error().message;
  ImageSelfCalOptions options;
  auto cal = SelfCalibrateFromImages(set->frames, options);
  ASSERT_TRUE(cal.has_value()) << cal.error().message;
  ASSERT_EQ(cal->bundle_frames.size(), set->frames.size());

  std::vector<MosaicFrame> estimated, truth;
  for (size_t b = 0; b < cal->bundle_frames.size(); ++b) {
    const int k = cal->bundle_frames[b];
    estimated.push_back({set->frames[k].grey, cal->bundle->intrinsics[0], cal->bundle->distortion[0], cal->bundle->frames[b].ref_from_cam});
    truth.push_back({set->frames[k].grey, set->truth[k].intrinsics, set->truth[k].distortion, set->truth[k].ref_from_cam});
  }
  auto mosaic = BuildMosaic(estimated);
  ASSERT_TRUE(mosaic.has_value()) << mosaic.error().message;
  // The same mosaic geometry with the true calibration: truth's reference is frame 0 at identity,
  // as is the estimate's gauge.
  double sum2 = 0.0;
  int n = 0;
  for (size_t k = 0; k < estimated.size(); ++k) {
    for (int i = 0; i < 8; ++i) {
      for (int j = 0; j < 6; ++j) {
        const Eigen::Vector2d p(640.0 * (i + 0.5) / 8, 480.0 * (j + 0.5) / 6);
        auto pe = MosaicPixelFromFramePixel(mosaic->geometry, estimated[k], p);
        auto pt = MosaicPixelFromFramePixel(mosaic->geometry, truth[k], p);
        ASSERT_TRUE(pe.has_value() && pt.has_value());
        sum2 += (*pe - *pt).squaredNorm();
        ++n;
      }
    }
  }
  const double rms = std::sqrt(sum2 / n);
  std::printf("mosaic %d x %d, registration RMS %.4f px over %d sample pixels\n", mosaic->geometry.width,
              mosaic->geometry.height, rms, n);
  EXPECT_LT(rms, 0.5);
  // Every frame contributes: the mosaic covers all 9 frames' area, overlaps averaged.
  double max_cov = 0.0;
  cv::minMaxLoc(mosaic->coverage, nullptr, &max_cov);
  EXPECT_GE(max_cov, 2.0);
  cv::imwrite(std::string(PTZCAL_BINARY_DIR) + "/mosaic_synthetic.png", mosaic->image);
}

}  // namespace
}  // namespace ptzcal::calib
