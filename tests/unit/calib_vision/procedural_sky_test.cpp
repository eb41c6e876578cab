// The procedural sky: detail at every focal length (the same feature density in a 1.7 deg field as
// in a 60 deg one, and frames that still register), a stable mean across zoom, nothing stored up
// front and a bounded cache, determinism across threads.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <thread>
#include <vector>

#include "calib/core/rotation.h"
#include "calib/vision/features.h"
#include "calib/vision/frame_renderer.h"
#include "calib/vision/procedural_sky.h"
#include "calib/vision/robust_homography.h"

namespace ptzcal::calib::vision {
namespace {

FrameSpec Spec(double focal, PanTiltRoll angles) {
  FrameSpec s;
  s.image_size = {640, 480};
  s.intrinsics = Intrinsics::SquarePixels(focal, 322.0, 238.0);
  s.angles = angles;
  s.noise_sigma = 1.0;
  s.noise_seed = 3;
  return s;
}

int CountFeatures(const cv::Mat& grey) {
  FeatureOptions fo;
  fo.max_features = 100000;
  auto f = DetectFeatures(grey, fo);
  EXPECT_TRUE(f);
  return f ? static_cast<int>(f->points.size()) : 0;
}

TEST(ProceduralSky, NothingIsStoredUntilAFrameIsRendered) {
  SceneOptions so;
  so.seed = 4;
  auto r = FrameRenderer::Create(so);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->SkyCacheBytes(), 0u);
  EXPECT_EQ(r->PanoramaWidth(), 4096);
  ASSERT_TRUE(r->Render(Spec(700.0, {10.0, 5.0, 0.0})));
  EXPECT_GT(r->SkyCacheBytes(), 0u);
  EXPECT_LE(r->SkyCacheBytes(), so.sky_cache_bytes);
}

TEST(ProceduralSky, CacheStaysWithinItsBoundAndFramesDoNotDependOnIt) {
  SceneOptions small;
  small.seed = 4;
  small.sky_cache_bytes = 1u << 20;
  SceneOptions large = small;
  large.sky_cache_bytes = 64u << 20;
  auto a = FrameRenderer::Create(small);
  auto b = FrameRenderer::Create(large);
  ASSERT_TRUE(a && b);
  for (double pan : {0.0, 60.0, 0.0}) {
    FrameSpec spec = Spec(900.0, {pan, -3.0, 0.0});
    spec.image_size = {320, 240};
    auto fa = a->Render(spec);
    auto fb = b->Render(spec);
    ASSERT_TRUE(fa && fb);
    EXPECT_EQ(cv::norm(fa->grey, fb->grey, cv::NORM_INF), 0.0) << pan;
    EXPECT_LE(a->SkyCacheBytes(), small.sky_cache_bytes);
  }
}

// A wide and a narrow view (about 55 and 1.7 deg across) carry features of the same density, and
// a small rotation at tele registers as well as one at wide.
TEST(ProceduralSky, DetailAtEveryFocalLength) {
  SceneOptions so;
  so.seed = 9;
  auto r = FrameRenderer::Create(so);
  ASSERT_TRUE(r);
  int wide = 0, tele = 0;
  for (double pan : {-60.0, 100.0}) {
    auto w = r->Render(Spec(610.0, {pan, 4.0, 0.0}));
    auto t = r->Render(Spec(21000.0, {pan, 4.0, 0.0}));
    ASSERT_TRUE(w && t);
    wide += CountFeatures(w->grey);
    tele += CountFeatures(t->grey);
  }
  EXPECT_GT(wide, 2 * 300);
  EXPECT_GT(tele, wide / 2) << "wide " << wide << ", tele " << tele;
  EXPECT_LT(tele, wide * 2) << "wide " << wide << ", tele " << tele;

  for (double focal : {610.0, 21000.0}) {
    const double step_deg = RadToDeg(160.0 / focal);  // a quarter of the frame
    auto a = r->Render(Spec(focal, {20.0, 2.0, 0.0}));
    auto b = r->Render(Spec(focal, {20.0 + step_deg, 2.0 + 0.5 * step_deg, 0.0}));
    ASSERT_TRUE(a && b);
    FeatureOptions fo;
    auto fa = DetectFeatures(a->grey, fo);
    auto fb = DetectFeatures(b->grey, fo);
    ASSERT_TRUE(fa && fb);
    auto matches = MatchFeatures(*fa, *fb, {});
    ASSERT_TRUE(matches);
    const Eigen::Matrix3d truth = InfiniteHomography(a->truth, b->truth);
    int inliers = 0;
    for (const Match& m : *matches) {
      const Eigen::Vector3d x(fa->points[m.index0].x(), fa->points[m.index0].y(), 1.0);
      if (((truth * x).hnormalized() - fb->points[m.index1]).norm() < 1.5) ++inliers;
    }
    EXPECT_GT(inliers, 150) << "focal " << focal;
  }
}

// Octaves finer than the texel are replaced by their mean (zero): the mean grey of a region does
// not drift with the zoom. The 1.7 deg field at the centre of a wide view against the tele view.
TEST(ProceduralSky, MeanBrightnessDoesNotDependOnTheZoom) {
  SceneOptions so;
  so.seed = 21;
  auto r = FrameRenderer::Create(so);
  ASSERT_TRUE(r);
  double sum_diff = 0.0, sum_sq = 0.0;
  const int n = 8;
  for (int i = 0; i < n; ++i) {
    const PanTiltRoll a{-150.0 + 37.0 * i, -10.0 + 3.0 * i, 0.0};
    auto wide = r->Render(Spec(700.0, a));
    auto tele = r->Render(Spec(21000.0, a));
    ASSERT_TRUE(wide && tele);
    // 640 px at 21000 px focal is 21 px at 700.
    const double m_wide = cv::mean(wide->grey(cv::Rect(322 - 11, 238 - 8, 21, 16)))[0];
    const double m_tele = cv::mean(tele->grey)[0];
    sum_diff += m_tele - m_wide;
    sum_sq += (m_tele - m_wide) * (m_tele - m_wide);
  }
  EXPECT_LT(std::abs(sum_diff / n), 6.0);
  EXPECT_LT(std::sqrt(sum_sq / n), 12.0);
}

TEST(ProceduralSky, SameSeedSameFramesFromAnyThread) {
  SceneOptions so;
  so.seed = 2;
  auto r = FrameRenderer::Create(so);
  ASSERT_TRUE(r);
  cv::Mat a, b;
  std::thread t1([&] { a = r->Render(Spec(3000.0, {5.0, 1.0, 0.0}))->grey; });
  std::thread t2([&] { b = r->Render(Spec(3000.0, {5.0, 1.0, 0.0}))->grey; });
  t1.join();
  t2.join();
  auto fresh = FrameRenderer::Create(so);
  ASSERT_TRUE(fresh);
  const cv::Mat c = fresh->Render(Spec(3000.0, {5.0, 1.0, 0.0}))->grey;
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(a, c, cv::NORM_INF), 0.0);
  SceneOptions other = so;
  other.seed = 3;
  EXPECT_GT(cv::norm(c, FrameRenderer::Create(other)->Render(Spec(3000.0, {5.0, 1.0, 0.0}))->grey, cv::NORM_L1), 0.0);
}

