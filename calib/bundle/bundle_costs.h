// Residuals of the rotating-camera bundle (Hartley Section 8, generalised; see rotating_bundle.h):
// the reprojection error of one observed ray, for the two rotation models, and the hardware-angle
// prior with an encoder scale and offset (Hartley Section 13's "knowledge of the rotation", made
// soft). Templated functors for ceres::AutoDiffCostFunction; exposed so the tests can check their
// derivatives with ceres::GradientChecker.
#pragma once

#include <utility>

#include <ceres/ceres.h>

#include <Eigen/Core>
#include <array>
#include <cmath>

#include "calib/core/distortion.h"
#include "calib/core/rotation.h"
#include "calib/head/head_model.h"

namespace ptzcal::calib::bundle_internal {

// Rotation matrix of a unit quaternion stored in Eigen's order (x, y, z, w), the storage of
// ceres::EigenQuaternionManifold. Normalised here so the function is exact off the manifold too.
template <typename T>
Eigen::Matrix<T, 3, 3> QuaternionToMatrix(const T* q) {
  using std::sqrt;
  const T n = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  const T x = q[0] / n, y = q[1] / n, z = q[2] / n, w = q[3] / n;
  Eigen::Matrix<T, 3, 3> r;
  r << T(1) - T(2) * (y * y + z * z), T(2) * (x * y - w * z), T(2) * (x * z + w * y),
      T(2) * (x * y + w * z), T(1) - T(2) * (x * x + z * z), T(2) * (y * z - w * x),
      T(2) * (x * z - w * y), T(2) * (y * z + w * x), T(1) - T(2) * (x * x + y * y);
  return r;
}

// Per zoom group, which of [fx, fy, skew, cx, cy] is read from the shared block instead of the
// group's own block, and whether fy is tied to fx (square pixels).
struct IntrinsicsLayout {
  std::array<bool, 5> from_shared{false, false, false, false, false};
  bool square_pixels = false;
};

// Pixel of a point d given in camera axes (any positive scale); false when it is not in front of
// the camera.
template <typename T>
bool ProjectCameraPoint(const IntrinsicsLayout& layout, DistortionModel model, double r2, const T* group_k,
                        const T* shared_k, const T* dist, const Eigen::Matrix<T, 3, 1>& d, T* pixel) {
  if (!(d(2) > T(1e-12))) return false;
  const T x = d(0) / d(2);
  const T y = d(1) / d(2);
  T xd, yd;
  DistortNormalized(model, dist, r2, x, y, &xd, &yd);
  auto k = [&](int i) -> const T& { return layout.from_shared[i] ? shared_k[i] : group_k[i]; };
  const T& fx = k(0);
  const T& fy = layout.square_pixels ? k(0) : k(1);
  pixel[0] = fx * xd + k(2) * yd + k(3);
  pixel[1] = fy * yd + k(4);
  return true;
}

// Pixel of a unit ray d_ref seen by a camera with orientation ref_from_cam; false when the ray is
// not in front of the camera.
template <typename T>
bool ProjectToPixel(const IntrinsicsLayout& layout, DistortionModel model, double r2,
                    const T* group_k, const T* shared_k, const T* dist,
                    const Eigen::Matrix<T, 3, 3>& ref_from_cam, const T* ray, T* pixel) {
  const Eigen::Matrix<T, 3, 1> d_ref(ray[0], ray[1], ray[2]);
  return ProjectCameraPoint(layout, model, r2, group_k, shared_k, dist, Eigen::Matrix<T, 3, 1>(ref_from_cam.transpose() * d_ref),
                            pixel);
}

// The same ray seen from a camera centre off the rotation centre (docs/bundle.md, "Parallax"):
// the track block is [d (unit, reference frame), q] with q = |offset| / distance >= 0 the parallax
// of the track, and `direction` the offset's unit direction in camera axes. The point in camera
// axes is R^T d - q u up to its (positive) distance; q = 0 is the ray at infinity above. u is used
// as given (the sphere manifold keeps it unit), so that with q = 1 it is any translation c.
template <typename T>
bool ProjectWithParallax(const IntrinsicsLayout& layout, DistortionModel model, double r2, const T* group_k,
                         const T* shared_k, const T* dist, const Eigen::Matrix<T, 3, 3>& ref_from_cam, const T* track,
                         const T* direction, T* pixel) {
  const Eigen::Matrix<T, 3, 1> d_ref(track[0], track[1], track[2]);
  const Eigen::Matrix<T, 3, 1> u(direction[0], direction[1], direction[2]);
  return ProjectCameraPoint(layout, model, r2, group_k, shared_k, dist,
                            Eigen::Matrix<T, 3, 1>(ref_from_cam.transpose() * d_ref - track[3] * u), pixel);
}

// What every reprojection residual below holds (the lens layout and model, the observed pixel),
// and how each ends: the pixel its projection gave minus the observed one, or false when the
// point was not in front of the camera.
struct ReprojectionBase {
  ReprojectionBase(const IntrinsicsLayout& layout, DistortionModel model, double r2, const Eigen::Vector2d& observed)
      : layout_(layout), model_(model), r2_(r2), observed_(observed) {}

