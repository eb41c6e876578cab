// Helpers shared by the front-end tests: one procedural scene per test process (building it takes
// about a second), frame pairs with known homographies, and error statistics.
#pragma once

#include <Eigen/Core>
#include <gtest/gtest.h>

#include <algorithm>
#include <optional>
#include <vector>

#include "calib/vision/features.h"
#include "calib/vision/frame_renderer.h"
#include "calib/vision/homography_fit.h"

namespace ptzcal::calib::vision::testing {

inline const FrameRenderer& SharedRenderer() {
  static const FrameRenderer* renderer = [] {
    SceneOptions so;
    so.seed = 17;
    auto r = FrameRenderer::Create(so);
    EXPECT_TRUE(r.has_value()) << r.error().ToString();
    return new FrameRenderer(std::move(*r));
  }();
  return *renderer;
}

inline FrameSpec DefaultSpec() {
  FrameSpec s;
  s.intrinsics = Intrinsics::SquarePixels(800.0, 327.0, 233.0);
  return s;
}

// DefaultSpec() and a second view of the shared scene at angles_b, with the features of both;
// nullopt (after a test failure) when rendering or detection fails.
struct ViewPair {
  RenderedFrame a, b;
  Features f0, f1;
};
inline std::optional<ViewPair> RenderViewPair(const PanTiltRoll& angles_b,
                                              DetectorType detector = DetectorType::kSift) {
  FrameSpec spec_a = DefaultSpec();
  FrameSpec spec_b = spec_a;
  spec_b.angles = angles_b;
  auto fa = SharedRenderer().Render(spec_a);
  auto fb = SharedRenderer().Render(spec_b);
  EXPECT_TRUE(fa && fb);
  if (!fa || !fb) return std::nullopt;
  FeatureOptions fo;
  fo.detector = detector;
  fo.max_features = 2000;
  auto f0 = DetectFeatures(fa->grey, fo);
  auto f1 = DetectFeatures(fb->grey, fo);
  EXPECT_TRUE(f0 && f1);
  if (!f0 || !f1) return std::nullopt;
  return ViewPair{std::move(*fa), std::move(*fb), std::move(*f0), std::move(*f1)};
}

inline double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// Largest distance between where h and the truth put the points of a grid over the image.
inline double MaxGridError(const Eigen::Matrix3d& h, const Eigen::Matrix3d& truth, const ImageSize& size) {
  double worst = 0.0;
  for (int i = 0; i <= 8; ++i)
    for (int j = 0; j <= 8; ++j) {
      const Eigen::Vector3d x(size.width * i / 8.0, size.height * j / 8.0, 1.0);
      const Eigen::Vector3d a = h * x;
      const Eigen::Vector3d b = truth * x;
      worst = std::max(worst, (a.hnormalized() - b.hnormalized()).norm());
    }
  return worst;
}

}  // namespace ptzcal::calib::vision::testing