// A tile's texels are made a row at a time, octave by octave (vectorised); each must be the
// content Evaluate gives at the texel's centre direction (texel by texel over the octaves), bit
// for bit. Read back through the sampler at exact texel centres (footprint 2^l picks level
// kFinest - l with weight 0, the centre gives bilinear weights 0), on levels from coarse to
// finer than any test frame uses, apron rows and columns included (texels at tile borders).
TEST(ProceduralSky, TileTexelsAreTheContentAtTheirCentres) {
  const ProceduralSky sky(9);
  ProceduralSky::Sampler sampler(sky);
  constexpr int kFinest = ProceduralSky::kNumLevels - 1;
  std::mt19937 rng(5);
  int checked = 0;
  for (int level : {0, 3, 6, 8, 11, 14}) {
    const int width = ProceduralSky::kCoarsestWidth << level;
    const int height = width / 2;
    const double texel_rad = 2.0 * std::numbers::pi / width;
    std::uniform_int_distribution<int> col(0, width - 1), row(0, height - 1);
    for (int n = 0; n < 120; ++n) {
      int i = col(rng), j = row(rng);
      if (n % 3 == 0) i = (i / ProceduralSky::kTileSize) * ProceduralSky::kTileSize + (n % 2 ? 0 : ProceduralSky::kTileSize - 1);
      if (n % 5 == 0) j = n % 2 ? 0 : height - 1;
      const double lat = (j + 0.5) / height * std::numbers::pi - 0.5 * std::numbers::pi;
      const double lon = (i + 0.5) / width * 2.0 * std::numbers::pi - std::numbers::pi;
      const float expected =
          sky.Evaluate(std::cos(lat) * std::sin(lon), std::sin(lat), std::cos(lat) * std::cos(lon), texel_rad);
      const double scale = std::ldexp(1.0, kFinest - level);
      const float got = sampler.Sample((i + 0.5) * scale, (j + 0.5) * scale, scale);
      ASSERT_EQ(got, expected) << "level " << level << " texel " << i << ", " << j;
      ++checked;
    }
  }
  EXPECT_EQ(checked, 720);
}

// SampleRow (the renderer's path) equals Sample point by point, bit for bit, for footprints
// below one texel, on every level and between levels, at the seam and the poles.
TEST(ProceduralSky, SampleRowEqualsSample) {
  const ProceduralSky sky(2);
  ProceduralSky::Sampler by_row(sky), by_point(sky);
  std::mt19937 rng(3);
  const double w = ProceduralSky::FinestWidth();
  std::uniform_real_distribution<double> x(0.0, w), y(0.0, 0.5 * w), offset(-40.0, 40.0);
  std::uniform_real_distribution<double> lod(-1.0, ProceduralSky::kNumLevels + 1.0);
  // Clusters of points (a frame's row is one; a scattered set would make a tile per point on the
  // fine levels), among them one across the seam and one at each pole.
  constexpr int kClusters = 16, kPerCluster = 250, kN = kClusters * kPerCluster;
  std::vector<double> xs(kN), ys(kN), fps(kN);
  for (int c = 0; c < kClusters; ++c) {
    const double cx = c == 0 ? 0.0 : x(rng);
    const double cy = c == 1 ? 0.0 : c == 2 ? 0.5 * w : y(rng);
    for (int n = 0; n < kPerCluster; ++n) {
      const size_t k = static_cast<size_t>(c * kPerCluster + n);
      xs[k] = std::fmod(cx + offset(rng) + w, w);
      ys[k] = std::clamp(cy + offset(rng), 0.0, std::nextafter(0.5 * w, 0.0));
      fps[k] = std::exp2(lod(rng));
    }
  }
  std::vector<float> row(kN);
  by_row.SampleRow(kN, xs.data(), ys.data(), fps.data(), row.data());
  for (int i = 0; i < kN; ++i) {
    const size_t k = static_cast<size_t>(i);
    ASSERT_EQ(row[k], by_point.Sample(xs[k], ys[k], fps[k])) << i;
  }
}

}  // namespace
}  // namespace ptzcal::calib::vision