  template <typename T>
  bool ResidualOf(bool projected, const T (&pixel)[2], T* residual) const {
    if (!projected) return false;
    residual[0] = pixel[0] - T(observed_(0));
    residual[1] = pixel[1] - T(observed_(1));
    return true;
  }

  IntrinsicsLayout layout_;
  DistortionModel model_;
  double r2_;
  Eigen::Vector2d observed_;
};

// The rotation models of a frame's orientation block.
struct GeneralRotation {  // a quaternion (x, y, z, w)
  static constexpr int kSize = 4;
  template <typename T>
  static Eigen::Matrix<T, 3, 3> Of(const T* q) { return QuaternionToMatrix(q); }
};
struct PanTiltRotation {  // the physical head: R_y(pan) R_x(tilt), (pan, tilt) in rad
  static constexpr int kSize = 2;
  template <typename T>
  static Eigen::Matrix<T, 3, 3> Of(const T* a) { return OrientationFromPanTiltRoll(a[0], a[1], T(0.0)); }
};

// Reprojection residual for one rotation model: blocks (group intrinsics[5], shared
// intrinsics[5], distortion[3], rotation[Rotation::kSize], ray[3]).
template <class Rotation>
struct ReprojectionCost : ReprojectionBase {
  using ReprojectionBase::ReprojectionBase;

  template <typename T>
  bool operator()(const T* group_k, const T* shared_k, const T* dist, const T* rotation, const T* ray,
                  T* residual) const {
    T pixel[2];
    return ResidualOf(ProjectToPixel(layout_, model_, r2_, group_k, shared_k, dist, Rotation::Of(rotation), ray, pixel),
                      pixel, residual);
  }

  static ceres::CostFunction* Create(const IntrinsicsLayout& layout, DistortionModel model, double r2,
                                     const Eigen::Vector2d& observed) {
    return new ceres::AutoDiffCostFunction<ReprojectionCost, 2, 5, 5, kMaxDistortionCoeffs, Rotation::kSize, 3>(
        new ReprojectionCost(layout, model, r2, observed));
  }
};
using ReprojectionCostGeneral = ReprojectionCost<GeneralRotation>;
using ReprojectionCostPanTilt = ReprojectionCost<PanTiltRotation>;

// Any of the costs here without the shared-intrinsics block, for problems in which no intrinsic
// is shared between zoom groups (IntrinsicsLayout::from_shared all false, e.g. one group): the
// unused block would still widen every autodiff jet by five derivatives, a quarter of the
// Jacobian evaluation. Blocks as Cost's minus shared_k, which is never read when nothing is
// shared (group_k stands in for the pointer).
template <class Cost>
struct Unshared {
  explicit Unshared(Cost cost) : cost_(std::move(cost)) {}
  template <typename T, typename... Rest>
  bool operator()(const T* group_k, Rest... rest) const {
    return cost_(group_k, group_k, rest...);
  }
  Cost cost_;
};

// The residual of Unshared<ReprojectionCost<Rotation>> (blocks: group intrinsics[5],
// distortion[3], rotation[Rotation::kSize], ray[3]), its Jacobian by the chain rule instead of one
// autodiff pass over all 15 (13) parameters: jets only where the formulas depend on a model (the
// rotation over its own parameters, the distortion over the normalised point and its
// coefficients), plain 2x3 products elsewhere. The Jacobian evaluation was half of every bundle
// iteration on images; this is about a third of its cost. The residual alone is computed by the
// very functor (bit for bit); the derivatives agree with autodiff to rounding
// (tests/unit/calib_bundle).
template <class Rotation>
class ChainRuleReprojection final : public ceres::SizedCostFunction<2, 5, kMaxDistortionCoeffs, Rotation::kSize, 3> {
 public:
  ChainRuleReprojection(const IntrinsicsLayout& layout, DistortionModel model, double r2, const Eigen::Vector2d& observed)
      : cost_(layout, model, r2, observed) {}

