#include "calib/bundle/rotating_bundle.h"

#include <ceres/ceres.h>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <Eigen/Geometry>
#include <Eigen/SparseCore>
#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>
#include <limits>
#include <memory>
#include <set>
#include <unordered_set>

#include "calib/bundle/bundle_costs.h"
#include "calib/head/head_costs.h"

namespace ptzcal::calib {
namespace {

using bundle_internal::IntrinsicsLayout;

// GCC 12 has no <format>: messages are streamed.
template <typename... Args>
std::string Cat(const Args&... args) {
  std::ostringstream os;
  (os << ... << args);
  return os.str();
}

constexpr std::array<const char*, 5> kIntrinsicNames{"fx", "fy", "skew", "cx", "cy"};
// Deviations beyond which a parameter counts as undetermined (docs/bundle.md, "Uncertainty").
constexpr double kMaxRelativeFocalStddev = 0.5;  // of the focal length (fx, fy, skew)
constexpr double kMaxDistortionStddev = 1.0;     // coefficient units
constexpr double kMaxRotationStddevRad = 0.5;
constexpr double kMinParallaxTestNoisePx = 1e-3;
constexpr double kMaxHeadScaleStddev = 0.05;                    // an encoder scale known to 5% is not known
constexpr double kMaxHeadAngleStddevRad = 2.0 * 3.14159265358979 / 180.0;  // nor a head angle to 2 deg

std::array<bool, 5> MaskToArray(const IntrinsicsMask& m) { return {m.fx, m.fy, m.skew, m.cx, m.cy}; }

std::array<double, 5> ToArray(const Intrinsics& k) { return {k.fx, k.fy, k.skew, k.cx, k.cy}; }

Intrinsics FromArray(const std::array<double, 5>& a) { return {a[0], a[1], a[2], a[3], a[4]}; }

bool IsFinite(const Eigen::Vector2d& v) { return v.allFinite(); }

bool IsRotation(const Eigen::Matrix3d& r) {
  if (!r.allFinite()) return false;
  return (r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-3 &&
         r.determinant() > 0.0;
}

// Nearest rotation (closed forms hand over matrices that are orthonormal only to their precision).
Eigen::Matrix3d NearestRotation(const Eigen::Matrix3d& r) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(r, Eigen::ComputeFullU | Eigen::ComputeFullV);
  return svd.matrixU() * svd.matrixV().transpose();
}

// Undistorts a normalised point by fixed-point iteration on the forward model; only used to seed
// the rays, so a rough answer is fine.
Eigen::Vector2d UndistortRoughly(const Distortion& d, const Eigen::Vector2d& xd) {
  Eigen::Vector2d x = xd;
  for (int i = 0; i < 50; ++i) {
    double ux = 0.0, uy = 0.0;
    DistortNormalized(d.model, d.coeffs.data(), d.r2, x.x(), x.y(), &ux, &uy);
    const Eigen::Vector2d step = xd - Eigen::Vector2d(ux, uy);
    x += step;
    if (!x.allFinite()) return xd;
    if (step.norm() < 1e-14) break;
  }
  return x;
}

Eigen::Vector2d Normalise(const Intrinsics& k, const Eigen::Vector2d& pixel) {
  const double y = (pixel.y() - k.cy) / k.fy;
  const double x = (pixel.x() - k.cx - k.skew * y) / k.fx;
  return {x, y};
}

// What one tangent coordinate of the reduced (non-ray) parameter vector stands for.
struct ParamInfo {
  enum class Kind { kIntrinsic, kDistortion, kRotation, kEncoder, kHead, kParallaxDirection } kind;
  int group = -1;  // intrinsic of a group's own block; -1 for the shared block
  int index = 0;   // which intrinsic [fx, fy, skew, cx, cy] / coefficient
};

struct Block {
  double* data = nullptr;
  int tangent_size = 0;
  std::vector<ParamInfo> info;  // one per tangent coordinate (empty for rays)
};

class BundleBuilder {
 public:
  BundleBuilder(const RotatingBundleProblem& problem, const RotatingBundleOptions& options)
      : p_(problem), o_(options) {}

  Result<RotatingBundleResult> Run();

 private:
  Result<void> Validate();
  void InitialiseParameters();
  Result<void> BuildProblem(bool robust_priors);
  Result<ceres::Solver::Summary> SolveOnce(bool robust_priors);
  Result<ceres::Solver::Summary> SolveOnceWith(bool robust_priors);
  bool AnyPriorOutvoted() const;
  void ComputeUncertainty(RotatingBundleResult* result);
  // The score test of BundleParallaxOptions at the current (rays-at-infinity) solution; when it
  // shows parallax, the direction and per-track parallax to start from are set.
  BundleParallaxTest TestForParallax();
  bundle_internal::ParallaxRotationKind ParallaxKind() const;
  // The parameter blocks of the parallax cost of `ob`, with the given track and direction blocks.
  std::vector<double*> ParallaxBlocks(const BundleObservation& ob, double* track, double* direction);
  bool Project(const BundleObservation& ob, double* pixel) const;
  Eigen::Matrix3d FrameOrientation(int f) const;
  // With the head model the base frame is the gauge: no frame is held.
  bool RotationFixed(int f) const { return !head_mode_ && (o_.fix_rotations || f == p_.reference_frame); }
  Result<void> ValidateHead() const;
  void HeadUncertaintyFromInformation(const std::vector<ParamInfo>& info, const Eigen::MatrixXd& v,
                                      const Eigen::VectorXd& lambda, double lmax, const std::vector<bool>& unobservable,
                                      const std::vector<double>& sd, RotatingBundleResult* res) const;

