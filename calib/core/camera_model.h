// Pinhole camera intrinsics (Hartley "Self-calibration of stationary cameras", Section 2:
// K = [fx s cx; 0 fy cy; 0 0 1], called k_u, s, p_u, k_v, p_v there) and the constraints that the
// self-calibration methods may impose on them.
//
// Pixel coordinates have their origin at the top-left pixel corner; the image centre of a
// width x height image is (width/2, height/2), the principal point assumed by methods that fix it.
#pragma once

#include <Eigen/Core>
#include <cmath>

namespace ptzcal::calib {

struct ImageSize {
  int width = 0;
  int height = 0;
  Eigen::Vector2d Centre() const { return {0.5 * width, 0.5 * height}; }
};

// Parameter order, wherever intrinsics are packed into an array (Ceres blocks, files):
// [fx, fy, skew, cx, cy].
struct Intrinsics {
  double fx = 0.0;
  double fy = 0.0;
  double skew = 0.0;
  double cx = 0.0;
  double cy = 0.0;

  static constexpr int kNumParams = 5;

  Eigen::Matrix3d K() const {
    Eigen::Matrix3d k;
    k << fx, skew, cx, 0.0, fy, cy, 0.0, 0.0, 1.0;
    return k;
  }

  // Reads an upper-triangular K, normalised so that K(2,2) = 1.
  static Intrinsics FromK(const Eigen::Matrix3d& k) {
    const double s = k(2, 2);
    return {k(0, 0) / s, k(1, 1) / s, k(0, 1) / s, k(0, 2) / s, k(1, 2) / s};
  }

  static Intrinsics SquarePixels(double f, double cx, double cy) { return {f, f, 0.0, cx, cy}; }

  bool IsFinite() const {
    return std::isfinite(fx) && std::isfinite(fy) && std::isfinite(skew) && std::isfinite(cx) &&
           std::isfinite(cy);
  }
};

// OpenCV and ROS put pixel centres at integer coordinates (the top-left pixel's centre is (0, 0));
// ptzcal puts the origin at the top-left pixel's corner, so that centre is (0.5, 0.5). These are
// the one conversion between the two, used by every export and every OpenCV call that takes or
// returns pixel positions or a camera matrix.
inline constexpr double kOpenCvPixelOffset = 0.5;
inline Eigen::Vector2d ToOpenCvPixel(const Eigen::Vector2d& ptzcal_px) {
  return ptzcal_px - Eigen::Vector2d::Constant(kOpenCvPixelOffset);
}
inline Eigen::Vector2d FromOpenCvPixel(const Eigen::Vector2d& opencv_px) {
  return opencv_px + Eigen::Vector2d::Constant(kOpenCvPixelOffset);
}
// The same camera in OpenCV's convention: only the principal point moves.
inline Intrinsics ToOpenCvIntrinsics(Intrinsics k) {
  k.cx -= kOpenCvPixelOffset;
  k.cy -= kOpenCvPixelOffset;
  return k;
}
inline Intrinsics FromOpenCvIntrinsics(Intrinsics k) {
  k.cx += kOpenCvPixelOffset;
  k.cy += kOpenCvPixelOffset;
  return k;
}

// Which of the five intrinsics a method holds to a known value or ties together.
struct IntrinsicsConstraints {
  bool square_pixels = false;          // fx == fy (and zero skew)
  bool zero_skew = false;              // skew == 0
  bool fixed_principal_point = false;  // (cx, cy) held at a given point (the image centre)
};

}  // namespace ptzcal::calib