  bool Evaluate(double const* const* p, double* residuals, double** jacobians) const override {
    const double* k = p[0];
    const double* dist = p[1];
    const double* rot = p[2];
    const double* ray = p[3];
    if (!jacobians) return cost_(k, k, dist, rot, ray, residuals);
    constexpr int R = Rotation::kSize;
    constexpr int C = kMaxDistortionCoeffs;
    // d = R^T ray and its derivative in the rotation's parameters.
    using RotJet = ceres::Jet<double, R>;
    RotJet rj[R];
    for (int i = 0; i < R; ++i) rj[i] = RotJet(rot[i], i);
    const Eigen::Matrix<RotJet, 3, 3> r = Rotation::Of(rj);
    const Eigen::Matrix<RotJet, 3, 1> d_ref{RotJet(ray[0]), RotJet(ray[1]), RotJet(ray[2])};
    const Eigen::Matrix<RotJet, 3, 1> dj = r.transpose() * d_ref;
    Eigen::Vector3d d;
    Eigen::Matrix<double, 3, R> d_by_rot;
    Eigen::Matrix3d rt;
    for (int a = 0; a < 3; ++a) {
      d(a) = dj(a).a;
      d_by_rot.row(a) = dj(a).v.transpose();
      for (int b = 0; b < 3; ++b) rt(a, b) = r(b, a).a;
    }
    if (!(d(2) > 1e-12)) return false;
    // The distortion of the normalised point, with its derivatives in (x, y, coefficients).
    using DistJet = ceres::Jet<double, 2 + C>;
    const DistJet x(d(0) / d(2), 0), y(d(1) / d(2), 1);
    DistJet cj[C];
    for (int i = 0; i < C; ++i) cj[i] = DistJet(dist[i], 2 + i);
    DistJet xd, yd;
    DistortNormalized(cost_.model_, cj, cost_.r2_, x, y, &xd, &yd);
    const double fx = k[0], fy = cost_.layout_.square_pixels ? k[0] : k[1], skew = k[2];
    residuals[0] = fx * xd.a + skew * yd.a + k[3] - cost_.observed_(0);
    residuals[1] = fy * yd.a + k[4] - cost_.observed_(1);
    // pixel by (x, y, coefficients): the intrinsics' linear map times the distortion's Jacobian.
    Eigen::Matrix<double, 2, 2 + C> dd;
    dd.row(0) = xd.v.transpose();
    dd.row(1) = yd.v.transpose();
    Eigen::Matrix2d a;
    a << fx, skew, 0.0, fy;
    const Eigen::Matrix<double, 2, 2 + C> pixel_by = a * dd;
    if (jacobians[0]) {
      Eigen::Map<Eigen::Matrix<double, 2, 5, Eigen::RowMajor>> j(jacobians[0]);
      j << xd.a, 0.0, yd.a, 1.0, 0.0, 0.0, yd.a, 0.0, 0.0, 1.0;
      if (cost_.layout_.square_pixels) j(1, 0) = yd.a, j(1, 1) = 0.0;
    }
    if (jacobians[1]) {
      Eigen::Map<Eigen::Matrix<double, 2, C, Eigen::RowMajor>> j(jacobians[1]);
      j = pixel_by.template rightCols<C>();
    }
    if (jacobians[2] || jacobians[3]) {
      Eigen::Matrix<double, 2, 3> xy_by_d;
      xy_by_d << 1.0 / d(2), 0.0, -x.a / d(2), 0.0, 1.0 / d(2), -y.a / d(2);
      const Eigen::Matrix<double, 2, 3> pixel_by_d = pixel_by.template leftCols<2>() * xy_by_d;
      if (jacobians[2]) {
        Eigen::Map<Eigen::Matrix<double, 2, R, Eigen::RowMajor>> j(jacobians[2]);
        j = pixel_by_d * d_by_rot;
      }
      if (jacobians[3]) {
        Eigen::Map<Eigen::Matrix<double, 2, 3, Eigen::RowMajor>> j(jacobians[3]);
        j = pixel_by_d * rt;
      }
    }
    return true;
  }

