// The project's one rotation convention. Every angle ptzcal reports, on any command line, in any
// file or over the socket, is in this convention, whatever a method parameterises internally.
//
//   Camera axes are OpenCV's: x right, y down, z forward (the optical axis).
//   Pan is positive to the right, tilt positive up, roll about the optical axis (clockwise in the
//   image when positive, as R_z acts on x-right/y-down axes).
//   The orientation of a physical head relative to the reference frame (the first frame, or the
//   head's zero), written with the active right-handed elementary rotations, is
//        ref_from_cam = R_y(pan) * R_x(tilt) * R_z(roll)
//   Because y points down, R_y(+a) turns the optical axis toward +x (right) and R_x(+a) turns it
//   toward -y (up), so no sign flips are needed: pan axis on the base, tilt axis riding on the pan
//   stage, roll about the optical axis last.
//
//   A ray d_ref in reference-camera coordinates is d_cam = ref_from_cam^T * d_ref, so the
//   homography from reference-image points to image k (u_k ~ H u_0) of a camera rotating about its
//   centre is
//        H_k_from_0 = K_k * ref_from_cam_k^T * K_0^-1.
//
//   Kim & Hong's eq 11 writes the rotation from the reference camera to camera k as
//   R_y(-beta) * R_x(-alpha), i.e. orientation R_x(alpha) * R_y(beta): tilt about the reference x
//   axis first, then pan about the tilted y axis. KimHongToOrientation() converts; the two
//   compositions differ at second order in the angles, which is why a Kim-Hong (alpha, beta) is
//   reported through PanTiltRollFromOrientation() and can carry a small roll.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>

namespace ptzcal::calib {

constexpr double DegToRad(double deg) { return deg * std::numbers::pi / 180.0; }
constexpr double RadToDeg(double rad) { return rad * 180.0 / std::numbers::pi; }

template <typename T>
Eigen::Matrix<T, 3, 3> RotX(const T& a) {
  using std::cos;
  using std::sin;
  Eigen::Matrix<T, 3, 3> r;
  r << T(1), T(0), T(0), T(0), cos(a), -sin(a), T(0), sin(a), cos(a);
  return r;
}

template <typename T>
Eigen::Matrix<T, 3, 3> RotY(const T& a) {
  using std::cos;
  using std::sin;
  Eigen::Matrix<T, 3, 3> r;
  r << cos(a), T(0), sin(a), T(0), T(1), T(0), -sin(a), T(0), cos(a);
  return r;
}

template <typename T>
Eigen::Matrix<T, 3, 3> RotZ(const T& a) {
  using std::cos;
  using std::sin;
  Eigen::Matrix<T, 3, 3> r;
  r << cos(a), -sin(a), T(0), sin(a), cos(a), T(0), T(0), T(0), T(1);
  return r;
}

// ref_from_cam of a physical head; angles in radians. Templated so Ceres Jets pass through.
template <typename T>
Eigen::Matrix<T, 3, 3> OrientationFromPanTiltRoll(const T& pan_rad, const T& tilt_rad,
                                                  const T& roll_rad) {
  return RotY(pan_rad) * RotX(tilt_rad) * RotZ(roll_rad);
}

struct PanTiltRoll {
  double pan_deg = 0.0;
  double tilt_deg = 0.0;
  double roll_deg = 0.0;
};

inline Eigen::Matrix3d OrientationFromPanTiltRollDeg(const PanTiltRoll& a) {
  return OrientationFromPanTiltRoll(DegToRad(a.pan_deg), DegToRad(a.tilt_deg), DegToRad(a.roll_deg));
}

// Inverse of OrientationFromPanTiltRoll for |tilt| < 90 deg.
//   R = R_y(p) R_x(t) R_z(r):  R(1,2) = -sin t,  R(0,2) = sin p cos t,  R(2,2) = cos p cos t,
//                              R(1,0) = cos t sin r,  R(1,1) = cos t cos r.
inline PanTiltRoll PanTiltRollFromOrientation(const Eigen::Matrix3d& ref_from_cam) {
  const Eigen::Matrix3d& m = ref_from_cam;
  const double tilt = std::asin(std::clamp(-m(1, 2), -1.0, 1.0));
  const double pan = std::atan2(m(0, 2), m(2, 2));
  const double roll = std::atan2(m(1, 0), m(1, 1));
  return {RadToDeg(pan), RadToDeg(tilt), RadToDeg(roll)};
}

// Kim-Hong eq 11: camera k from reference camera is R_y(-beta) R_x(-alpha); the orientation of
// camera k (ref_from_cam) is its transpose R_x(alpha) R_y(beta). Angles in radians.
inline Eigen::Matrix3d KimHongToOrientation(double alpha_rad, double beta_rad) {
  return RotX(alpha_rad) * RotY(beta_rad);
}

}  // namespace ptzcal::calib