  const RotatingBundleProblem& p_;
  const RotatingBundleOptions& o_;
  int num_points_ = 0;
  bool use_priors_ = false;
  bool any_shared_ = false;
  std::vector<bool> point_used_;
  std::vector<std::array<bool, 5>> group_const_;  // per group, element held constant
  std::array<bool, 5> shared_const_{true, true, true, true, true};
  IntrinsicsLayout layout_;
  std::vector<std::array<double, 5>> group_k_;
  std::array<double, 5> shared_k_{};
  std::vector<std::array<double, kMaxDistortionCoeffs>> dist_;
  std::vector<Distortion> dist_init_;
  std::vector<std::array<double, 4>> rot_;  // quaternion (x,y,z,w) or (pan, tilt, -, -) in rad
  // Per point [ray (unit, reference frame), parallax q]; q is a parameter only with parallax_.
  std::vector<std::array<double, 4>> rays_;
  bool parallax_ = false;                   // the current solve has the parallax terms
  bool bound_parallax_ = false;             // ... with q >= 0 as a Ceres bound
  std::array<double, 3> direction_{0.0, 0.0, 1.0};  // the offset's direction, camera axes
  BundleParallaxTest parallax_test_;
  std::array<double, 4> encoder_{1.0, 0.0, 1.0, 0.0};
  std::array<bool, 4> encoder_const_{true, true, true, true};
  bool head_mode_ = false;
  std::array<double, kNumHeadTerms> head_{};
  std::array<bool, kNumHeadTerms> head_const_{};
  std::unique_ptr<ceres::Problem> problem_;
  int num_reprojection_residuals_ = 0;
  int num_prior_residuals_ = 0;
};

Result<void> BundleBuilder::Validate() {
  const auto bad = [](std::string msg) { return MakeError(Errc::kInvalidArgument, std::move(msg)); };
  if (p_.image_size.width <= 0 || p_.image_size.height <= 0) return bad("image size must be positive");
  if (p_.groups.empty()) return bad("at least one zoom group is needed");
  if (p_.frames.size() < 2) {
    return MakeError(Errc::kDegenerateMotion,
                     Cat("a rotating bundle needs at least two frames, got ", p_.frames.size()));
  }
  if (p_.reference_frame < 0 || p_.reference_frame >= static_cast<int>(p_.frames.size())) {
    return bad(Cat("reference frame ", p_.reference_frame, " out of range"));
  }
  for (size_t g = 0; g < p_.groups.size(); ++g) {
    const auto& k = p_.groups[g].intrinsics;
    const auto& d = p_.groups[g].distortion;
    if (!k.IsFinite() || !std::isfinite(d.r2) ||
        !std::all_of(d.coeffs.begin(), d.coeffs.end(), [](double c) { return std::isfinite(c); })) {
      return MakeError(Errc::kNonFinite, Cat("zoom group ", g, " has non-finite intrinsics or distortion"));
    }
    if (!(k.fx > 0.0) || (!o_.square_pixels && !(k.fy > 0.0))) {
      return bad(Cat("zoom group ", g, ": focal lengths must be positive (fx ", k.fx, ", fy ", k.fy, ")"));
    }
  }
  for (size_t f = 0; f < p_.frames.size(); ++f) {
    const auto& fr = p_.frames[f];
    if (fr.zoom_group < 0 || fr.zoom_group >= static_cast<int>(p_.groups.size())) {
      return bad(Cat("frame ", f, " refers to zoom group ", fr.zoom_group, " of ", p_.groups.size()));
    }
    if (!fr.ref_from_cam.allFinite() || (fr.pan_deg && !std::isfinite(*fr.pan_deg)) ||
        (fr.tilt_deg && !std::isfinite(*fr.tilt_deg))) {
      return MakeError(Errc::kNonFinite, Cat("frame ", f, " has a non-finite orientation or angle"));
    }
    if (!IsRotation(fr.ref_from_cam)) return bad(Cat("frame ", f, ": ref_from_cam is not a rotation"));
  }
  // Options.
  head_mode_ = o_.head.has_value();
  if (head_mode_) {
    if (auto h = ValidateHead(); !h) return h;
  }
  if (o_.prior_sigma_deg && !o_.fix_rotations &&
      !(std::isfinite(*o_.prior_sigma_deg) && *o_.prior_sigma_deg > 0.0)) {
    return bad(Cat("prior sigma must be a positive number of degrees (got ", *o_.prior_sigma_deg, "); use fixed rotations to hold the angles exactly"));
  }
  const bool any_encoder = o_.estimate_pan_scale || o_.estimate_pan_offset || o_.estimate_tilt_scale ||
                           o_.estimate_tilt_offset;
  if (any_encoder && (!o_.prior_sigma_deg || o_.fix_rotations)) {
    return bad("an encoder scale or offset is estimated only together with angle priors");
  }
  if (o_.principal_point_sigma_px &&
      !(std::isfinite(*o_.principal_point_sigma_px) && *o_.principal_point_sigma_px > 0.0 &&
        std::isfinite(o_.principal_point_prior_noise_px) && o_.principal_point_prior_noise_px > 0.0)) {
    return bad(Cat("principal point prior sigma and noise must be positive (got ", *o_.principal_point_sigma_px, ", ",
                   o_.principal_point_prior_noise_px, ")"));
  }
  if (o_.principal_point_prior_px && !o_.principal_point_prior_px->allFinite())
    return MakeError(Errc::kNonFinite, "principal point prior centre is not finite");
  for (const PrincipalPointLink& l : o_.principal_point_links) {
    const int ng = static_cast<int>(p_.groups.size());
    if (l.from_group < 0 || l.from_group >= ng || l.to_group < 0 || l.to_group >= ng || l.from_group == l.to_group)
      return bad(Cat("a principal point link joins zoom groups ", l.from_group, " and ", l.to_group, " of ", ng));
    if (!l.zoom_centre_px.allFinite() || !(l.sigma_px.minCoeff() > 0.0) || !l.sigma_px.allFinite())
      return bad("a principal point link needs a finite zoom centre and positive sigmas");
    if (o_.shared.cx || o_.shared.cy || o_.fixed.cx || o_.fixed.cy)
      return bad("principal point links need per-group principal points (neither shared nor fixed)");
    if (!(std::isfinite(o_.principal_point_prior_noise_px) && o_.principal_point_prior_noise_px > 0.0))
      return bad("principal point prior noise must be positive");
  }
  {
    const BundleParallaxOptions& par = o_.parallax;
    if (!par.initial_direction.allFinite() || !(par.initial_direction.norm() > 0.0))
      return bad("the parallax direction's start must be finite and non-zero");
    if (!(par.track_score_cap > 0.0) || !(par.min_strength > 0.0) || !(par.min_anisotropy > 0.0) || par.min_tracks < 1)
      return bad("the parallax test's thresholds must be positive");
    for (double q : p_.initial_parallax)
      if (!(std::isfinite(q) && q >= 0.0)) return bad("an initial parallax is negative or not finite");
  }
  if (o_.loss != BundleLoss::kNone && !(std::isfinite(o_.loss_scale_px) && o_.loss_scale_px > 0.0)) {
    return bad("the robust loss scale must be a positive number of pixels");
  }
  if (o_.max_iterations < 0 || o_.num_threads < 1) return bad("max_iterations >= 0 and num_threads >= 1");
  if (!(o_.outvote_sigmas > 0.0) || !(o_.outvote_min_deg >= 0.0) || !(o_.rank_tolerance > 0.0)) {
    return bad("outvote thresholds and rank tolerance must be positive");
  }
  // Observations.
  if (p_.observations.empty()) return MakeError(Errc::kTooFewPoints, "no observations");
  int max_point = -1;
  for (const auto& ob : p_.observations) {
    if (ob.frame < 0 || ob.frame >= static_cast<int>(p_.frames.size())) {
      return bad(Cat("observation of point ", ob.point, " refers to frame ", ob.frame, " of ", p_.frames.size()));
    }
    if (ob.point < 0) return bad(Cat("negative point id ", ob.point));
    if (!IsFinite(ob.pixel)) {
      return MakeError(Errc::kNonFinite, Cat("point ", ob.point, " in frame ", ob.frame, " has a non-finite pixel"));
    }
    max_point = std::max(max_point, ob.point);
  }
  if (max_point >= 10'000'000) return bad("point ids above 10 million");
  num_points_ = max_point + 1;
  if (!p_.initial_parallax.empty() && static_cast<int>(p_.initial_parallax.size()) < num_points_)
    return bad(Cat(p_.initial_parallax.size(), " initial parallaxes for point ids up to ", max_point));
  if (!p_.initial_rays.empty()) {
    if (static_cast<int>(p_.initial_rays.size()) < num_points_) {
      return bad(Cat(p_.initial_rays.size(), " initial rays for point ids up to ", max_point));
    }
    num_points_ = static_cast<int>(p_.initial_rays.size());
    for (size_t i = 0; i < p_.initial_rays.size(); ++i) {
      if (!p_.initial_rays[i].allFinite()) return MakeError(Errc::kNonFinite, Cat("initial ray ", i, " is not finite"));
      if (!(p_.initial_rays[i].norm() > 0.0)) return bad(Cat("initial ray ", i, " is zero"));
    }
  }
  std::vector<int> obs_per_frame(p_.frames.size(), 0);
  std::vector<int> frames_per_point(num_points_, 0);
  std::unordered_set<int64_t> seen;
  for (const auto& ob : p_.observations) {
    if (!seen.insert(static_cast<int64_t>(ob.frame) * 10'000'000 + ob.point).second) {
      return bad(Cat("point ", ob.point, " observed twice in frame ", ob.frame));
    }
    ++obs_per_frame[ob.frame];
    ++frames_per_point[ob.point];
  }
  for (size_t f = 0; f < p_.frames.size(); ++f) {
    const bool constrained_otherwise =
        RotationFixed(static_cast<int>(f)) || head_mode_ ||
        (o_.prior_sigma_deg && p_.frames[f].pan_deg && p_.frames[f].tilt_deg);
    if (obs_per_frame[f] < 2 && !constrained_otherwise) {
      return MakeError(Errc::kTooFewPoints,
                       Cat("frame ", f, " has ", obs_per_frame[f], " observations; its rotation is undetermined"));
    }
  }
  if (std::none_of(frames_per_point.begin(), frames_per_point.end(), [](int n) { return n >= 2; })) {
    return MakeError(Errc::kDegenerateInput, "no point is seen in two frames: the frames are not linked");
  }
  // All measured points identical: no geometry to calibrate from.
  const Eigen::Vector2d first = p_.observations.front().pixel;
  double spread = 0.0;
  for (const auto& ob : p_.observations) spread = std::max(spread, (ob.pixel - first).cwiseAbs().maxCoeff());
  if (spread < 1e-9) return MakeError(Errc::kDegenerateInput, "all observed points are identical");
  if (!p_.initial_rays.empty()) {
    const Eigen::Vector3d r0 = p_.initial_rays.front().normalized();
    double ray_spread = 0.0;
    for (const auto& r : p_.initial_rays) ray_spread = std::max(ray_spread, (r.normalized() - r0).norm());
    if (ray_spread < 1e-12) return MakeError(Errc::kDegenerateInput, "all initial rays are identical");
  }
  return {};
}

Result<void> BundleBuilder::ValidateHead() const {
  const auto bad = [](std::string msg) { return MakeError(Errc::kInvalidArgument, std::move(msg)); };
  const BundleHeadOptions& h = *o_.head;
  if (!h.initial.IsFinite() || !std::isfinite(h.pan_sigma_deg) || !std::isfinite(h.tilt_sigma_deg) ||
      !std::isfinite(h.prior_noise_px)) {
    return MakeError(Errc::kNonFinite, "head options are not finite");
  }
  if (!(h.pan_sigma_deg > 0.0) || !(h.tilt_sigma_deg > 0.0) || !(h.prior_noise_px > 0.0)) {
    return bad("head: the reading sigmas and the prior noise must be positive");
  }
  if (h.initial.pan_scale == 0.0 || h.initial.tilt_scale == 0.0) return bad("head: an encoder scale of zero");
  if (o_.prior_sigma_deg || o_.fix_rotations || o_.estimate_pan_scale || o_.estimate_pan_offset ||
      o_.estimate_tilt_scale || o_.estimate_tilt_offset || o_.rotation_model != BundleRotationModel::kGeneral) {
    return bad("head: the head model replaces the rotation model, the angle priors and the encoder correction");
  }
  for (size_t f = 0; f < p_.frames.size(); ++f) {
    if (!p_.frames[f].pan_deg || !p_.frames[f].tilt_deg) {
      return bad(Cat("head: frame ", f, " has no reported pan and tilt"));
    }
  }
  return {};
}

Eigen::Matrix3d BundleBuilder::FrameOrientation(int f) const {
  const auto& r = rot_[f];
  if (head_mode_) return HeadBaseFromCam(head_.data(), r[0], r[1]);
  if (o_.rotation_model == BundleRotationModel::kPanTilt) {
    return OrientationFromPanTiltRoll(r[0], r[1], 0.0);
  }
  return Eigen::Quaterniond(r[3], r[0], r[1], r[2]).normalized().toRotationMatrix();
}

void BundleBuilder::InitialiseParameters() {
  const int ng = static_cast<int>(p_.groups.size());
  const auto fixed = MaskToArray(o_.fixed);
  const auto shared = MaskToArray(o_.shared);
  for (int i = 0; i < 5; ++i) layout_.from_shared[i] = shared[i] && ng > 1;
  layout_.square_pixels = o_.square_pixels;
  any_shared_ = std::any_of(layout_.from_shared.begin(), layout_.from_shared.end(), [](bool b) { return b; });

  group_k_.resize(ng);
  group_const_.resize(ng);
  for (int g = 0; g < ng; ++g) {
    group_k_[g] = ToArray(p_.groups[g].intrinsics);
    if (o_.square_pixels) group_k_[g][1] = group_k_[g][0];
    if (o_.zero_skew) group_k_[g][2] = 0.0;
  }
  shared_k_ = group_k_[0];
  for (int i = 0; i < 5; ++i) {
    const bool tied = (i == 1 && o_.square_pixels) || (i == 2 && o_.zero_skew) || fixed[i];
    for (int g = 0; g < ng; ++g) group_const_[g][i] = tied || layout_.from_shared[i];
    shared_const_[i] = tied || !layout_.from_shared[i];
  }

  // Distortion per group; r2 of the piecewise model from the data when not given.
  dist_.resize(ng);
  dist_init_.resize(ng);
  std::vector<double> max_r(ng, 0.0);
  for (const auto& ob : p_.observations) {
    const int g = p_.frames[ob.frame].zoom_group;
    max_r[g] = std::max(max_r[g], Normalise(p_.groups[g].intrinsics, ob.pixel).norm());
  }
  for (int g = 0; g < ng; ++g) {
    Distortion d = p_.groups[g].distortion;
    if (d.model != o_.distortion_model) d = Distortion::Identity(o_.distortion_model, 1.0);
    if (d.model == DistortionModel::kPiecewise && !(d.r2 > 0.0)) d.r2 = max_r[g] > 0.0 ? max_r[g] : 1.0;
    if (d.model == DistortionModel::kPiecewise && p_.groups[g].distortion.model != d.model) {
      d.r2 = max_r[g] > 0.0 ? max_r[g] : 1.0;
    }
    for (int i = NumDistortionCoeffs(d.model); i < kMaxDistortionCoeffs; ++i) d.coeffs[i] = 0.0;
    dist_init_[g] = d;
    for (int i = 0; i < kMaxDistortionCoeffs; ++i) dist_[g][i] = d.coeffs[i];
  }

  // Rotations: with the head, the encoder readings start at the reported angles.
  rot_.resize(p_.frames.size());
  if (head_mode_) {
    head_ = o_.head->initial.ToBlock();
    for (int i = 0; i < kNumHeadTerms; ++i) head_const_[i] = !o_.head->estimate[i];
  }
  for (size_t f = 0; f < p_.frames.size(); ++f) {
    if (head_mode_) {
      rot_[f] = {DegToRad(*p_.frames[f].pan_deg), DegToRad(*p_.frames[f].tilt_deg), 0.0, 0.0};
      continue;
    }
    const Eigen::Matrix3d r = NearestRotation(p_.frames[f].ref_from_cam);
    if (o_.rotation_model == BundleRotationModel::kPanTilt) {
      const PanTiltRoll a = PanTiltRollFromOrientation(r);
      rot_[f] = {DegToRad(a.pan_deg), DegToRad(a.tilt_deg), 0.0, 0.0};
    } else {
      const Eigen::Quaterniond q(r);
      rot_[f] = {q.x(), q.y(), q.z(), q.w()};
    }
  }

  // Rays.
  point_used_.assign(num_points_, false);
  rays_.assign(num_points_, {0.0, 0.0, 1.0, 0.0});
  std::vector<bool> seeded(num_points_, false);
  for (const auto& ob : p_.observations) point_used_[ob.point] = true;
  if (!p_.initial_rays.empty()) {
    for (int i = 0; i < num_points_; ++i) {
      const Eigen::Vector3d r = p_.initial_rays[i].normalized();
      rays_[i] = {r.x(), r.y(), r.z()};
    }
  } else {
    for (const auto& ob : p_.observations) {
      if (seeded[ob.point]) continue;
      seeded[ob.point] = true;
      const int g = p_.frames[ob.frame].zoom_group;
      const Intrinsics k = FromArray(group_k_[g]);
      const Eigen::Vector2d x = UndistortRoughly(dist_init_[g], Normalise(k, ob.pixel));
      const Eigen::Vector3d r = (FrameOrientation(ob.frame) * Eigen::Vector3d(x.x(), x.y(), 1.0)).normalized();
      rays_[ob.point] = {r.x(), r.y(), r.z()};
    }
  }

  if (o_.parallax.mode == BundleParallax::kOn) {
    parallax_ = true;
    const Eigen::Vector3d u = o_.parallax.initial_direction.normalized();
    direction_ = {u.x(), u.y(), u.z()};
    for (int i = 0; i < num_points_ && i < static_cast<int>(p_.initial_parallax.size()); ++i)
      rays_[i][3] = p_.initial_parallax[i];
  }

  use_priors_ = o_.prior_sigma_deg.has_value() && !o_.fix_rotations;
  encoder_const_ = {!o_.estimate_pan_scale, !o_.estimate_pan_offset, !o_.estimate_tilt_scale,
                    !o_.estimate_tilt_offset};
}

// Adds `data` with the elements marked in `constant` held; returns false when every element is.
bool AddWithSubset(ceres::Problem* problem, double* data, int size, const std::vector<int>& constant) {
  if (static_cast<int>(constant.size()) == size) {
    problem->AddParameterBlock(data, size);
    problem->SetParameterBlockConstant(data);
    return false;
  }
  if (constant.empty()) {
    problem->AddParameterBlock(data, size);
  } else {
    problem->AddParameterBlock(data, size, new ceres::SubsetManifold(size, constant));
  }
  return true;
}

std::vector<int> Indices(const bool* flags, int n) {
  std::vector<int> out;
  for (int i = 0; i < n; ++i) {
    if (flags[i]) out.push_back(i);
  }
  return out;
}

Result<void> BundleBuilder::BuildProblem(bool robust_priors) {
  ceres::Problem::Options po;
  po.manifold_ownership = ceres::TAKE_OWNERSHIP;
  po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  po.loss_function_ownership = ceres::TAKE_OWNERSHIP;
  problem_ = std::make_unique<ceres::Problem>(po);
  ceres::Problem& pr = *problem_;

  const int ng = static_cast<int>(p_.groups.size());
  for (int g = 0; g < ng; ++g) AddWithSubset(&pr, group_k_[g].data(), 5, Indices(group_const_[g].data(), 5));
  AddWithSubset(&pr, shared_k_.data(), 5, Indices(shared_const_.data(), 5));
  for (int g = 0; g < ng; ++g) {
    std::array<bool, kMaxDistortionCoeffs> c{};
    for (int i = 0; i < kMaxDistortionCoeffs; ++i) {
      c[i] = o_.fix_distortion || i >= NumDistortionCoeffs(dist_init_[g].model);
    }
    AddWithSubset(&pr, dist_[g].data(), kMaxDistortionCoeffs, Indices(c.data(), kMaxDistortionCoeffs));
  }
  const bool general = o_.rotation_model == BundleRotationModel::kGeneral && !head_mode_;
  if (head_mode_) AddWithSubset(&pr, head_.data(), kNumHeadTerms, Indices(head_const_.data(), kNumHeadTerms));
  for (size_t f = 0; f < p_.frames.size(); ++f) {
    if (general) {
      pr.AddParameterBlock(rot_[f].data(), 4, new ceres::EigenQuaternionManifold);
    } else {
      pr.AddParameterBlock(rot_[f].data(), 2);
    }
    if (RotationFixed(static_cast<int>(f))) pr.SetParameterBlockConstant(rot_[f].data());
  }
  for (int i = 0; i < num_points_; ++i) {
    if (!point_used_[i]) continue;
    if (parallax_) {
      // The ray on the sphere and its parallax on the real line, one block, so that the Schur
      // elimination takes both (the reduced camera system does not grow with the tracks).
      pr.AddParameterBlock(rays_[i].data(), 4,
                           new ceres::ProductManifold<ceres::SphereManifold<3>, ceres::EuclideanManifold<1>>());
    } else {
      pr.AddParameterBlock(rays_[i].data(), 3, new ceres::SphereManifold<3>());
    }
  }
  if (parallax_) {
    pr.AddParameterBlock(direction_.data(), 3, new ceres::SphereManifold<3>());
    // q >= 0: see SolveOnce.
    if (bound_parallax_) {
      for (int i = 0; i < num_points_; ++i)
        if (point_used_[i]) pr.SetParameterLowerBound(rays_[i].data(), 3, 0.0);
    }
  }
  AddWithSubset(&pr, encoder_.data(), 4, Indices(encoder_const_.data(), 4));

  // Every initial ray must be in front of each camera that sees it, or the residual is undefined.
  for (const auto& ob : p_.observations) {
    const auto& t = rays_[ob.point];
    Eigen::Vector3d d = FrameOrientation(ob.frame).transpose() * Eigen::Vector3d(t[0], t[1], t[2]);
    if (parallax_) d -= t[3] * Eigen::Vector3d(direction_[0], direction_[1], direction_[2]);
    if (!(d.z() > 1e-6)) {
      return MakeError(Errc::kDegenerateInput,
                       Cat("point ", ob.point, " is behind frame ", ob.frame, " under the initial orientation"));
    }
  }

  for (const auto& ob : p_.observations) {
    const int g = p_.frames[ob.frame].zoom_group;
    ceres::LossFunction* loss = nullptr;
    if (o_.loss == BundleLoss::kHuber) loss = new ceres::HuberLoss(o_.loss_scale_px);
    if (o_.loss == BundleLoss::kCauchy) loss = new ceres::CauchyLoss(o_.loss_scale_px);
    const auto model = dist_init_[g].model;
    const double r2 = dist_init_[g].r2;
    if (parallax_) {
      pr.AddResidualBlock(bundle_internal::CreateParallaxCost(ParallaxKind(), any_shared_, layout_, model, r2, ob.pixel),
                          loss, ParallaxBlocks(ob, rays_[ob.point].data(), direction_.data()));
    } else if (head_mode_) {
      if (any_shared_) {
        pr.AddResidualBlock(bundle_internal::ReprojectionCostHead::Create(layout_, model, r2, ob.pixel), loss,
                            group_k_[g].data(), shared_k_.data(), dist_[g].data(), rot_[ob.frame].data(), head_.data(),
                            rays_[ob.point].data());
      } else {
        pr.AddResidualBlock(bundle_internal::ReprojectionCostHead::CreateUnshared(layout_, model, r2, ob.pixel), loss,
                            group_k_[g].data(), dist_[g].data(), rot_[ob.frame].data(), head_.data(),
                            rays_[ob.point].data());
      }
    } else if (any_shared_) {
      ceres::CostFunction* cost = general ? bundle_internal::ReprojectionCostGeneral::Create(layout_, model, r2, ob.pixel)
                                          : bundle_internal::ReprojectionCostPanTilt::Create(layout_, model, r2, ob.pixel);
      pr.AddResidualBlock(cost, loss, group_k_[g].data(), shared_k_.data(), dist_[g].data(),
                          rot_[ob.frame].data(), rays_[ob.point].data());
    } else {
      ceres::CostFunction* cost = general ? bundle_internal::CreateGeneralUnshared(layout_, model, r2, ob.pixel)
                                          : bundle_internal::CreatePanTiltUnshared(layout_, model, r2, ob.pixel);
      pr.AddResidualBlock(cost, loss, group_k_[g].data(), dist_[g].data(), rot_[ob.frame].data(),
                          rays_[ob.point].data());
    }
    num_reprojection_residuals_ += 2;
  }
  if (o_.principal_point_sigma_px && !(o_.fixed.cx && o_.fixed.cy)) {
    const Eigen::Vector2d centre = o_.principal_point_prior_px.value_or(
        Eigen::Vector2d(0.5 * p_.image_size.width, 0.5 * p_.image_size.height));
    const double weight = o_.principal_point_prior_noise_px / *o_.principal_point_sigma_px;
    if (layout_.from_shared[3] || layout_.from_shared[4]) {
      pr.AddResidualBlock(bundle_internal::PrincipalPointPriorCost::Create(centre, weight), nullptr, shared_k_.data());
      num_prior_residuals_ += 2;
    } else {
      for (int g = 0; g < ng; ++g) {
        pr.AddResidualBlock(bundle_internal::PrincipalPointPriorCost::Create(centre, weight), nullptr,
                            group_k_[g].data());
        num_prior_residuals_ += 2;
      }
    }
  }
  for (const PrincipalPointLink& l : o_.principal_point_links) {
    const Eigen::Vector2d weight = o_.principal_point_prior_noise_px * l.sigma_px.cwiseInverse();
    pr.AddResidualBlock(bundle_internal::PrincipalPointLinkCost::Create(l.zoom_centre_px, weight), nullptr,
                        group_k_[l.from_group].data(), group_k_[l.to_group].data());
    num_prior_residuals_ += 2;
  }
  if (head_mode_) {
    const BundleHeadOptions& h = *o_.head;
    for (size_t f = 0; f < p_.frames.size(); ++f) {
      const auto& fr = p_.frames[f];
      ceres::CostFunction* cost = head_internal::EncoderReadingPrior::Create(
          DegToRad(*fr.pan_deg), DegToRad(*fr.tilt_deg), DegToRad(h.pan_sigma_deg), DegToRad(h.tilt_sigma_deg),
          h.prior_noise_px);
      ceres::LossFunction* loss =
          robust_priors ? new ceres::CauchyLoss(o_.outvote_sigmas * h.prior_noise_px) : nullptr;
      pr.AddResidualBlock(cost, loss, rot_[f].data());
      num_prior_residuals_ += 2;
    }
  }
  if (use_priors_) {
    const double sigma_rad = DegToRad(*o_.prior_sigma_deg);
    for (size_t f = 0; f < p_.frames.size(); ++f) {
      const auto& fr = p_.frames[f];
      if (!fr.pan_deg && !fr.tilt_deg) continue;
      const bool rot_const = RotationFixed(static_cast<int>(f));
      const bool enc_const = std::all_of(encoder_const_.begin(), encoder_const_.end(), [](bool b) { return b; });
      if (rot_const && enc_const) continue;  // nothing left for this prior to move
      bundle_internal::PriorSpec spec;
      spec.has_pan = fr.pan_deg.has_value();
      spec.has_tilt = fr.tilt_deg.has_value();
      spec.pan_rad = DegToRad(fr.pan_deg.value_or(0.0));
      spec.tilt_rad = DegToRad(fr.tilt_deg.value_or(0.0));
      spec.sigma_rad = sigma_rad;
      ceres::CostFunction* cost = general ? bundle_internal::AnglePriorCostGeneral::Create(spec)
                                          : bundle_internal::AnglePriorCostPanTilt::Create(spec);
      ceres::LossFunction* loss = robust_priors ? new ceres::CauchyLoss(o_.outvote_sigmas) : nullptr;
      pr.AddResidualBlock(cost, loss, rot_[f].data(), encoder_.data());
      num_prior_residuals_ += (spec.has_pan ? 1 : 0) + (spec.has_tilt ? 1 : 0);
    }
  }
  return {};
}

bool BundleBuilder::AnyPriorOutvoted() const {
  if (head_mode_) {
    for (size_t f = 0; f < p_.frames.size(); ++f) {
      const double dp = std::abs(RadToDeg(rot_[f][0]) - *p_.frames[f].pan_deg);
      const double dt = std::abs(RadToDeg(rot_[f][1]) - *p_.frames[f].tilt_deg);
      if (dp > std::max(o_.outvote_sigmas * o_.head->pan_sigma_deg, o_.outvote_min_deg) ||
          dt > std::max(o_.outvote_sigmas * o_.head->tilt_sigma_deg, o_.outvote_min_deg)) {
        return true;
      }
    }
    return false;
  }
  if (!use_priors_) return false;
  const double thr = std::max(o_.outvote_sigmas * *o_.prior_sigma_deg, o_.outvote_min_deg);
  const auto wrap = [](double deg) { return RadToDeg(bundle_internal::WrapAngle(DegToRad(deg))); };
  for (size_t f = 0; f < p_.frames.size(); ++f) {
    const PanTiltRoll a = PanTiltRollFromOrientation(FrameOrientation(static_cast<int>(f)));
    const auto& in = p_.frames[f];
    if (in.pan_deg && std::abs(wrap(a.pan_deg - (encoder_[0] * *in.pan_deg + RadToDeg(encoder_[1])))) > thr) return true;
    if (in.tilt_deg && std::abs(wrap(a.tilt_deg - (encoder_[2] * *in.tilt_deg + RadToDeg(encoder_[3])))) > thr) return true;
  }
  return false;
}

// With parallax, q >= 0 is a Ceres bound, but only when needed: measured on exact data, the
// projected steps of a bound stall LM far from the solution (100 iterations, 0.04 px RMS), where the
// free solve converges to the truth in 30-50. So the solve is free first; if it ends with a track
// below zero, those are set to 0 and it is solved again from there with the bound.
Result<ceres::Solver::Summary> BundleBuilder::SolveOnce(bool robust_priors) {
  bound_parallax_ = false;
  auto free = SolveOnceWith(robust_priors);
  if (!free || !parallax_) return free;
  bool negative = false;
  for (int i = 0; i < num_points_; ++i) {
    if (point_used_[i] && rays_[i][3] < 0.0) {
      negative = true;
      rays_[i][3] = 0.0;
    }
  }
  if (!negative) return free;
  bound_parallax_ = true;
  auto bounded = SolveOnceWith(robust_priors);
  if (bounded) bounded->iterations.insert(bounded->iterations.begin(), free->iterations.begin() + 1, free->iterations.end());
  return bounded;
}

Result<ceres::Solver::Summary> BundleBuilder::SolveOnceWith(bool robust_priors) {
  num_reprojection_residuals_ = 0;
  num_prior_residuals_ = 0;
  if (auto b = BuildProblem(robust_priors); !b) return std::unexpected(b.error());
  ceres::Problem& pr = *problem_;
  ceres::Solver::Options so;
  so.minimizer_type = ceres::TRUST_REGION;
  so.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  so.linear_solver_type = p_.frames.size() > 60 && ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::SUITE_SPARSE)
                              ? ceres::SPARSE_SCHUR
                              : ceres::DENSE_SCHUR;
  auto* ordering = new ceres::ParameterBlockOrdering;
  for (int i = 0; i < num_points_; ++i) {
    if (point_used_[i]) ordering->AddElementToGroup(rays_[i].data(), 0);
  }
  std::vector<double*> blocks;
  pr.GetParameterBlocks(&blocks);
  for (double* b : blocks) {
    if (!ordering->IsMember(b)) ordering->AddElementToGroup(b, 1);
  }
  so.linear_solver_ordering.reset(ordering);
  so.max_num_iterations = o_.max_iterations;
  so.function_tolerance = o_.function_tolerance;
  so.gradient_tolerance = o_.gradient_tolerance;
  so.parameter_tolerance = o_.parameter_tolerance;
  so.num_threads = o_.num_threads;
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &pr, &summary);
  if (summary.termination_type == ceres::FAILURE || !std::isfinite(summary.final_cost)) {
    return MakeError(Errc::kSolverFailure, "Ceres failed: " + summary.message);
  }
  return summary;
}