 private:
  ReprojectionCost<Rotation> cost_;
};

inline ceres::CostFunction* CreateGeneralUnshared(const IntrinsicsLayout& layout, DistortionModel model,
                                                  double r2, const Eigen::Vector2d& observed) {
  return new ChainRuleReprojection<GeneralRotation>(layout, model, r2, observed);
}
inline ceres::CostFunction* CreatePanTiltUnshared(const IntrinsicsLayout& layout, DistortionModel model,
                                                  double r2, const Eigen::Vector2d& observed) {
  return new ChainRuleReprojection<PanTiltRotation>(layout, model, r2, observed);
}

// The autodiff form of CreateGeneralUnshared / CreatePanTiltUnshared, for the tests' comparison.
template <class Rotation>
ceres::CostFunction* CreateUnsharedAutoDiff(const IntrinsicsLayout& layout, DistortionModel model, double r2,
                                            const Eigen::Vector2d& observed) {
  using F = Unshared<ReprojectionCost<Rotation>>;
  return new ceres::AutoDiffCostFunction<F, 2, 5, kMaxDistortionCoeffs, Rotation::kSize, 3>(
      new F(ReprojectionCost<Rotation>(layout, model, r2, observed)));
}

// Reprojection through the head's geometry (calib/head/head_model.h): ref_from_cam =
// HeadBaseFromCam(head, reading); blocks (group intrinsics[5], shared intrinsics[5],
// distortion[3], reading[2] (the frame's true encoder pan and tilt, rad), head[6], ray[3]).
struct ReprojectionCostHead : ReprojectionBase {
  using ReprojectionBase::ReprojectionBase;

  template <typename T>
  bool operator()(const T* group_k, const T* shared_k, const T* dist, const T* reading, const T* head, const T* ray,
                  T* residual) const {
    T pixel[2];
    return ResidualOf(ProjectToPixel(layout_, model_, r2_, group_k, shared_k, dist,
                                     HeadBaseFromCam(head, reading[0], reading[1]), ray, pixel),
                      pixel, residual);
  }

