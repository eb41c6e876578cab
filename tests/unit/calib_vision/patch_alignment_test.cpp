#include "calib/vision/patch_alignment.h"

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include <cmath>
#include <functional>
#include <random>
#include <vector>

namespace ptzcal::calib::vision {
namespace {

// A float image whose pixel (row r, column c) holds f at its centre (c + 0.5, r + 0.5).
cv::Mat Sample(int width, int height, const std::function<double(double, double)>& f) {
  cv::Mat m(height, width, CV_32FC1);
  for (int r = 0; r < height; ++r)
    for (int c = 0; c < width; ++c) m.at<float>(r, c) = static_cast<float>(f(c + 0.5, r + 0.5));
  return m;
}

// Band-limited texture: a sum of sinusoids of at most max_cycles_per_px.
struct Texture {
  explicit Texture(uint64_t seed, double max_cycles_per_px = 0.15) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> freq(-max_cycles_per_px, max_cycles_per_px), phase(0.0, 2.0 * M_PI),
        amp(5.0, 20.0);
    for (int i = 0; i < 24; ++i) waves.push_back({2.0 * M_PI * freq(rng), 2.0 * M_PI * freq(rng), phase(rng), amp(rng)});
  }
  double operator()(double x, double y) const {
    double v = 128.0;
    for (const auto& w : waves) v += w[3] * std::sin(w[0] * x + w[1] * y + w[2]);
    return v;
  }
  std::vector<std::array<double, 4>> waves;
};

TEST(PatchAlignment, IntegerShiftWithGainAndBiasIsExact) {
  const Texture tex(7);
  const cv::Mat tmpl = Sample(64, 64, tex);
  // The target is the template moved by (5, -3) pixels, with gain 1.3 and bias -12: its samples
  // are the template's own, so the aligned residual is exactly zero.
  const cv::Mat target = Sample(64, 64, [&](double u, double v) { return 1.3 * tex(u - 5.0, v + 3.0) - 12.0; });
  const Eigen::Vector2d point(30.5, 31.5);
  const Eigen::Vector2d start = point + Eigen::Vector2d(5.0 + 0.45, -3.0 - 0.35);
  const PatchAlignment r = AlignPatch(tmpl, point, target, start, Eigen::Matrix2d::Identity());
  ASSERT_TRUE(r.ok);
  EXPECT_NEAR(r.position.x(), point.x() + 5.0, 1e-6);
  EXPECT_NEAR(r.position.y(), point.y() - 3.0, 1e-6);
  EXPECT_NEAR(r.gain, 1.3, 1e-6);
  EXPECT_NEAR(r.bias, -12.0, 1e-4);
  EXPECT_LT(r.rms, 1e-3);  // float images: the rounding of the samples
}

TEST(PatchAlignment, SubPixelShiftUnderAnAffineMapOfAQuadraticIsExact) {
  // Keys' cubic convolution reproduces quadratics exactly, so a quadratic image moved by any
  // sub-pixel amount under any affine map is aligned to the precision of the float samples.
  auto f = [](double x, double y) { return 0.05 * (x - 20) * (x - 20) + 0.03 * (y - 35) * (y - 35) + 0.02 * x * y; };
  const cv::Mat tmpl = Sample(64, 64, f);
  Eigen::Matrix2d a;
  a << 1.08, 0.05, -0.03, 0.94;
  const Eigen::Vector2d point(32.5, 30.5), truth(35.27, 28.61);
  const Eigen::Matrix2d a_inv = a.inverse();
  const cv::Mat target = Sample(64, 64, [&](double u, double v) {
    const Eigen::Vector2d x = point + a_inv * (Eigen::Vector2d(u, v) - truth);
    return 0.8 * f(x.x(), x.y()) + 7.0;
  });
  const PatchAlignment r = AlignPatch(tmpl, point, target, truth + Eigen::Vector2d(-0.6, 0.4), a);
  ASSERT_TRUE(r.ok);
  EXPECT_NEAR(r.position.x(), truth.x(), 1e-5);
  EXPECT_NEAR(r.position.y(), truth.y(), 1e-5);
  EXPECT_NEAR(r.gain, 0.8, 1e-6);
}

TEST(PatchAlignment, NoisyShiftsAreUnbiasedAndTheirCovarianceIsHonest) {
  // 400 patches of a band-limited texture, each moved by its own sub-pixel shift, sensor noise of
  // sigma 2 grey levels in both images (fixed seeds): the errors have mean ~0 and, divided by the
  // reported standard deviation, a spread ~1. The texture stays below 0.08 cycles per pixel, where
  // the cubic interpolation's own error (0.006 px at 0.15 cycles per pixel, which the noise
  // model does not hold) is well below the noise's.
  std::mt19937_64 rng(20261218);
  std::uniform_real_distribution<double> shift(-3.0, 3.0), jitter(-0.8, 0.8);
  std::normal_distribution<double> noise(0.0, 2.0);
  std::vector<double> zx, zy, ex, ey;
  for (int trial = 0; trial < 400; ++trial) {
    const Texture tex(1000 + trial, 0.08);
    const Eigen::Vector2d t(shift(rng), shift(rng));
    cv::Mat tmpl = Sample(48, 48, tex);
    cv::Mat target = Sample(48, 48, [&](double u, double v) { return tex(u - t.x(), v - t.y()); });
    for (cv::Mat* m : {&tmpl, &target})
      for (int r = 0; r < m->rows; ++r)
        for (int c = 0; c < m->cols; ++c) m->at<float>(r, c) += static_cast<float>(noise(rng));
    const Eigen::Vector2d point(24.5, 23.5);
    const PatchAlignment r =
        AlignPatch(tmpl, point, target, point + t + Eigen::Vector2d(jitter(rng), jitter(rng)), Eigen::Matrix2d::Identity());
    ASSERT_TRUE(r.ok) << trial;
    const Eigen::Vector2d e = r.position - (point + t);
    ex.push_back(e.x());
    ey.push_back(e.y());
    zx.push_back(e.x() / std::sqrt(r.covariance(0, 0)));
    zy.push_back(e.y() / std::sqrt(r.covariance(1, 1)));
  }
  auto mean = [](const std::vector<double>& v) {
    double m = 0.0;
    for (double x : v) m += x / static_cast<double>(v.size());
    return m;
  };
  auto sd = [&](const std::vector<double>& v) {
    const double m = mean(v);
    double s = 0.0;
    for (double x : v) s += (x - m) * (x - m);
    return std::sqrt(s / static_cast<double>(v.size() - 1));
  };
  // Means within 4 standard errors of 0; spreads of the ratio within 15% of 1 (the standard error
  // of an sd from 400 samples is 3.5%).
  EXPECT_LT(std::abs(mean(ex)), 4.0 * sd(ex) / 20.0);
  EXPECT_LT(std::abs(mean(ey)), 4.0 * sd(ey) / 20.0);
  EXPECT_GT(sd(zx), 0.85);
  EXPECT_LT(sd(zx), 1.15);
  EXPECT_GT(sd(zy), 0.85);
  EXPECT_LT(sd(zy), 1.15);
}

TEST(PatchAlignment, RefusesFlatPatchesAndPatchesOutsideTheImage) {
  const cv::Mat flat(40, 40, CV_8UC1, cv::Scalar(90));
  EXPECT_FALSE(AlignPatch(flat, {20.5, 20.5}, flat, {20.5, 20.5}, Eigen::Matrix2d::Identity()).ok);
  const Texture tex(3);
  const cv::Mat img = Sample(40, 40, tex);
  EXPECT_FALSE(AlignPatch(img, {3.5, 20.5}, img, {20.5, 20.5}, Eigen::Matrix2d::Identity()).ok);   // template
  EXPECT_FALSE(AlignPatch(img, {20.5, 20.5}, img, {37.0, 20.5}, Eigen::Matrix2d::Identity()).ok);  // target
  EXPECT_FALSE(AlignPatch(img, {20.5, 20.5}, cv::Mat(), {20.5, 20.5}, Eigen::Matrix2d::Identity()).ok);
  EXPECT_FALSE(AlignPatch(img, {20.5, 20.5}, img, {NAN, 20.5}, Eigen::Matrix2d::Identity()).ok);
  // Identical images from a start within reach: the alignment returns to the same point.
  const PatchAlignment same = AlignPatch(img, {20.5, 20.5}, img, {21.1, 20.2}, Eigen::Matrix2d::Identity());
  ASSERT_TRUE(same.ok);
  EXPECT_NEAR(same.position.x(), 20.5, 1e-6);
  EXPECT_NEAR(same.position.y(), 20.5, 1e-6);
}

}  // namespace
}  // namespace ptzcal::calib::vision
