#include "calib/vision/frame_renderer.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "calib/vision/features.h"
#include "calib/vision/homography_fit.h"
#include "calib/vision/undistort.h"

namespace ptzcal::calib::vision {
namespace {

constexpr double kPi = std::numbers::pi;

// A smooth periodic panorama known in closed form, so the value a pixel must show follows from
// its ray alone: I(lon, lat) = 128 + 70 sin(3 lon) cos(2 lat) + 30 cos(5 lon + 3 lat).
double AnalyticPanorama(double lon, double lat) {
  return 128.0 + 70.0 * std::sin(3.0 * lon) * std::cos(2.0 * lat) + 30.0 * std::cos(5.0 * lon + 3.0 * lat);
}

// Stored as float texels would lose nothing, but the renderer takes 8-bit images; the texels are
// rounded, so the comparison below allows for the rounding (at most 0.5 grey level per texel).
cv::Mat MakeAnalyticTexture(int width) {
  const int height = width / 2;
  cv::Mat tex(height, width, CV_8U);
  for (int r = 0; r < height; ++r)
    for (int c = 0; c < width; ++c) {
      const double lon = (c + 0.5) / width * 2.0 * kPi - kPi;
      const double lat = (r + 0.5) / height * kPi - 0.5 * kPi;
      tex.at<uint8_t>(r, c) = cv::saturate_cast<uint8_t>(AnalyticPanorama(lon, lat));
    }
  return tex;
}

// The test's own inverse of the distortion: bisection on r f(r) = rd (the library uses a table
// and Newton).
double UndistortRadiusByBisection(const Distortion& d, double rd) {
  double lo = 0.0, hi = 4.0 * rd + 1e-9;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    const double g = mid * RadialFactor(d.model, d.coeffs.data(), mid, d.r2);
    (g < rd ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

Eigen::Vector3d ExpectedRay(const FrameSpec& spec, double u, double v) {
  const Intrinsics& k = spec.intrinsics;
  const double yd = (v - k.cy) / k.fy;
  const double xd = (u - k.cx - k.skew * yd) / k.fx;
  const double rd = std::hypot(xd, yd);
  double scale = 1.0;
  if (spec.distortion.model != DistortionModel::kNone && rd > 0.0)
    scale = UndistortRadiusByBisection(spec.distortion, rd) / rd;
  return OrientationFromPanTiltRollDeg(spec.angles) * Eigen::Vector3d(xd * scale, yd * scale, 1.0);
}

double ExpectedValue(const Eigen::Vector3d& d) {
  return AnalyticPanorama(std::atan2(d.x(), d.z()), std::asin(d.y() / d.norm()));
}

struct AnalyticCase {
  const char* name;
  FrameSpec spec;
};

FrameSpec AnalyticSpec(PanTiltRoll angles, Intrinsics k, Distortion d, int supersample) {
  FrameSpec s;
  s.image_size = {160, 120};
  s.intrinsics = k;
  s.distortion = d;
  s.angles = angles;
  s.supersample = supersample;
  s.keep_radiance = true;
  return s;
}

class VisionRendererAnalytic : public ::testing::TestWithParam<AnalyticCase> {};

// Every pixel shows the panorama at the ray of its centre (supersampling averages a smooth
// function symmetrically about the centre). A half-pixel convention slip or a wrong rotation or
// distortion direction moves the value by the gradient (about 1 grey level per pixel here), far
// above the tolerance, which covers texel rounding (0.5) and interpolation of the smooth field.
TEST_P(VisionRendererAnalytic, PixelsShowThePanoramaAtTheirRays) {
  SceneOptions so;
  so.panorama = MakeAnalyticTexture(2048);
  auto renderer = FrameRenderer::Create(so);
  ASSERT_TRUE(renderer.has_value()) << renderer.error().ToString();
  const FrameSpec& spec = GetParam().spec;
  auto frame = renderer->Render(spec);
  ASSERT_TRUE(frame.has_value()) << frame.error().ToString();
  ASSERT_EQ(frame->radiance.type(), CV_32F);
  double worst = 0.0;
  double sum_signed = 0.0;
  for (int r = 0; r < spec.image_size.height; ++r)
    for (int c = 0; c < spec.image_size.width; ++c) {
      const double expected = ExpectedValue(ExpectedRay(spec, c + 0.5, r + 0.5));
      const double err = frame->radiance.at<float>(r, c) - expected;
      worst = std::max(worst, std::abs(err));
      sum_signed += err;
    }
  EXPECT_LT(worst, 0.6);
  // Texel rounding has zero mean: a systematic offset would be a sampling bias.
  EXPECT_LT(std::abs(sum_signed / (spec.image_size.width * spec.image_size.height)), 0.05);
}

Distortion PolyK1(double k1) {
  Distortion d;
  d.model = DistortionModel::kPoly;
  d.coeffs = {k1, 0.0, 0.0};
  return d;
}

INSTANTIATE_TEST_SUITE_P(
    Cases, VisionRendererAnalytic,
    ::testing::Values(
        AnalyticCase{"centre", AnalyticSpec({0, 0, 0}, Intrinsics::SquarePixels(150, 80, 60), {}, 1)},
        AnalyticCase{"pan_tilt_roll", AnalyticSpec({37, -21, 12}, Intrinsics::SquarePixels(150, 83, 57), {}, 1)},
        AnalyticCase{"across_seam", AnalyticSpec({178, 10, 0}, Intrinsics::SquarePixels(150, 80, 60), {}, 1)},
        AnalyticCase{"skew_aspect", AnalyticSpec({-15, 5, 0}, Intrinsics{160, 140, 3.0, 75, 66}, {}, 1)},
        AnalyticCase{"barrel", AnalyticSpec({20, 8, 0}, Intrinsics::SquarePixels(180, 84, 58), PolyK1(-0.25), 1)},
        AnalyticCase{"pincushion_ss3", AnalyticSpec({-30, -12, 5}, Intrinsics::SquarePixels(150, 80, 60), PolyK1(0.1), 3)}),
    [](const auto& info) { return std::string(info.param.name); });

// One procedural scene shared by the image-based tests (building it takes about a second).
class VisionRendererScene : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    SceneOptions so;
    so.seed = 5;
    auto r = FrameRenderer::Create(so);
    ASSERT_TRUE(r.has_value()) << r.error().ToString();
    renderer_ = new FrameRenderer(std::move(*r));
  }
  static void TearDownTestSuite() {
    delete renderer_;
    renderer_ = nullptr;
  }
  static FrameRenderer* renderer_;
};
FrameRenderer* VisionRendererScene::renderer_ = nullptr;

std::vector<double> TransferErrors(const Eigen::Matrix3d& h, const std::vector<Eigen::Vector4d>& rows) {
  std::vector<double> e;
  for (const auto& r : rows) e.push_back(TransferError(h, r));
  return e;
}

double Median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

std::vector<Eigen::Vector4d> MatchSift(const cv::Mat& a, const cv::Mat& b) {
  FeatureOptions fo;
  auto f0 = DetectFeatures(a, fo);
  auto f1 = DetectFeatures(b, fo);
  EXPECT_TRUE(f0 && f1);
  auto m = MatchFeatures(*f0, *f1, {});
  EXPECT_TRUE(m.has_value());
  return MatchRows(*f0, *f1, *m);
}

// Keeps the matches within 2 px of h (mismatches are not what this test is about); the median
// of the rest is the renderer's geometric accuracy as SIFT sees it.
double MedianOfGoodMatches(const Eigen::Matrix3d& h, const std::vector<Eigen::Vector4d>& rows, int* count) {
  std::vector<double> good;
  for (double e : TransferErrors(h, rows))
    if (e < 2.0) good.push_back(e);
  *count = static_cast<int>(good.size());
  return good.empty() ? 1e9 : Median(good);
}

TEST_F(VisionRendererScene, MatchedFeaturesObeyTheGroundTruthHomography) {
  FrameSpec a;
  a.intrinsics = Intrinsics::SquarePixels(820.0, 331.0, 236.0);
  FrameSpec b = a;
  b.frame_index = 1;
  b.angles = {9.0, -4.0, 1.0};
  auto fa = renderer_->Render(a);
  auto fb = renderer_->Render(b);
  ASSERT_TRUE(fa && fb);
  const auto rows = MatchSift(fa->grey, fb->grey);
  int good = 0;
  const double median = MedianOfGoodMatches(InfiniteHomography(fa->truth, fb->truth), rows, &good);
  EXPECT_GT(good, 300);
  EXPECT_GT(good, 0.9 * static_cast<double>(rows.size()));
  EXPECT_LT(median, 0.1);
}

TEST_F(VisionRendererScene, MatchedFeaturesObeyTheHomographyAfterUndistortion) {
  FrameSpec a;
  a.intrinsics = Intrinsics::SquarePixels(700.0, 314.0, 248.0);
  a.distortion = PolyK1(-0.28);
  FrameSpec b = a;
  b.frame_index = 1;
  b.angles = {-10.0, 6.0, 0.0};
  auto fa = renderer_->Render(a);
  auto fb = renderer_->Render(b);
  ASSERT_TRUE(fa && fb);
  const auto rows = MatchSift(fa->grey, fb->grey);
  std::vector<Eigen::Vector2d> p0, p1;
  for (const auto& r : rows) {
    p0.emplace_back(r(0), r(1));
    p1.emplace_back(r(2), r(3));
  }
  const double rmax = MaxNormalizedRadius(a.intrinsics, a.image_size);
  auto u0 = UndistortPixels(a.intrinsics, a.distortion, p0, rmax);
  auto u1 = UndistortPixels(b.intrinsics, b.distortion, p1, rmax);
  ASSERT_TRUE(u0 && u1);
  std::vector<Eigen::Vector4d> undistorted;
  for (size_t i = 0; i < rows.size(); ++i)
    undistorted.emplace_back((*u0)[i].x(), (*u0)[i].y(), (*u1)[i].x(), (*u1)[i].y());
  const Eigen::Matrix3d h = InfiniteHomography(fa->truth, fb->truth);
  int good = 0;
  EXPECT_LT(MedianOfGoodMatches(h, undistorted, &good), 0.1);
  EXPECT_GT(good, 300);
  // Without undistortion the same matches miss the homography by pixels: the distortion is real.
  int raw_good = 0;
  std::vector<double> raw = TransferErrors(h, rows);
  EXPECT_GT(Median(raw), 1.0);
  (void)raw_good;
}

TEST_F(VisionRendererScene, DeterministicForASeed) {
  FrameSpec s;
  s.angles = {3.0, 2.0, 0.0};
  s.noise_sigma = 2.0;
  s.noise_seed = 9;
  auto a = renderer_->Render(s);
  auto b = renderer_->Render(s);
  ASSERT_TRUE(a && b);
  EXPECT_EQ(cv::norm(a->grey, b->grey, cv::NORM_INF), 0.0);
  s.noise_seed = 10;
  auto c = renderer_->Render(s);
  ASSERT_TRUE(c.has_value());
  EXPECT_GT(cv::norm(a->grey, c->grey, cv::NORM_L1), 0.0);

  SceneOptions so;
  so.seed = 5;
  so.panorama_width = 1024;
  SceneOptions other = so;
  other.seed = 6;
  auto r1 = FrameRenderer::Create(so);
  auto r2 = FrameRenderer::Create(so);
  auto r3 = FrameRenderer::Create(other);
  ASSERT_TRUE(r1 && r2 && r3);
  FrameSpec t;
  t.intrinsics = Intrinsics::SquarePixels(200.0, 320.0, 240.0);
  EXPECT_EQ(cv::norm(r1->Render(t)->grey, r2->Render(t)->grey, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(r1->Render(t)->grey, r3->Render(t)->grey, cv::NORM_L1), 0.0);
}

// Sensor noise is Gaussian with the requested sigma: the difference between the 8-bit frame and
// the noise-free radiance has variance sigma^2 + 1/12 (rounding), zero mean.
TEST_F(VisionRendererScene, SensorNoiseHasTheRequestedSigma) {
  FrameSpec s;
  s.angles = {-20.0, 5.0, 0.0};
  s.noise_sigma = 2.0;
  s.keep_radiance = true;
  auto f = renderer_->Render(s);
  ASSERT_TRUE(f.has_value());
  double sum = 0.0, sum_sq = 0.0;
  long n = 0;
  for (int r = 0; r < f->grey.rows; ++r)
    for (int c = 0; c < f->grey.cols; ++c) {
      const double rad = f->radiance.at<float>(r, c);
      if (rad < 12.0 || rad > 243.0) continue;  // clipping would shrink the spread
      const double d = f->grey.at<uint8_t>(r, c) - rad;
      sum += d;
      sum_sq += d * d;
      ++n;
    }
  ASSERT_GT(n, 200000);
  const double mean = sum / n;
  const double sd = std::sqrt(sum_sq / n - mean * mean);
  // n > 2e5: the standard error of the sd is about 2 / sqrt(2 n) < 0.004.
  EXPECT_NEAR(sd, std::sqrt(4.0 + 1.0 / 12.0), 0.02);
  EXPECT_NEAR(mean, 0.0, 0.02);
}

TEST_F(VisionRendererScene, JpegCompressionChangesTheFrameSlightly) {
  FrameSpec s;
  auto plain = renderer_->Render(s);
  s.jpeg_quality = 85;
  auto jpeg = renderer_->Render(s);
  ASSERT_TRUE(plain && jpeg);
  ASSERT_EQ(jpeg->grey.type(), CV_8UC1);
  const double mean_abs = cv::norm(plain->grey, jpeg->grey, cv::NORM_L1) / plain->grey.total();
  EXPECT_GT(mean_abs, 0.2);
  EXPECT_LT(mean_abs, 4.0);
}

TEST_F(VisionRendererScene, RejectsBadSpecs) {
  FrameSpec s;
  s.supersample = 0;
  EXPECT_EQ(renderer_->Render(s).error().code, Errc::kInvalidArgument);
  s = FrameSpec{};
  s.intrinsics.fx = 0.0;
  EXPECT_EQ(renderer_->Render(s).error().code, Errc::kInvalidArgument);
  s = FrameSpec{};
  s.angles.pan_deg = std::nan("");
  EXPECT_EQ(renderer_->Render(s).error().code, Errc::kNonFinite);
  s = FrameSpec{};
  s.intrinsics = Intrinsics::SquarePixels(300.0, 320.0, 240.0);
  s.distortion = PolyK1(-1.5);  // folds over inside the image
  EXPECT_EQ(renderer_->Render(s).error().code, Errc::kNotInvertible);
  s = FrameSpec{};
  s.jpeg_quality = 101;
  EXPECT_EQ(renderer_->Render(s).error().code, Errc::kInvalidArgument);
}

TEST(VisionRendererCreate, RejectsBadScenes) {
  SceneOptions so;
  so.panorama_width = 1000;  // not a multiple of 64
  EXPECT_EQ(FrameRenderer::Create(so).error().code, Errc::kInvalidArgument);
  so = SceneOptions{};
  so.panorama_width = 512;
  so.planes.push_back(TexturedPlane{});
  so.planes[0].axis_v = Eigen::Vector3d(1.0, 1.0, 0.0);
  EXPECT_EQ(FrameRenderer::Create(so).error().code, Errc::kInvalidArgument);
  so.planes.clear();
  so.movers.push_back(MovingObject{});
  so.movers[0].radius_rad = 2.0;
  EXPECT_EQ(FrameRenderer::Create(so).error().code, Errc::kInvalidArgument);
  so.movers[0].radius_rad = std::nan("");
  EXPECT_EQ(FrameRenderer::Create(so).error().code, Errc::kNonFinite);
  so = SceneOptions{};
  so.panorama = cv::Mat(100, 200, CV_32F, cv::Scalar(1.0));
  EXPECT_EQ(FrameRenderer::Create(so).error().code, Errc::kInvalidArgument);
}

// A mover's disc moves between frame indices, is reported in the mask, and hides the panorama
// only where the mask says.
TEST(VisionRendererMovers, MoveWithTheFrameIndex) {
  SceneOptions so;
  so.panorama_width = 1024;
  MovingObject m;
  m.direction = Eigen::Vector3d(0.0, 0.0, 1.0);
  m.angular_velocity_rad = Eigen::Vector3d(0.0, 0.01, 0.0);  // 0.57 deg per frame to the right
  m.radius_rad = 0.08;
  so.movers.push_back(m);
  auto r = FrameRenderer::Create(so);
  ASSERT_TRUE(r.has_value());
  FrameSpec s;
  s.intrinsics = Intrinsics::SquarePixels(800.0, 320.0, 240.0);
  auto f0 = r->Render(s);
  s.frame_index = 5;
  auto f5 = r->Render(s);
  ASSERT_TRUE(f0 && f5);
  // The disc subtends 2 * 800 * tan(0.08) = 128 px: pi 64^2 / (640 * 480) = 4.2% of the frame.
  EXPECT_NEAR(f0->truth.mover_fraction, kPi * std::pow(800.0 * std::tan(0.08), 2) / (640.0 * 480.0), 0.003);
  const cv::Moments m0 = cv::moments(f0->mover_mask, true);
  const cv::Moments m5 = cv::moments(f5->mover_mask, true);
  const double x0 = m0.m10 / m0.m00;
  const double x5 = m5.m10 / m5.m00;
  // Centre at 320 in frame 0 (pixel centres at +0.5 in the mask's index space: 319.5).
  EXPECT_NEAR(x0, 319.5, 0.5);
  EXPECT_NEAR(x5 - x0, 800.0 * std::tan(0.05), 0.5);
  // Outside both discs the two frames are identical (the panorama does not move).
  cv::Mat either;
  cv::bitwise_or(f0->mover_mask, f5->mover_mask, either);
  cv::Mat diff;
  cv::absdiff(f0->grey, f5->grey, diff);
  diff.setTo(0, either);
  EXPECT_EQ(cv::norm(diff, cv::NORM_INF), 0.0);
}

// Rows rendered in bands on several threads give the frame one band gives, bit for bit, with
// every kind of surface in view (panorama, a plane at depth, a mover, the flat sky) and
// distortion, and the same ground truth.
TEST(VisionRendererBands, TheFrameDoesNotDependOnTheNumberOfThreads) {
  SceneOptions so;
  so.panorama_width = 1024;
  MovingObject m;
  m.direction = Eigen::Vector3d(-0.1, 0.05, 1.0);
  m.radius_rad = 0.06;
  so.movers.push_back(m);
  TexturedPlane plane;
  plane.centre_m = Eigen::Vector3d(0.3, 0.2, 3.0);
  plane.half_width_m = 0.4;
  plane.half_height_m = 0.3;
  so.planes.push_back(plane);
  so.flat_sky.enabled = true;
  so.flat_sky.horizon_elevation_deg = 8.0;
  auto r = FrameRenderer::Create(so);
  ASSERT_TRUE(r.has_value()) << r.error().message;
  FrameSpec spec;
  spec.image_size = {320, 203};  // rows that do not split evenly
  spec.intrinsics = Intrinsics::SquarePixels(300.0, 161.0, 99.0);
  spec.distortion = Distortion::Identity(DistortionModel::kPoly);
  spec.distortion.coeffs[0] = -0.1;
  spec.angles = {3.0, -2.0, 0.5};
  spec.centre_offset_m = Eigen::Vector3d(0.02, 0.0, 0.03);
  spec.noise_sigma = 1.0;
  spec.noise_seed = 3;
  spec.keep_radiance = true;
  spec.threads = 1;
  auto one = r->Render(spec);
  ASSERT_TRUE(one.has_value()) << one.error().message;
  EXPECT_GT(one->truth.mover_fraction, 0.005);
  EXPECT_GT(one->truth.plane_fraction, 0.005);
  EXPECT_GT(one->truth.sky_fraction, 0.005);
  for (int threads : {2, 3, 6}) {
    spec.threads = threads;
    auto many = r->Render(spec);
    ASSERT_TRUE(many.has_value()) << many.error().message;
    EXPECT_EQ(cv::norm(one->radiance, many->radiance, cv::NORM_INF), 0.0) << threads;
    EXPECT_EQ(cv::norm(one->grey, many->grey, cv::NORM_INF), 0.0) << threads;
    EXPECT_EQ(cv::norm(one->mover_mask, many->mover_mask, cv::NORM_INF), 0.0) << threads;
    EXPECT_EQ(one->truth.mover_fraction, many->truth.mover_fraction) << threads;
    EXPECT_EQ(one->truth.plane_fraction, many->truth.plane_fraction) << threads;
    EXPECT_EQ(one->truth.sky_fraction, many->truth.sky_fraction) << threads;
  }
  spec.threads = -1;
  EXPECT_FALSE(r->Render(spec).has_value());
}

// Planes at finite depth: with the camera centre on the rotation axes they obey the infinite
// homography like the panorama; with an offset centre they show parallax, and obey the
// homography their plane induces instead.
TEST(VisionRendererPlanes, OffsetCentreProducesParallax) {
  SceneOptions so;
  so.panorama_width = 2048;
  TexturedPlane plane;
  plane.centre_m = Eigen::Vector3d(0.1, 0.0, 2.0);
  plane.axis_u = Eigen::Vector3d(1.0, 0.0, 0.0);
  plane.axis_v = Eigen::Vector3d(0.0, 1.0, 0.0);
  plane.half_width_m = 0.6;
  plane.half_height_m = 0.45;
  so.planes.push_back(plane);
  auto renderer = FrameRenderer::Create(so);
  ASSERT_TRUE(renderer.has_value());

  for (const double offset_z : {0.0, 0.15}) {
    FrameSpec a;
    a.intrinsics = Intrinsics::SquarePixels(600.0, 320.0, 240.0);
    a.centre_offset_m = Eigen::Vector3d(0.0, 0.0, offset_z);
    FrameSpec b = a;
    b.angles = {6.0, 2.0, 0.0};
    auto fa = renderer->Render(a);
    auto fb = renderer->Render(b);
    ASSERT_TRUE(fa && fb);
    ASSERT_GT(fa->truth.plane_fraction, 0.3);
    // The plane-induced homography from the ground truth: rays of frame a meet the plane,
    // the points are projected into frame b.
    const Eigen::Vector3d n = plane.axis_u.cross(plane.axis_v);
    auto project = [&](const FrameGroundTruth& t, const Eigen::Vector3d& x) {
      return Eigen::Vector2d((t.intrinsics.K() * t.ref_from_cam.transpose() * (x - t.centre_in_ref_m)).hnormalized());
    };
    auto on_plane = [&](const Eigen::Vector2d& px, Eigen::Vector3d* x) {
      const Eigen::Vector3d d = fa->truth.ref_from_cam * fa->truth.intrinsics.K().inverse() * px.homogeneous();
      const double t = n.dot(plane.centre_m - fa->truth.centre_in_ref_m) / n.dot(d);
      *x = fa->truth.centre_in_ref_m + t * d;
      const Eigen::Vector3d rel = *x - plane.centre_m;
      return std::abs(rel.dot(plane.axis_u)) < plane.half_width_m - 0.05 &&
             std::abs(rel.dot(plane.axis_v)) < plane.half_height_m - 0.05;
    };
    std::vector<Eigen::Vector4d> grid;
    for (double u = 100; u <= 540; u += 110)
      for (double v = 100; v <= 380; v += 70) {
        Eigen::Vector3d x;
        on_plane({u, v}, &x);
        const Eigen::Vector2d pb = project(fb->truth, x);
        grid.emplace_back(u, v, pb.x(), pb.y());
      }
    auto h_plane = FitHomography(grid);
    ASSERT_TRUE(h_plane.has_value());
    const Eigen::Matrix3d h_inf = InfiniteHomography(fa->truth, fb->truth);

    std::vector<Eigen::Vector4d> plane_rows;
    for (const auto& row : MatchSift(fa->grey, fb->grey)) {
      Eigen::Vector3d x;
      if (on_plane(row.head<2>(), &x)) plane_rows.push_back(row);
    }
    ASSERT_GT(plane_rows.size(), 100u);
    int good = 0;
    EXPECT_LT(MedianOfGoodMatches(*h_plane, plane_rows, &good), 0.1) << "offset " << offset_z;
    EXPECT_GT(good, 0.8 * static_cast<double>(plane_rows.size()));
    const double median_inf = Median(TransferErrors(h_inf, plane_rows));
    if (offset_z == 0.0) {
      EXPECT_LT(median_inf, 0.1);
    } else {
      // A 0.15 m offset and a 6 deg pan move the centre by 1.6 cm sideways: about 5 px at 2 m.
      EXPECT_GT(median_inf, 2.0);
    }
  }
}

}  // namespace
}  // namespace ptzcal::calib::vision

namespace ptzcal::calib::vision {
namespace {

// Exposure and vignetting act in linear light on the scene's grey: +1 EV doubles (g / 255)^2.2
// (clipping at white), and the vignetting factor is 1 - v (r / r_max)^2 from the principal point.
TEST(VisionRendererExposure, ExposureAndVignettingFollowTheirLinearLightModel) {
  SceneOptions so;
  so.panorama_width = 1024;
  auto r = FrameRenderer::Create(so);
  ASSERT_TRUE(r.has_value());
  FrameSpec s;
  s.image_size = {200, 150};
  s.intrinsics = Intrinsics::SquarePixels(300.0, 90.0, 80.0);
  s.keep_radiance = true;
  auto base = r->Render(s);
  s.exposure_ev = 1.0;
  s.vignetting = 0.4;
  auto bright = r->Render(s);
  ASSERT_TRUE(base && bright);
  EXPECT_EQ(bright->truth.exposure_ev, 1.0);
  double worst = 0.0;
  int clipped = 0;
  // The farthest corner from (90, 80) is the top right one.
  const double r_max2 = std::pow(200.0 - 90.0, 2) + std::pow(80.0, 2);
  for (int y = 0; y < 150; ++y)
    for (int x = 0; x < 200; ++x) {
      const double g = base->radiance.at<float>(y, x);
      const double v = 1.0 - 0.4 * (std::pow(x + 0.5 - 90.0, 2) + std::pow(y + 0.5 - 80.0, 2)) / r_max2;
      const double want = 255.0 * std::pow(std::min(1.0, std::pow(g / 255.0, 2.2) * 2.0 * v), 1.0 / 2.2);
      worst = std::max(worst, std::abs(bright->radiance.at<float>(y, x) - want));
      clipped += want >= 255.0;
    }
  EXPECT_LT(worst, 1e-3);
  // The model is what is checked above; this says the test exercised clipping and darkening.
  EXPECT_GT(clipped, 0);
  // At the far corner the vignetting takes 40% of the light (at 0 EV): 0.6^(1/2.2) of the grey.
  s.exposure_ev = 0.0;
  auto vignetted = r->Render(s);
  ASSERT_TRUE(vignetted);
  const double g = base->radiance.at<float>(149, 199);
  const double rr = (std::pow(199.5 - 90.0, 2) + std::pow(149.5 - 80.0, 2)) / r_max2;
  EXPECT_NEAR(vignetted->radiance.at<float>(149, 199), g * std::pow(1.0 - 0.4 * rr, 1.0 / 2.2), 1e-3);
  s.vignetting = 1.0;
  EXPECT_EQ(r->Render(s).error().code, Errc::kInvalidArgument);
  s.vignetting = 0.0;
  s.exposure_ev = 11.0;
  EXPECT_EQ(r->Render(s).error().code, Errc::kInvalidArgument);
}

// The flat sky: above the horizon a smooth gradient (no texture at all), below it the panorama
// unchanged; the fraction is reported.
TEST(VisionRendererFlatSky, AboveTheHorizonIsTexturelessAndBelowUnchanged) {
  SceneOptions so;
  so.panorama_width = 1024;
  auto plain = FrameRenderer::Create(so);
  so.flat_sky.enabled = true;
  so.flat_sky.horizon_elevation_deg = 0.0;
  auto sky = FrameRenderer::Create(so);
  ASSERT_TRUE(plain && sky);
  FrameSpec s;
  s.image_size = {240, 180};
  s.intrinsics = Intrinsics::SquarePixels(400.0, 120.0, 90.0);  // horizon at row 90 for tilt 0
  auto a = plain->Render(s);
  auto b = sky->Render(s);
  ASSERT_TRUE(a && b);
  EXPECT_NEAR(b->truth.sky_fraction, 0.5, 0.01);
  EXPECT_EQ(a->truth.sky_fraction, 0.0);
  // Rows well below the horizon are identical; rows well above have no texture: neighbouring
  // pixels differ by at most the gradient's step (1 grey level with rounding).
  EXPECT_EQ(cv::norm(a->grey.rowRange(95, 180), b->grey.rowRange(95, 180), cv::NORM_INF), 0.0);
  cv::Mat top = b->grey.rowRange(0, 85);
  cv::Mat dx;
  cv::absdiff(top.colRange(1, top.cols), top.colRange(0, top.cols - 1), dx);
  EXPECT_LE(cv::norm(dx, cv::NORM_INF), 1.0);
  EXPECT_GT(cv::norm(a->grey.rowRange(0, 85), top, cv::NORM_INF), 10.0);
  so.flat_sky.horizon_elevation_deg = 95.0;
  EXPECT_EQ(FrameRenderer::Create(so).error().code, Errc::kInvalidArgument);
}

}  // namespace
}  // namespace ptzcal::calib::vision