  static ceres::CostFunction* Create(const IntrinsicsLayout& layout, DistortionModel model, double r2,
                                     const Eigen::Vector2d& observed) {
    return new ceres::AutoDiffCostFunction<ReprojectionCostHead, 2, 5, 5, kMaxDistortionCoeffs, 2, kNumHeadTerms, 3>(
        new ReprojectionCostHead(layout, model, r2, observed));
  }
  // Without the shared block (see Unshared).
  static ceres::CostFunction* CreateUnshared(const IntrinsicsLayout& layout, DistortionModel model, double r2,
                                             const Eigen::Vector2d& observed) {
    using F = Unshared<ReprojectionCostHead>;
    return new ceres::AutoDiffCostFunction<F, 2, 5, kMaxDistortionCoeffs, 2, kNumHeadTerms, 3>(
        new F(ReprojectionCostHead(layout, model, r2, observed)));
  }
};

// Reprojection with parallax (ProjectWithParallax) for the general and the pan-tilt rotation
// models: blocks (group intrinsics[5], shared intrinsics[5], distortion[3], rotation[4 or 2],
// track[4] (ray, parallax), direction[3]).
template <class Rotation>
struct ParallaxCost : ReprojectionBase {
  using ReprojectionBase::ReprojectionBase;
  template <typename T>
  bool operator()(const T* group_k, const T* shared_k, const T* dist, const T* rotation, const T* track,
                  const T* direction, T* residual) const {
    T pixel[2];
    return ResidualOf(ProjectWithParallax(layout_, model_, r2_, group_k, shared_k, dist, Rotation::Of(rotation), track,
                                          direction, pixel),
                      pixel, residual);
  }
};

// Through the head's geometry: blocks (group intrinsics[5], shared intrinsics[5], distortion[3],
// reading[2], head[6], track[4], direction[3]).
struct ParallaxCostHead : ReprojectionBase {
  using ReprojectionBase::ReprojectionBase;
  template <typename T>
  bool operator()(const T* group_k, const T* shared_k, const T* dist, const T* reading, const T* head, const T* track,
                  const T* direction, T* residual) const {
    T pixel[2];
    return ResidualOf(ProjectWithParallax(layout_, model_, r2_, group_k, shared_k, dist,
                                          HeadBaseFromCam(head, reading[0], reading[1]), track, direction, pixel),
                      pixel, residual);
  }
};

enum class ParallaxRotationKind { kGeneral, kPanTilt, kHead };

// The parallax reprojection residual for one rotation model, with or without the shared block;
// its parameter blocks are in the order documented on the functors (minus shared_k when unshared).
inline ceres::CostFunction* CreateParallaxCost(ParallaxRotationKind kind, bool shared, const IntrinsicsLayout& layout,
                                               DistortionModel model, double r2, const Eigen::Vector2d& observed) {
  constexpr int D = kMaxDistortionCoeffs;
  switch (kind) {
    case ParallaxRotationKind::kGeneral: {
      using C = ParallaxCost<GeneralRotation>;
      if (shared) return new ceres::AutoDiffCostFunction<C, 2, 5, 5, D, 4, 4, 3>(new C(layout, model, r2, observed));
      return new ceres::AutoDiffCostFunction<Unshared<C>, 2, 5, D, 4, 4, 3>(new Unshared<C>(C(layout, model, r2, observed)));
    }
    case ParallaxRotationKind::kPanTilt: {
      using C = ParallaxCost<PanTiltRotation>;
      if (shared) return new ceres::AutoDiffCostFunction<C, 2, 5, 5, D, 2, 4, 3>(new C(layout, model, r2, observed));
      return new ceres::AutoDiffCostFunction<Unshared<C>, 2, 5, D, 2, 4, 3>(new Unshared<C>(C(layout, model, r2, observed)));
    }
    case ParallaxRotationKind::kHead: {
      using C = ParallaxCostHead;
      if (shared)
        return new ceres::AutoDiffCostFunction<C, 2, 5, 5, D, 2, kNumHeadTerms, 4, 3>(new C(layout, model, r2, observed));
      return new ceres::AutoDiffCostFunction<Unshared<C>, 2, 5, D, 2, kNumHeadTerms, 4, 3>(
          new Unshared<C>(C(layout, model, r2, observed)));
    }
  }
  return nullptr;
}

template <typename T>
T WrapAngle(const T& a) {
  using std::atan2;
  using std::cos;
  using std::sin;
  return atan2(sin(a), cos(a));
}

// Which hardware angles a prior constrains: the residuals are
//   (pan - (pan_scale * reported_pan + pan_offset)) / sigma   and the same for tilt,
// in radians; encoder block [pan_scale, pan_offset_rad, tilt_scale, tilt_offset_rad].
struct PriorSpec {
  bool has_pan = false;
  bool has_tilt = false;
  double pan_rad = 0.0;
  double tilt_rad = 0.0;
  double sigma_rad = 1.0;
};

template <typename T>
void PriorResiduals(const PriorSpec& p, const T& pan, const T& tilt, const T* enc, T* residual) {
  const T pan_ref = enc[0] * T(p.pan_rad) + enc[1];
  const T tilt_ref = enc[2] * T(p.tilt_rad) + enc[3];
  residual[0] = p.has_pan ? WrapAngle(T(pan - pan_ref)) / T(p.sigma_rad) : T(0.0);
  residual[1] = p.has_tilt ? WrapAngle(T(tilt - tilt_ref)) / T(p.sigma_rad) : T(0.0);
}

// Angle prior on a pan-tilt frame: blocks (angles[2], encoder[4]).
struct AnglePriorCostPanTilt {
  explicit AnglePriorCostPanTilt(const PriorSpec& spec) : spec_(spec) {}
  template <typename T>
  bool operator()(const T* angles, const T* enc, T* residual) const {
    PriorResiduals(spec_, angles[0], angles[1], enc, residual);
    return true;
  }
  static ceres::CostFunction* Create(const PriorSpec& spec) {
    return new ceres::AutoDiffCostFunction<AnglePriorCostPanTilt, 2, 2, 4>(
        new AnglePriorCostPanTilt(spec));
  }
  PriorSpec spec_;
};

// Angle prior on a general-rotation frame: pan and tilt read from ref_from_cam as in
// PanTiltRollFromOrientation (tilt = asin(-R12), pan = atan2(R02, R22)); blocks (quat[4], enc[4]).
struct AnglePriorCostGeneral {
  explicit AnglePriorCostGeneral(const PriorSpec& spec) : spec_(spec) {}
  template <typename T>
  bool operator()(const T* quat, const T* enc, T* residual) const {
    using std::atan2;
    using std::sqrt;
    const Eigen::Matrix<T, 3, 3> r = QuaternionToMatrix(quat);
    // atan2 form of asin(-R12): well conditioned, and differentiable at the poles' neighbourhood.
    const T tilt = atan2(-r(1, 2), sqrt(r(0, 2) * r(0, 2) + r(2, 2) * r(2, 2)));
    const T pan = atan2(r(0, 2), r(2, 2));
    PriorResiduals(spec_, pan, tilt, enc, residual);
    return true;
  }
  static ceres::CostFunction* Create(const PriorSpec& spec) {
    return new ceres::AutoDiffCostFunction<AnglePriorCostGeneral, 2, 4, 4>(
        new AnglePriorCostGeneral(spec));
  }
  PriorSpec spec_;
};

// Weak prior on the principal point of one intrinsics block [fx, fy, skew, cx, cy]:
// residuals (cx - c.x) * weight and (cy - c.y) * weight.
struct PrincipalPointPriorCost {
  PrincipalPointPriorCost(const Eigen::Vector2d& centre, double weight) : centre_(centre), weight_(weight) {}
  template <typename T>
  bool operator()(const T* k, T* residual) const {
    residual[0] = (k[3] - T(centre_.x())) * T(weight_);
    residual[1] = (k[4] - T(centre_.y())) * T(weight_);
    return true;
  }
  static ceres::CostFunction* Create(const Eigen::Vector2d& centre, double weight) {
    return new ceres::AutoDiffCostFunction<PrincipalPointPriorCost, 2, 5>(new PrincipalPointPriorCost(centre, weight));
  }
  Eigen::Vector2d centre_;
  double weight_;
};

// The pure-zoom link between two zoom groups seen from one pose: x_to = c_to + s (x_from -
// c_from) with s = fx_to / fx_from, whose fixed point (the zoom centre) was measured. Residual
// ((c_to - z) - s (c_from - z)) * weight per axis: zero when the groups' principal points and focal
// ratio agree with the measured zoom centre z.
struct PrincipalPointLinkCost {
  PrincipalPointLinkCost(const Eigen::Vector2d& zoom_centre, const Eigen::Vector2d& weight)
      : centre_(zoom_centre), weight_(weight) {}
  template <typename T>
  bool operator()(const T* k_from, const T* k_to, T* residual) const {
    const T s = k_to[0] / k_from[0];
    residual[0] = ((k_to[3] - T(centre_.x())) - s * (k_from[3] - T(centre_.x()))) * T(weight_.x());
    residual[1] = ((k_to[4] - T(centre_.y())) - s * (k_from[4] - T(centre_.y()))) * T(weight_.y());
    return true;
  }
  static ceres::CostFunction* Create(const Eigen::Vector2d& zoom_centre, const Eigen::Vector2d& weight) {
    return new ceres::AutoDiffCostFunction<PrincipalPointLinkCost, 2, 5, 5>(
        new PrincipalPointLinkCost(zoom_centre, weight));
  }
  Eigen::Vector2d centre_;
  Eigen::Vector2d weight_;
};

}  // namespace ptzcal::calib::bundle_internal
