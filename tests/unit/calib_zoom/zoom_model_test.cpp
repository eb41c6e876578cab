#include "calib/zoom/zoom_model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace ptzcal::calib {
namespace {

ZoomSetting Setting(double z, double f, double cx = 320.0) {
  ZoomSetting s;
  s.zoom_raw = z;
  s.intrinsics = {f, f, 0.0, cx, 240.0};
  s.distortion.model = DistortionModel::kPoly;
  s.distortion.coeffs = {-0.1 * (1.0 - z / 16384.0), 0.01, 0.0};
  s.stddev = {f * 0.001, f * 0.001, 0.0, 0.5, 0.5};
  return s;
}

TEST(MonotoneCubic, ExactAtKnotsAndOnLinearData) {
  auto c = MonotoneCubic::Fit({0, 1, 3, 7}, {1, 3, 7, 15});  // y = 2x + 1
  ASSERT_TRUE(c);
  for (double x = 0; x <= 7; x += 0.01) EXPECT_NEAR((*c)(x), 2 * x + 1, 1e-12);
}

// Monotone data give a monotone interpolant: a focal length never dips between two settings.
TEST(MonotoneCubic, PreservesMonotonicity) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> step(0.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<double> x{0}, y{0};
    for (int i = 0; i < 6; ++i) {
      x.push_back(x.back() + 0.1 + step(rng));
      // Steps of very different sizes, including flat ones, are what makes plain splines overshoot.
      y.push_back(y.back() + (step(rng) < 0.3 ? 0.0 : std::pow(step(rng), 4) * 10));
    }
    auto c = MonotoneCubic::Fit(x, y);
    ASSERT_TRUE(c);
    double prev = (*c)(x.front());
    for (double t = x.front(); t <= x.back(); t += 0.001) {
      const double v = (*c)(t);
      EXPECT_GE(v, prev - 1e-12) << "trial " << trial << " at " << t;
      prev = v;
    }
  }
}

TEST(MonotoneCubic, RejectsBadKnots) {
  EXPECT_FALSE(MonotoneCubic::Fit({}, {}));
  EXPECT_FALSE(MonotoneCubic::Fit({0, 0}, {1, 2}));
  EXPECT_FALSE(MonotoneCubic::Fit({0, 1}, {1, NAN}));
}

// The mock lens is geometric in focal length (log-linear in the raw position); the model fitted
// from four settings must answer in between to far better than the daemon's 2% target.
TEST(ZoomModel, InterpolatesAGeometricZoomLens) {
  auto focal = [](double z) { return 700.0 * std::pow(3.0, z / 16384.0); };
  std::vector<ZoomSetting> s;
  for (double z : {0.0, 5000.0, 11000.0, 16384.0}) s.push_back(Setting(z, focal(z)));
  auto m = ZoomModel::Fit(s);
  ASSERT_TRUE(m) << m.error().message;
  for (double z = 0; z <= 16384; z += 100) {
    const ZoomModelQuery q = m->At(z);
    EXPECT_NEAR(q.intrinsics.fx / focal(z), 1.0, 1e-12) << z;
    EXPECT_FALSE(q.extrapolated);
    EXPECT_NEAR(q.distortion.coeffs[0], -0.1 * (1.0 - z / 16384.0), 1e-12);
  }
  const ZoomModelQuery out = m->At(20000);
  EXPECT_TRUE(out.extrapolated);
  EXPECT_NEAR(out.intrinsics.fx, focal(16384), 1e-9);
}

TEST(ZoomModel, SingleSettingAnswersEverywhereAndMixedModelsAreRefused) {
  auto m = ZoomModel::Fit({Setting(100, 900)});
  ASSERT_TRUE(m);
  EXPECT_NEAR(m->At(0).intrinsics.fx, 900, 1e-12);
  EXPECT_TRUE(m->At(0).extrapolated);
  std::vector<ZoomSetting> s{Setting(0, 700), Setting(1000, 800)};
  s[1].distortion.model = DistortionModel::kNone;
  EXPECT_FALSE(ZoomModel::Fit(s));
  s = {Setting(0, 700), Setting(0, 800)};
  EXPECT_FALSE(ZoomModel::Fit(s));
}

}  // namespace
}  // namespace ptzcal::calib