bundle_internal::ParallaxRotationKind BundleBuilder::ParallaxKind() const {
  if (head_mode_) return bundle_internal::ParallaxRotationKind::kHead;
  return o_.rotation_model == BundleRotationModel::kPanTilt ? bundle_internal::ParallaxRotationKind::kPanTilt
                                                            : bundle_internal::ParallaxRotationKind::kGeneral;
}

std::vector<double*> BundleBuilder::ParallaxBlocks(const BundleObservation& ob, double* track, double* direction) {
  const int g = p_.frames[ob.frame].zoom_group;
  std::vector<double*> b{group_k_[g].data()};
  if (any_shared_) b.push_back(shared_k_.data());
  b.push_back(dist_[g].data());
  b.push_back(rot_[ob.frame].data());
  if (head_mode_) b.push_back(head_.data());
  b.push_back(track);
  b.push_back(direction);
  return b;
}

bool BundleBuilder::Project(const BundleObservation& ob, double* pixel) const {
  const int g = p_.frames[ob.frame].zoom_group;
  const Eigen::Matrix3d r = FrameOrientation(ob.frame);
  if (parallax_) {
    return bundle_internal::ProjectWithParallax(layout_, dist_init_[g].model, dist_init_[g].r2, group_k_[g].data(),
                                                shared_k_.data(), dist_[g].data(), r, rays_[ob.point].data(),
                                                direction_.data(), pixel);
  }
  return bundle_internal::ProjectToPixel(layout_, dist_init_[g].model, dist_init_[g].r2, group_k_[g].data(),
                                         shared_k_.data(), dist_[g].data(), r, rays_[ob.point].data(), pixel);
}

// The score test for parallax at a rays-at-infinity solution. Per track, the gradient g and the
// information H of a translation c of the camera centre, seen by that track alone (the point in
// camera axes R^T d - c), with the track's own ray marginalised and the residuals weighted as the
// robust loss weighs them (IRLS). Without parallax g ~ N(0, sigma^2 H): the scatter
// M = sum g g^T / sigma^2, whitened by sum H, is the identity up to sampling. Parallax makes every
// track's best translation lie along the one offset direction (times its own q minus the uniform
// part the principal point and focal length absorbed), a mismatch anywhere; so a large eigenvalue
// that stands out of the other two is parallax, and its eigenvector the offset's direction. Each
// track's statistic g^T H^-1 g / sigma^2 is capped so that no single mismatched track decides.
BundleParallaxTest BundleBuilder::TestForParallax() {
  BundleParallaxTest t;
  t.run = true;
  const BundleParallaxOptions& po = o_.parallax;
  std::vector<double> err;
  err.reserve(p_.observations.size());
  for (const auto& ob : p_.observations) {
    double px[2];
    if (Project(ob, px)) err.push_back((Eigen::Vector2d(px[0], px[1]) - ob.pixel).norm());
  }
  if (err.empty()) return t;
  std::nth_element(err.begin(), err.begin() + err.size() / 2, err.end());
  // The median length of a 2-d Gaussian residual is 1.1774 sigma. Below a thousandth of a pixel
  // the residuals are rounding, not measurement, and say nothing about parallax.
  const double sigma = std::max(err[err.size() / 2] / 1.1774, kMinParallaxTestNoisePx);
  std::unique_ptr<ceres::LossFunction> loss;
  if (o_.loss == BundleLoss::kHuber) loss = std::make_unique<ceres::HuberLoss>(o_.loss_scale_px);
  if (o_.loss == BundleLoss::kCauchy) loss = std::make_unique<ceres::CauchyLoss>(o_.loss_scale_px);

  std::vector<std::vector<int>> obs_of(num_points_);
  for (size_t k = 0; k < p_.observations.size(); ++k) obs_of[p_.observations[k].point].push_back(static_cast<int>(k));
  struct TrackScore {
    int point;
    Eigen::Matrix3d h;
    Eigen::Vector3d g;  // uncapped
    double stat;
  };
  std::vector<TrackScore> tracks;
  std::array<double, 3> no_translation{0.0, 0.0, 0.0};
  for (int i = 0; i < num_points_; ++i) {
    if (obs_of[i].size() < 2) continue;
    std::array<double, 4> track{rays_[i][0], rays_[i][1], rays_[i][2], 1.0};
    const Eigen::Vector3d d(track[0], track[1], track[2]);
    const Eigen::Vector3d any = std::abs(d.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
    Eigen::Matrix<double, 3, 2> tangent;
    tangent.col(0) = d.cross(any).normalized();
    tangent.col(1) = d.cross(tangent.col(0)).normalized();
    Eigen::Matrix2d a = Eigen::Matrix2d::Zero();
    Eigen::Matrix<double, 2, 3> b = Eigen::Matrix<double, 2, 3>::Zero();
    Eigen::Matrix3d c = Eigen::Matrix3d::Zero();
    Eigen::Vector2d gd = Eigen::Vector2d::Zero();
    Eigen::Vector3d gc = Eigen::Vector3d::Zero();
    for (int k : obs_of[i]) {
      const BundleObservation& ob = p_.observations[k];
      const int g = p_.frames[ob.frame].zoom_group;
      std::unique_ptr<ceres::CostFunction> cost(bundle_internal::CreateParallaxCost(
          ParallaxKind(), any_shared_, layout_, dist_init_[g].model, dist_init_[g].r2, ob.pixel));
      std::vector<double*> blocks = ParallaxBlocks(ob, track.data(), no_translation.data());
      double residual[2];
      double j_track[8], j_c[6];
      std::vector<double*> jac(blocks.size(), nullptr);
      jac[blocks.size() - 2] = j_track;
      jac[blocks.size() - 1] = j_c;
      if (!cost->Evaluate(blocks.data(), residual, jac.data())) continue;
      Eigen::Vector2d r(residual[0], residual[1]);
      const Eigen::Map<const Eigen::Matrix<double, 2, 4, Eigen::RowMajor>> jt(j_track);
      Eigen::Matrix2d jd = jt.leftCols<3>() * tangent;
      Eigen::Matrix<double, 2, 3> jc = Eigen::Map<const Eigen::Matrix<double, 2, 3, Eigen::RowMajor>>(j_c);
      if (loss) {
        double rho[3];
        loss->Evaluate(r.squaredNorm(), rho);
        const double w = std::sqrt(std::max(rho[1], 0.0));
        r *= w;
        jd *= w;
        jc *= w;
      }
      a += jd.transpose() * jd;
      b += jd.transpose() * jc;
      c += jc.transpose() * jc;
      gd += jd.transpose() * r;
      gc += jc.transpose() * r;
    }
    if (!(std::abs(a.determinant()) > 1e-300)) continue;
    const Eigen::Matrix2d ainv = a.inverse();
    Eigen::Matrix3d h = c - b.transpose() * ainv * b;
    h = 0.5 * (h + h.transpose());
    const Eigen::Vector3d g = gc - b.transpose() * ainv * gd;
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eh(h);
    const double lmax = eh.eigenvalues().maxCoeff();
    if (!(lmax > 0.0)) continue;
    double stat = 0.0;
    for (int e = 0; e < 3; ++e) {
      const double l = eh.eigenvalues()(e);
      if (l > 1e-9 * lmax) stat += std::pow(eh.eigenvectors().col(e).dot(g), 2) / l;
    }
    tracks.push_back({i, h, g, stat / (sigma * sigma)});
  }
  t.tracks = static_cast<int>(tracks.size());
  if (t.tracks < po.min_tracks) return t;
  Eigen::Matrix3d h_sum = Eigen::Matrix3d::Zero(), m = Eigen::Matrix3d::Zero();
  for (const TrackScore& ts : tracks) {
    h_sum += ts.h;
    const double cap = ts.stat > po.track_score_cap ? std::sqrt(po.track_score_cap / ts.stat) : 1.0;
    const Eigen::Vector3d g = cap * ts.g;
    m += g * g.transpose() / (sigma * sigma);
  }
  const Eigen::LLT<Eigen::Matrix3d> llt(h_sum);
  if (llt.info() != Eigen::Success) return t;
  const Eigen::Matrix3d l = llt.matrixL();
  const Eigen::Matrix3d linv = l.inverse();
  const Eigen::Matrix3d w = linv * m * linv.transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> ew(0.5 * (w + w.transpose()));
  const Eigen::Vector3d lambda = ew.eigenvalues();  // ascending
  t.strength = lambda(2);
  t.anisotropy = lambda(1) > 0.0 ? lambda(2) / lambda(1) : std::numeric_limits<double>::infinity();
  t.detected = t.strength >= po.min_strength && t.anisotropy >= po.min_anisotropy;
  if (!t.detected) return t;
  // The direction: the generalised eigenvector (M v = lambda H v), back from the whitened axes.
  Eigen::Vector3d u = (linv.transpose() * ew.eigenvectors().col(2)).normalized();
  // Each track's own translation along u. With q_i >= 0 it is q_i minus the uniform part q0 the
  // rays-at-infinity solution absorbed, so it is bounded below by -q0 and reaches q_max - q0
  // above; the sign whose lower tail is the shorter is taken (a scene mostly far with some near
  // surfaces: the usual case), and q0 from that tail.
  std::vector<double> rel(tracks.size());
  std::vector<double> sorted;
  for (size_t k = 0; k < tracks.size(); ++k) {
    const double huu = u.dot(tracks[k].h * u);
    rel[k] = huu > 0.0 ? -u.dot(tracks[k].g) / huu : 0.0;
    sorted.push_back(rel[k]);
  }
  std::sort(sorted.begin(), sorted.end());
  const auto quantile = [&](double f) { return sorted[static_cast<size_t>(f * static_cast<double>(sorted.size() - 1))]; };
  double low = quantile(0.02), high = quantile(0.98);
  if (high + low < 0.0) {
    u = -u;
    for (double& x : rel) x = -x;
    std::swap(low, high);
    low = -low;
    high = -high;
  }
  (void)high;
  direction_ = {u.x(), u.y(), u.z()};
  // Every track starts at infinity: measured, a start at q0 + rel stalls at the bound q = 0 for the
  // tracks it puts there (Ceres projects bounded steps), where one at 0 converges.
  for (int i = 0; i < num_points_; ++i) rays_[i][3] = 0.0;
  return t;
}

Result<RotatingBundleResult> BundleBuilder::Run() {
  if (auto v = Validate(); !v) return std::unexpected(v.error());
  InitialiseParameters();
  auto first = SolveOnce(false);
  if (!first) return std::unexpected(first.error());
  ceres::Solver::Summary summary = *first;
  int iterations = static_cast<int>(summary.iterations.size()) - 1;
  bool resolved = false;
  if (o_.robust_priors && AnyPriorOutvoted()) {
    // The quadratic priors disagree grossly with the images: solve again from here with the priors
    // under a Cauchy loss, so that the images win instead of a compromise.
    auto second = SolveOnce(true);
    if (!second) return std::unexpected(second.error());
    summary = *second;
    iterations += static_cast<int>(summary.iterations.size()) - 1;
    resolved = true;
  }
  if (o_.parallax.mode == BundleParallax::kAuto && o_.max_iterations > 0) {
    parallax_test_ = TestForParallax();
    if (parallax_test_.detected) {
      // From the rays-at-infinity solution, with the start the test found. The model with
      // parallax contains the one without (q = 0), so it must fit at least as well; when it
      // does not (a local minimum), the rays-at-infinity solution stands.
      const auto group_k = group_k_;
      const auto shared_k = shared_k_;
      const auto dist = dist_;
      const auto rot = rot_;
      auto rays = rays_;
      const auto encoder = encoder_;
      const auto head = head_;
      parallax_ = true;
      auto again = SolveOnce(resolved);
      if (!again) return std::unexpected(again.error());
      iterations += static_cast<int>(again->iterations.size()) - 1;
      if (again->final_cost < summary.final_cost) {
        summary = *again;
      } else {
        group_k_ = group_k;
        shared_k_ = shared_k;
        dist_ = dist;
        rot_ = rot;
        for (auto& r : rays) r[3] = 0.0;
        rays_ = rays;
        encoder_ = encoder;
        head_ = head;
        parallax_ = false;
        num_reprojection_residuals_ = 0;
        num_prior_residuals_ = 0;
        if (auto b = BuildProblem(resolved); !b) return std::unexpected(b.error());
      }
    }
  }
  ceres::Problem& pr = *problem_;
  std::vector<double*> blocks;
  pr.GetParameterBlocks(&blocks);

  RotatingBundleResult res;
  const int ng = static_cast<int>(p_.groups.size());
  for (int g = 0; g < ng; ++g) {
    std::array<double, 5> k{};
    for (int i = 0; i < 5; ++i) k[i] = layout_.from_shared[i] ? shared_k_[i] : group_k_[g][i];
    if (o_.square_pixels) k[1] = k[0];
    res.intrinsics.push_back(FromArray(k));
    Distortion d = dist_init_[g];
    for (int i = 0; i < kMaxDistortionCoeffs; ++i) d.coeffs[i] = dist_[g][i];
    res.distortion.push_back(d);
  }
  res.encoder = {encoder_[0], RadToDeg(encoder_[1]), encoder_[2], RadToDeg(encoder_[3])};
  if (head_mode_) {
    res.head = HeadGeometry::FromBlock(head_.data());
    // The record's meaning: true = scale * reported + offset, so the encoder correction says the same.
    res.encoder = {res.head->pan_scale, 0.0, res.head->tilt_scale, res.head->tilt_offset_deg};
  }
  for (size_t f = 0; f < p_.frames.size(); ++f) {
    BundleFrameResult fr;
    fr.id = p_.frames[f].id;
    fr.ref_from_cam = FrameOrientation(static_cast<int>(f));
    fr.angles = PanTiltRollFromOrientation(fr.ref_from_cam);
    const auto& in = p_.frames[f];
    if (head_mode_) {
      // The solved encoder reading minus the reported one.
      fr.pan_prior_residual_deg = RadToDeg(rot_[f][0]) - *in.pan_deg;
      fr.tilt_prior_residual_deg = RadToDeg(rot_[f][1]) - *in.tilt_deg;
      if (std::abs(*fr.pan_prior_residual_deg) > std::max(o_.outvote_sigmas * o_.head->pan_sigma_deg, o_.outvote_min_deg) ||
          std::abs(*fr.tilt_prior_residual_deg) > std::max(o_.outvote_sigmas * o_.head->tilt_sigma_deg, o_.outvote_min_deg))
        res.priors_outvoted = true;
    }
    if (use_priors_) {
      const auto wrap = [](double deg) { return RadToDeg(bundle_internal::WrapAngle(DegToRad(deg))); };
      const double thr = std::max(o_.outvote_sigmas * *o_.prior_sigma_deg, o_.outvote_min_deg);
      if (in.pan_deg) {
        fr.pan_prior_residual_deg = wrap(fr.angles.pan_deg - (res.encoder.pan_scale * *in.pan_deg + res.encoder.pan_offset_deg));
        if (std::abs(*fr.pan_prior_residual_deg) > thr) res.priors_outvoted = true;
      }
      if (in.tilt_deg) {
        fr.tilt_prior_residual_deg =
            wrap(fr.angles.tilt_deg - (res.encoder.tilt_scale * *in.tilt_deg + res.encoder.tilt_offset_deg));
        if (std::abs(*fr.tilt_prior_residual_deg) > thr) res.priors_outvoted = true;
      }
    }
    res.frames.push_back(fr);
  }
  for (int i = 0; i < num_points_; ++i) res.rays.emplace_back(rays_[i][0], rays_[i][1], rays_[i][2]);
  res.parallax.test = parallax_test_;
  res.parallax.estimated = parallax_;
  res.parallax.parallax.assign(num_points_, 0.0);
  if (parallax_) {
    res.parallax.direction = Eigen::Vector3d(direction_[0], direction_[1], direction_[2]).normalized();
    std::vector<double> used;
    for (int i = 0; i < num_points_; ++i) {
      res.parallax.parallax[i] = rays_[i][3];
      if (point_used_[i]) used.push_back(rays_[i][3]);
    }
    if (!used.empty()) {
      res.parallax.max_parallax = *std::max_element(used.begin(), used.end());
      std::nth_element(used.begin(), used.begin() + used.size() / 2, used.end());
      res.parallax.median_parallax = used[used.size() / 2];
    }
  }

  // RMS of the plain reprojection residuals (no loss, no priors).
  double sum_sq = 0.0;
  for (const auto& ob : p_.observations) {
    const int g = p_.frames[ob.frame].zoom_group;
    (void)g;
    double px[2];
    if (!Project(ob, px)) {
      return MakeError(Errc::kSolverFailure, Cat("point ", ob.point, " ended behind frame ", ob.frame));
    }
    const double e2 = (Eigen::Vector2d(px[0], px[1]) - ob.pixel).squaredNorm();
    sum_sq += e2;
    res.observation_error_px.push_back(std::sqrt(e2));
  }
  res.rms_px = std::sqrt(sum_sq / num_reprojection_residuals_);
  res.initial_cost = first->initial_cost;
  res.robust_prior_resolve = resolved;
  res.final_cost = summary.final_cost;
  res.termination = std::string(ceres::TerminationTypeToString(summary.termination_type)) + ": " + summary.message;
  res.iterations = iterations;
  res.converged = summary.termination_type == ceres::CONVERGENCE;
  res.num_residuals = num_reprojection_residuals_ + num_prior_residuals_;
  res.num_free_params = 0;
  for (double* b : blocks) {
    if (!pr.IsParameterBlockConstant(b)) res.num_free_params += pr.ParameterBlockTangentSize(b);
  }
  const int dof = res.num_residuals - res.num_free_params;
  res.residual_variance = dof > 0 ? 2.0 * res.final_cost / dof : 0.0;
  if (o_.compute_uncertainty) ComputeUncertainty(&res);
  return res;
}

void BundleBuilder::ComputeUncertainty(RotatingBundleResult* res) {
  ceres::Problem& pr = *problem_;
  const int ng = static_cast<int>(p_.groups.size());
  // Column layout: rays first (2 tangent coordinates each), then everything else that is free.
  std::vector<Block> ray_blocks, other_blocks;
  // A track's tangent coordinates: its ray's two, and its parallax with the parallax terms.
  const int tt = parallax_ ? 3 : 2;
  for (int i = 0; i < num_points_; ++i) {
    if (point_used_[i]) ray_blocks.push_back({rays_[i].data(), tt, {}});
  }
  const auto add_other = [&](double* data, const bool* constant, int size, ParamInfo::Kind kind, int group) {
    if (pr.IsParameterBlockConstant(data)) return;
    Block b{data, pr.ParameterBlockTangentSize(data), {}};
    for (int i = 0; i < size; ++i) {
      if (constant == nullptr || !constant[i]) b.info.push_back({kind, group, i});
    }
    other_blocks.push_back(std::move(b));
  };
  for (int g = 0; g < ng; ++g) add_other(group_k_[g].data(), group_const_[g].data(), 5, ParamInfo::Kind::kIntrinsic, g);
  add_other(shared_k_.data(), shared_const_.data(), 5, ParamInfo::Kind::kIntrinsic, -1);
  for (int g = 0; g < ng; ++g) {
    std::array<bool, kMaxDistortionCoeffs> c{};
    for (int i = 0; i < kMaxDistortionCoeffs; ++i) c[i] = o_.fix_distortion || i >= NumDistortionCoeffs(dist_init_[g].model);
    add_other(dist_[g].data(), c.data(), kMaxDistortionCoeffs, ParamInfo::Kind::kDistortion, g);
  }
  for (size_t f = 0; f < p_.frames.size(); ++f) {
    if (pr.IsParameterBlockConstant(rot_[f].data())) continue;
    Block b{rot_[f].data(), pr.ParameterBlockTangentSize(rot_[f].data()), {}};
    for (int i = 0; i < b.tangent_size; ++i) b.info.push_back({ParamInfo::Kind::kRotation, static_cast<int>(f), i});
    other_blocks.push_back(std::move(b));
  }
  add_other(encoder_.data(), encoder_const_.data(), 4, ParamInfo::Kind::kEncoder, -1);
  if (head_mode_) add_other(head_.data(), head_const_.data(), kNumHeadTerms, ParamInfo::Kind::kHead, -1);
  if (parallax_) {
    Block b{direction_.data(), 2, {}};
    for (int i = 0; i < 2; ++i) b.info.push_back({ParamInfo::Kind::kParallaxDirection, -1, i});
    other_blocks.push_back(std::move(b));
  }

  ceres::Problem::EvaluateOptions eo;
  for (const auto& b : ray_blocks) eo.parameter_blocks.push_back(b.data);
  for (const auto& b : other_blocks) eo.parameter_blocks.push_back(b.data);
  ceres::CRSMatrix jac;
  double cost = 0.0;
  std::vector<double> residuals;
  if (!pr.Evaluate(eo, &cost, &residuals, nullptr, &jac)) return;

  const int nr = tt * static_cast<int>(ray_blocks.size());
  int no = 0;
  std::vector<ParamInfo> info;
  for (const auto& b : other_blocks) {
    no += b.tangent_size;
    info.insert(info.end(), b.info.begin(), b.info.end());
  }
  if (head_mode_) {
    for (int i = 0; i < kNumHeadTerms; ++i) {
      if (head_const_[i]) res->head_uncertainty[i] = {std::nullopt, "held at its given value"};
    }
  }
  if (no == 0) {
    res->stddev.assign(ng, {});
    return;
  }
  // H = J^T J, assembled row by row: the track-track part is block diagonal (each residual sees one
  // track), so only A (per track), B (track x other) and C (other x other) are kept. Blocks are 3x3;
  // without parallax the third coordinate is a placeholder with A = 1 there and no coupling.
  std::vector<Eigen::Matrix3d> a(ray_blocks.size(), Eigen::Matrix3d::Zero());
  if (tt == 2)
    for (auto& ai : a) ai(2, 2) = 1.0;
  Eigen::MatrixXd c = Eigen::MatrixXd::Zero(no, no);
  // Accumulate per ray a dense 2 x no block only over the columns it touches.
  std::vector<std::vector<int>> ray_cols(ray_blocks.size());
  std::vector<std::vector<Eigen::Vector3d>> ray_vals(ray_blocks.size());
  // For the sandwich covariance: per ray, J_ray^T r and J_other^T r (on ray_cols), and the
  // information of the rows that see no ray (the priors).
  const bool sandwich = o_.robust_covariance && static_cast<int>(residuals.size()) == jac.num_rows;
  std::vector<Eigen::Vector3d> ray_score(ray_blocks.size(), Eigen::Vector3d::Zero());
  std::vector<std::vector<double>> other_score(ray_blocks.size());
  Eigen::MatrixXd prior_info = Eigen::MatrixXd::Zero(sandwich ? no : 0, sandwich ? no : 0);
  for (int row = 0; row < jac.num_rows; ++row) {
    int ray = -1;
    Eigen::Vector3d ray_j = Eigen::Vector3d::Zero();
    std::vector<std::pair<int, double>> others;
    for (int k = jac.rows[row]; k < jac.rows[row + 1]; ++k) {
      const int col = jac.cols[k];
      if (col < nr) {
        ray = col / tt;
        ray_j(col % tt) = jac.values[k];
      } else {
        others.emplace_back(col - nr, jac.values[k]);
      }
    }
    for (const auto& [i, vi] : others) {
      for (const auto& [j, vj] : others) c(i, j) += vi * vj;
    }
    if (ray >= 0) {
      a[ray] += ray_j * ray_j.transpose();
      const double r = sandwich ? residuals[static_cast<size_t>(row)] : 0.0;
      if (sandwich) ray_score[ray] += ray_j * r;
      for (const auto& [i, vi] : others) {
        auto& cols = ray_cols[ray];
        auto it = std::find(cols.begin(), cols.end(), i);
        if (it == cols.end()) {
          cols.push_back(i);
          ray_vals[ray].push_back(ray_j * vi);
          if (sandwich) other_score[ray].push_back(vi * r);
        } else {
          ray_vals[ray][it - cols.begin()] += ray_j * vi;
          if (sandwich) other_score[ray][it - cols.begin()] += vi * r;
        }
      }
    } else if (sandwich) {
      for (const auto& [i, vi] : others) {
        for (const auto& [j, vj] : others) prior_info(i, j) += vi * vj;
      }
    }
  }
  // S = C - B^T A^-1 B, the information of the non-ray parameters with the rays marginalised.
  Eigen::MatrixXd s = c;
  for (size_t r = 0; r < ray_blocks.size(); ++r) {
    const double det = a[r].determinant();
    if (!(std::abs(det) > 1e-300)) continue;
    const Eigen::Matrix3d ainv = a[r].inverse();
    const auto& cols = ray_cols[r];
    const auto& vals = ray_vals[r];
    for (size_t i = 0; i < cols.size(); ++i) {
      const Eigen::Vector3d t = ainv * vals[i];
      for (size_t j = 0; j < cols.size(); ++j) s(cols[i], cols[j]) -= t.dot(vals[j]);
    }
  }
  s = 0.5 * (s + s.transpose());
  // Rank-revealing inverse of the Jacobi-scaled information.
  Eigen::VectorXd d = s.diagonal().cwiseMax(0.0).cwiseSqrt();
  const double dmax = d.maxCoeff();
  std::vector<bool> unobservable(no, false);
  Eigen::VectorXd dinv(no);
  for (int i = 0; i < no; ++i) {
    if (!(d(i) > 1e-12 * dmax)) {
      unobservable[i] = true;
      dinv(i) = 0.0;
    } else {
      dinv(i) = 1.0 / d(i);
    }
  }
  const Eigen::MatrixXd sn = dinv.asDiagonal() * s * dinv.asDiagonal();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(sn);
  const Eigen::VectorXd& lambda = eig.eigenvalues();
  const Eigen::MatrixXd& v = eig.eigenvectors();
  const double lmax = lambda.maxCoeff();
  Eigen::VectorXd inv_l = Eigen::VectorXd::Zero(no);
  Eigen::VectorXd null_weight = Eigen::VectorXd::Zero(no);
  for (int k = 0; k < no; ++k) {
    if (lambda(k) > o_.rank_tolerance * lmax) {
      inv_l(k) = 1.0 / lambda(k);
    } else {
      null_weight += v.col(k).cwiseAbs2();
    }
  }
  for (int i = 0; i < no; ++i) {
    if (null_weight(i) > 1e-2) unobservable[i] = true;
  }
  Eigen::MatrixXd cov_n = v * inv_l.asDiagonal() * v.transpose();
  double s2 = res->residual_variance;
  if (sandwich) {
    // M: the tracks' marginalised scores g = J_o^T r - B^T A^-1 J_ray^T r, outer products summed,
    // plus s^2 times the priors' information (a prior is information, not a measured residual).
    Eigen::MatrixXd m = Eigen::MatrixXd::Zero(no, no);
    for (size_t r = 0; r < ray_blocks.size(); ++r) {
      const double det = a[r].determinant();
      if (!(std::abs(det) > 1e-300)) continue;
      const Eigen::Vector3d t = a[r].inverse() * ray_score[r];
      const auto& cols = ray_cols[r];
      std::vector<double> g(cols.size());
      for (size_t i = 0; i < cols.size(); ++i) g[i] = other_score[r][i] - ray_vals[r][i].dot(t);
      for (size_t i = 0; i < cols.size(); ++i)
        for (size_t j = 0; j < cols.size(); ++j) m(cols[i], cols[j]) += g[i] * g[j];
    }
    // The fitted residuals are smaller than the errors by the parameters they fed (the rays
    // most): the usual degrees-of-freedom factor n / (n - p), as in s^2.
    const int dof = res->num_residuals - res->num_free_params;
    if (dof > 0) m *= static_cast<double>(res->num_residuals) / dof;
    m += s2 * prior_info;
    // In the Jacobi-scaled coordinates of cov_n: cov_n (D^-1 M D^-1) cov_n, with s2 = 1.
    const Eigen::MatrixXd mn = dinv.asDiagonal() * m * dinv.asDiagonal();
    cov_n = cov_n * mn * cov_n;
    s2 = 1.0;
  }
  // Nearly degenerate motion (e.g. identical frames whose solved rotations differ by noise) leaves
  // a direction that is observable only through the noise: its deviation is absurd rather than
  // infinite. Such a parameter is reported unobservable, not as a huge number.
  const double size_px = std::max(p_.image_size.width, p_.image_size.height);
  for (int i = 0; i < no; ++i) {
    if (unobservable[i]) continue;
    const double sd = std::sqrt(std::max(0.0, cov_n(i, i) * s2)) * dinv(i);
    const ParamInfo& pi = info[i];
    double limit = std::numeric_limits<double>::infinity();
    switch (pi.kind) {
      case ParamInfo::Kind::kIntrinsic: {
        const int g = pi.group < 0 ? 0 : pi.group;
        const double* k = pi.group < 0 ? shared_k_.data() : group_k_[g].data();
        if (pi.index <= 1) limit = kMaxRelativeFocalStddev * std::abs(k[pi.index]);
        if (pi.index == 2) limit = kMaxRelativeFocalStddev * std::abs(k[0]);
        if (pi.index >= 3) limit = size_px;
        break;
      }
      case ParamInfo::Kind::kDistortion: limit = kMaxDistortionStddev; break;
      case ParamInfo::Kind::kRotation: limit = kMaxRotationStddevRad; break;
      case ParamInfo::Kind::kEncoder: break;
      case ParamInfo::Kind::kHead: limit = pi.index <= 1 ? kMaxHeadScaleStddev : kMaxHeadAngleStddevRad; break;
      case ParamInfo::Kind::kParallaxDirection: limit = kMaxRotationStddevRad; break;
    }
    if (!(sd <= limit)) unobservable[i] = true;
  }
  if (parallax_) {
    // The direction's angular deviation: its two tangent coordinates are angles (radians).
    double var = 0.0;
    bool known = true;
    for (int i = 0; i < no; ++i) {
      if (info[i].kind != ParamInfo::Kind::kParallaxDirection) continue;
      if (unobservable[i]) known = false;
      var += std::max(0.0, cov_n(i, i) * s2) * dinv(i) * dinv(i);
    }
    if (known) res->parallax.direction_sd_deg = RadToDeg(std::sqrt(var));
  }
  if (head_mode_) {
    std::vector<double> sd_all(no, 0.0);
    for (int i = 0; i < no; ++i) sd_all[i] = std::sqrt(std::max(0.0, cov_n(i, i) * s2)) * dinv(i);
    HeadUncertaintyFromInformation(info, v, lambda, lmax, unobservable, sd_all, res);
  }

  res->stddev.assign(ng, {});
  std::set<std::string> names;
  for (int i = 0; i < no; ++i) {
    const ParamInfo& pi = info[i];
    const bool bad = unobservable[i];
    if (bad) {
      switch (pi.kind) {
        case ParamInfo::Kind::kIntrinsic:
          if ((pi.index == 0) && o_.square_pixels) names.insert("focal");
          else if (pi.index >= 3) names.insert("principal_point");
          else names.insert(kIntrinsicNames[pi.index]);
          break;
        case ParamInfo::Kind::kDistortion: names.insert("distortion"); break;
        case ParamInfo::Kind::kRotation: names.insert("rotation"); break;
        case ParamInfo::Kind::kEncoder: break;
        case ParamInfo::Kind::kHead: names.insert(kHeadTermNames[pi.index]); break;
        case ParamInfo::Kind::kParallaxDirection: names.insert("parallax_direction"); break;
      }
      continue;
    }
    if (pi.kind != ParamInfo::Kind::kIntrinsic) continue;
    const double sd = std::sqrt(std::max(0.0, cov_n(i, i) * s2)) * dinv(i);
    for (int g = 0; g < ng; ++g) {
      if (pi.group != -1 && pi.group != g) continue;
      auto& st = res->stddev[g];
      std::optional<double>* slot[5] = {&st.fx, &st.fy, &st.skew, &st.cx, &st.cy};
      *slot[pi.index] = sd;
    }
  }
  res->unobservable.assign(names.begin(), names.end());
}

// Each head term's stddev, or why it has none: the parameters it shares a null (or an absurdly
// weak) direction of the information with are what the poses could not tell it from, and the
// known confounds of a two-axis head are said in their own words (docs/head.md).
void BundleBuilder::HeadUncertaintyFromInformation(const std::vector<ParamInfo>& info, const Eigen::MatrixXd& v,
                                                   const Eigen::VectorXd& lambda, double lmax,
                                                   const std::vector<bool>& unobservable, const std::vector<double>& sd,
                                                   RotatingBundleResult* res) const {
  const int no = static_cast<int>(info.size());
  // The weakest directions: null ones, or within 1e-6 of the largest eigenvalue (the ones that
  // make a deviation absurd).
  std::vector<int> weak;
  for (int k = 0; k < no; ++k) {
    if (lambda(k) <= std::max(o_.rank_tolerance, 1e-6) * lmax) weak.push_back(k);
  }
  if (weak.empty()) {
    int kmin = 0;
    for (int k = 1; k < no; ++k) {
      if (lambda(k) < lambda(kmin)) kmin = k;
    }
    weak.push_back(kmin);
  }
  const auto name_of = [&](const ParamInfo& pi) -> std::string {
    switch (pi.kind) {
      case ParamInfo::Kind::kIntrinsic:
        if (pi.index == 0 && o_.square_pixels) return "focal length";
        return kIntrinsicNames[pi.index];
      case ParamInfo::Kind::kDistortion: return "distortion";
      case ParamInfo::Kind::kRotation: return "the frames' encoder readings";
      case ParamInfo::Kind::kEncoder: return "encoder correction";
      case ParamInfo::Kind::kHead: return kHeadTermNames[pi.index];
      case ParamInfo::Kind::kParallaxDirection: return "parallax direction";
    }
    return "?";
  };
  for (int i = 0; i < no; ++i) {
    if (info[i].kind != ParamInfo::Kind::kHead) continue;
    const int term = info[i].index;
    HeadTermUncertainty& out = res->head_uncertainty[term];
    if (!unobservable[i]) {
      const double scale = term <= 1 ? 1.0 : RadToDeg(1.0);
      out = {sd[i] * scale, ""};
      continue;
    }
    // Partners: the parameters with the largest weight in the weak directions this term is in.
    std::set<std::string> partners;
    for (int k : weak) {
      if (std::abs(v(i, k)) < 0.1) continue;
      for (int j = 0; j < no; ++j) {
        if (j != i && std::abs(v(j, k)) >= 0.3 * std::abs(v(i, k))) partners.insert(name_of(info[j]));
      }
    }
    const auto has = [&](const char* n) { return partners.count(n) > 0; };
    const std::string term_name = kHeadTermNames[term];
    std::string reason;
    if (term == 3 && has("cx")) {
      reason = "collimation is confounded with the principal point's cx / f: only the perspective of a wide field separates them";
    } else if (term == 2 && has("cy")) {
      reason = "the tilt offset is confounded with the principal point's cy / f: only the perspective of a wide field separates them";
    } else if ((term == 4 && has("camera_roll_deg")) || (term == 5 && has("trunnion_deg"))) {
      reason = "trunnion and camera roll are both a roll about the optical axis unless the head tilts";
    } else if (term <= 1 && (has("focal length") || has("fx") || has("fy"))) {
      reason = "the encoder scale is confounded with the focal length at narrow fields: include a wide setting";
    } else if (partners.empty()) {
      reason = "the poses do not pin it";
    } else {
      reason = "the poses do not tell it from";
      bool first = true;
      for (const std::string& p : partners) {
        reason += (first ? " " : ", ") + p;
        first = false;
      }
    }
    out = {std::nullopt, reason};
  }
}

}  // namespace

Result<RotatingBundleResult> SolveRotatingBundle(const RotatingBundleProblem& problem,
                                                 const RotatingBundleOptions& options) {
  BundleBuilder builder(problem, options);
  return builder.Run();
}

}  // namespace ptzcal::calib
