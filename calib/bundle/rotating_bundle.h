// Rotating-camera bundle adjustment: the maximum-likelihood refinement of Hartley, "Self-calibration
// of stationary cameras", Section 8 (Levenberg-Marquardt over K, the rotations R_j and the scene
// points, with any calibration parameter fixable), generalised to
//   - one K and one distortion model (Ma, Chen & Moore models (6), (7), (12)) per zoom setting,
//   - the physical pan-tilt composition of calib/core/rotation.h or a general rotation with roll,
//   - soft priors from the hardware pan/tilt (with an optional per-axis encoder scale and offset),
//     or rotations held fixed (Hartley Section 13, "using knowledge of the rotation"),
//   - a robust loss, and the uncertainty of the intrinsics (Gauss-Newton covariance scaled by the
//     residual variance) with the parameters the motion leaves unobservable (Section 12).
// Scene points are unit rays in the reference frame (the points at infinity of Section 3); the
// rays are eliminated first (Schur complement), so the cost grows linearly in the points.
// Optionally (RotatingBundleOptions::parallax) the camera centre sits off the rotation centre: an
// offset direction in camera axes and a parallax (offset / distance) per track, estimated when a
// score test on the rays-at-infinity solution shows parallax (docs/bundle.md, "Parallax").
//
// All angles in and out follow calib/core/rotation.h: ref_from_cam = R_y(pan) R_x(tilt) R_z(roll).
// The docs live in docs/bundle.md.
#pragma once

#include <Eigen/Core>
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "calib/core/camera_model.h"
#include "calib/core/distortion.h"
#include "calib/core/error.h"
#include "calib/core/rotation.h"
#include "calib/head/head_model.h"

namespace ptzcal::calib {

// One zoom setting: the frames taken at it share these intrinsics and this distortion.
struct BundleZoomGroup {
  Intrinsics intrinsics;  // initial value (e.g. from a closed form)
  // Initial distortion. Used as the start when its model equals RotatingBundleOptions::
  // distortion_model, otherwise that model's identity is the start. For the piecewise model a
  // positive r2 is kept; r2 <= 0 means "set r2 from the data" (the largest normalised radius of the
  // group's observations under the initial intrinsics). r2 is never changed during a solve.
  Distortion distortion;
};

struct BundleFrame {
  std::string id;                                              // free text, echoed in the result
  int zoom_group = 0;                                          // index into problem.groups
  // Initial orientation. Orthonormal to 1e-3 (else kInvalidArgument); the nearest rotation is used.
  Eigen::Matrix3d ref_from_cam = Eigen::Matrix3d::Identity();
  // Angles the hardware reported for this frame, in degrees (rotation.h convention, before any
  // encoder correction). Either may be missing; a frame without them gets no prior.
  std::optional<double> pan_deg;
  std::optional<double> tilt_deg;
};

struct BundleObservation {
  int frame = 0;          // index into problem.frames
  int point = 0;          // scene point id, 0 .. num_points-1 (num_points = max id + 1)
  Eigen::Vector2d pixel;  // measured, distorted pixel (origin at the top-left pixel corner)
};

struct RotatingBundleProblem {
  ImageSize image_size;
  std::vector<BundleZoomGroup> groups;
  std::vector<BundleFrame> frames;
  std::vector<BundleObservation> observations;
  // Optional initial ray per point (any non-zero length; normalised internally), in the reference
  // frame; at least max point id + 1 of them (rays nobody observes are returned unchanged). Empty:
  // each ray is back-projected from its first observation through the initial intrinsics,
  // distortion and orientation.
  std::vector<Eigen::Vector3d> initial_rays;
  // Optional initial parallax per point (see BundleParallaxOptions), >= 0; empty: 0. Used only
  // when parallax is estimated from the start (BundleParallax::kOn).
  std::vector<double> initial_parallax;
  // The frame whose orientation is held fixed (the gauge). Its initial ref_from_cam is kept.
  int reference_frame = 0;
};

// Selects intrinsic parameters by name, in Intrinsics order [fx, fy, skew, cx, cy].
struct IntrinsicsMask {
  bool fx = false;
  bool fy = false;
  bool skew = false;
  bool cx = false;
  bool cy = false;
};

enum class BundleRotationModel {
  kPanTilt,  // ref_from_cam = R_y(pan) R_x(tilt), two angles per frame, no roll (physical head)
  kGeneral,  // any rotation (unit quaternion on a manifold): pan, tilt and roll
};

enum class BundleLoss { kNone, kHuber, kCauchy };

// The head's own geometry in the bundle (calib/head/head_model.h, docs/head.md). Every frame must
// carry both reported angles. Each frame's orientation is then
//     ref_from_cam = base_from_cam(head, pan_j, tilt_j)
// where (pan_j, tilt_j) are the frame's true encoder readings, free parameters under the prior
// (pan_j - reported_pan) / pan_sigma_deg and the same for tilt (the reading noise: a quantised
// encoder of step s has s / sqrt(12)). The head terms are shared by all frames and zoom groups.
// The gauge is the head's base frame (no reference frame is held): the scene rays are expressed in
// it. rotation_model, prior_sigma_deg, fix_rotations and the encoder correction are not used and
// must be left at their defaults.
struct BundleHeadOptions {
  HeadGeometry initial;  // start (and the value of every held term)
  // Which terms are estimated, in kHeadTermNames order; held terms keep `initial`.
  std::array<bool, kNumHeadTerms> estimate{true, true, true, true, true, true};
  double pan_sigma_deg = 0.01 / 3.4641016151377544;   // a 0.01 deg step, uniform
  double tilt_sigma_deg = 0.01 / 3.4641016151377544;
  // The reprojection residuals' noise in pixels (e.g. from a first solve): it scales the prior's
  // residuals so that the covariance, scaled by the residual variance, gives the prior its
  // information 1 / sigma^2. HeadEstimate (calib/bundle/head_estimation.h) sets it from the data.
  double prior_noise_px = 1.0;
};

// What zooming with the head still measures between two zoom groups: the map x_to = c_to +
// s (x_from - c_from) of a lens whose principal point may move with zoom, observed through its
// fixed point, the zoom centre z (which equals the principal point only when it does not move).
// With s the groups' own focal ratio, c_to - z = s (c_from - z) ties the two principal points:
// the tele end, where the rotations barely pin the principal point, inherits the wide end's.
// sigma_px is the per-axis sd of (1 - s) z, i.e. of the map's translation (Kim & Hong Section 2.2:
// with zero rotation only the focal ratio and this translation are observable).
struct PrincipalPointLink {
  int from_group = 0;
  int to_group = 1;
  Eigen::Vector2d zoom_centre_px = Eigen::Vector2d::Zero();
  Eigen::Vector2d sigma_px = Eigen::Vector2d::Ones();
};

// A camera centre off the rotation centre. The head turns the camera about the origin of the
// reference frame; the centre of frame k is C_k = ref_from_cam_k * offset (offset fixed in camera
// axes, e.g. a lens in front of the tilt axis). A scene point at distance D along the unit ray d
// is seen in camera k along
//     ref_from_cam_k^T d - q u,     q = |offset| / D >= 0,  u = offset / |offset|,
// which is the ray at infinity for q = 0. Only the ratio offset / distance is observable from
// images (the offset and every distance scale together), so the parameters are that ratio per
// track and the offset's direction: no depth scale to fix, no prior needed. q >= 0 is a lower
// bound (a point behind the rotation centre is meaningless). Without parallax in the data the
// direction is undetermined and the q fit the noise, and a uniform q confounds with the principal
// point (lateral) and the focal length (forward): hence kAuto, which estimates them only when the
// data show parallax.
enum class BundleParallax {
  kOff,   // rays at infinity (Hartley's model)
  kOn,    // direction and per-track parallax estimated from the start
  kAuto,  // solved at infinity; a score test on that solution decides; if it shows parallax,
          // solved again from there with the parallax terms
};

struct BundleParallaxOptions {
  BundleParallax mode = BundleParallax::kOff;
  // kOn: the direction's start, camera axes (non-zero, normalised internally).
  Eigen::Vector3d initial_direction = Eigen::Vector3d::UnitZ();
  // kAuto's test (docs/bundle.md): per track the score of a translation of the camera centre at
  // the rays-at-infinity solution, each track's statistic capped at track_score_cap (a chi-square
  // with 3 degrees of freedom under no parallax) so that no mismatch dominates; parallax is shown
  // when the largest eigenvalue of the whitened score scatter (1 under no parallax) is at least
  // min_strength and at least min_anisotropy times the middle one (a mismatch points anywhere,
  // parallax along one direction). At least min_tracks tracks are needed.
  double track_score_cap = 25.0;
  double min_strength = 3.0;
  double min_anisotropy = 2.0;
  int min_tracks = 20;
};

struct RotatingBundleOptions {
  // Intrinsics held at their initial value, in every group.
  IntrinsicsMask fixed;
  // Intrinsics shared by all zoom groups (group 0's initial value is the start). E.g. the
  // principal point of a lens that does not wander with zoom.
  IntrinsicsMask shared;
  bool square_pixels = false;  // fy == fx in each group (fy's own value ignored)
  bool zero_skew = false;      // skew held at 0
  DistortionModel distortion_model = DistortionModel::kNone;
  bool fix_distortion = false;  // hold the distortion at its initial value

  BundleRotationModel rotation_model = BundleRotationModel::kGeneral;

  // Hardware angle priors: residual (angle - (scale * reported + offset)) / sigma for every frame
  // that carries pan_deg / tilt_deg (the reference frame too, which anchors the offset).
  // nullopt: no priors. Must be > 0 unless fix_rotations is true.
  std::optional<double> prior_sigma_deg;
  // Hold every frame's orientation at its initial ref_from_cam (Hartley Section 13's known
  // rotation). Priors are then meaningless and ignored.
  bool fix_rotations = false;
  // Per-axis encoder correction estimated together with everything else (only with priors):
  // true angle = scale * reported + offset. Held at scale 1, offset 0 when false.
  bool estimate_pan_scale = false;
  bool estimate_pan_offset = false;
  bool estimate_tilt_scale = false;
  bool estimate_tilt_offset = false;
  // A prior is "outvoted" when the solved angle differs from the (corrected) hardware angle by
  // more than max(outvote_sigmas * prior_sigma_deg, outvote_min_deg).
  double outvote_sigmas = 5.0;
  double outvote_min_deg = 1.0;
  // Priors are quadratic. When a solve ends with a prior outvoted, it is solved again from there
  // with the priors under a Cauchy loss of scale outvote_sigmas (in sigmas), so that the images win
  // instead of a compromise (false: keep the compromise).
  bool robust_priors = true;

  BundleLoss loss = BundleLoss::kNone;
  double loss_scale_px = 1.0;  // Huber / Cauchy scale, pixels (> 0)
  // A weak prior on the principal point (each group's, or the shared one once): residuals
  // (cx - prior.x) / sigma * noise and (cy - prior.y) / sigma * noise. Real lenses put the
  // principal point within a few per cent of the image centre, and a rotating camera pins it only
  // weakly (Hartley Section 12), so without it a noisy set can drag it hundreds of pixels.
  // `principal_point_prior_noise_px` is the pixel noise the reprojection residuals carry (e.g. from
  // a first solve): the covariance is scaled by the residual variance, and this keeps the prior's
  // information at 1 / sigma^2 after that scaling. nullopt sigma: no prior. Ignored for fixed cx/cy.
  std::optional<double> principal_point_sigma_px;
  std::optional<Eigen::Vector2d> principal_point_prior_px;  // nullopt: the image centre
  double principal_point_prior_noise_px = 1.0;
  // Pure-zoom links between zoom groups (PrincipalPointLink): each adds the residuals
  // ((c_to - z) - (fx_to / fx_from) (c_from - z)) / sigma * principal_point_prior_noise_px per
  // axis. Needs per-group (not shared, not fixed) principal points.
  std::vector<PrincipalPointLink> principal_point_links;

  // The head's geometry instead of free rotations (see BundleHeadOptions); nullopt: not used.
  std::optional<BundleHeadOptions> head;

  // A camera centre off the rotation centre (default off: rays at infinity).
  BundleParallaxOptions parallax;

  int max_iterations = 100;
  double function_tolerance = 1e-14;
  double gradient_tolerance = 1e-14;
  double parameter_tolerance = 1e-12;
  int num_threads = 1;
  bool compute_uncertainty = true;
  // The intrinsics' uncertainty from the sandwich (Huber-White) covariance S^-1 M S^-1 instead of
  // the Gauss-Newton s^2 S^-1: S the information with the rays marginalised, M the sum over tracks
  // of the outer products of each track's marginalised score J^T r (tracks are the independent
  // units; the errors within one need not be independent or alike), plus the priors' own
  // information times s^2. It does not assume every observation has the same noise.
  bool robust_covariance = false;
  // Relative eigenvalue (of the Jacobi-scaled marginal information) below which a direction counts
  // as unobservable. A parameter is also reported unobservable when its deviation is absurd: above
  // 50% of the focal length (fx, fy, skew), above the image size (cx, cy), above 1 (a distortion
  // coefficient) or above 0.5 rad (a rotation).
  double rank_tolerance = 1e-10;
};

struct BundleFrameResult {
  std::string id;
  Eigen::Matrix3d ref_from_cam = Eigen::Matrix3d::Identity();
  PanTiltRoll angles;  // PanTiltRollFromOrientation(ref_from_cam)
  // Solved minus (corrected) hardware angle, degrees; nullopt when the frame had no prior.
  std::optional<double> pan_prior_residual_deg;
  std::optional<double> tilt_prior_residual_deg;
};

// Standard deviation per *free* intrinsic parameter (nullopt: fixed, tied to another one, or
// unobservable -- see RotatingBundleResult::unobservable).
struct IntrinsicsStddev {
  std::optional<double> fx, fy, skew, cx, cy;
};

struct EncoderCorrection {
  double pan_scale = 1.0;
  double pan_offset_deg = 0.0;
  double tilt_scale = 1.0;
  double tilt_offset_deg = 0.0;
};

// kAuto's score test on the rays-at-infinity solution (BundleParallaxOptions).
struct BundleParallaxTest {
  bool run = false;
  int tracks = 0;           // tracks that entered it
  double strength = 0.0;    // largest eigenvalue of the whitened score scatter (1: no parallax)
  double anisotropy = 0.0;  // largest / middle eigenvalue
  bool detected = false;
};

struct BundleParallaxResult {
  bool estimated = false;  // the final solve had the parallax terms
  BundleParallaxTest test;
  // When estimated: the offset's unit direction in camera axes and its standard deviation
  // (degrees; nullopt when undetermined, listed in `unobservable` as "parallax_direction").
  Eigen::Vector3d direction = Eigen::Vector3d::UnitZ();
  std::optional<double> direction_sd_deg;
  // Per point, |offset| / distance (0 when not estimated): the offset in metres is q times the
  // point's distance from the rotation centre, if some distance is known.
  std::vector<double> parallax;
  double max_parallax = 0.0;     // over the used tracks
  double median_parallax = 0.0;
};

struct RotatingBundleResult {
  // With options.head: the solved head, and per term its stddev or why it has none (held, or
  // left undetermined by the poses: the reason names what it cannot be told from).
  std::optional<HeadGeometry> head;
  HeadUncertainty head_uncertainty;
  std::vector<Intrinsics> intrinsics;          // per zoom group
  std::vector<Distortion> distortion;          // per zoom group
  // Per zoom group; empty when !compute_uncertainty or the Jacobian could not be evaluated.
  std::vector<IntrinsicsStddev> stddev;
  std::vector<BundleFrameResult> frames;       // per frame, same order as the problem
  std::vector<Eigen::Vector3d> rays;           // per point, unit, reference frame
  BundleParallaxResult parallax;
  EncoderCorrection encoder;
  // Parameters the motion (and priors) leave undetermined, each name once, from:
  // "focal", "fx", "fy", "skew", "principal_point", "distortion", "rotation",
  // "parallax_direction". ("focal" replaces
  // fx/fy when square pixels tie them.)
  std::vector<std::string> unobservable;
  double rms_px = 0.0;           // RMS of the reprojection residuals (per coordinate), final
  double initial_cost = 0.0;     // Ceres cost 0.5 * sum r^2 (including priors, with the loss)
  double final_cost = 0.0;
  std::string termination;       // Ceres' termination type and message
  int iterations = 0;
  bool converged = false;        // Ceres reported CONVERGENCE
  bool priors_outvoted = false;  // some hardware angle disagrees grossly with the images
  bool robust_prior_resolve = false;  // the second, robust-prior solve was run
  int num_residuals = 0;
  int num_free_params = 0;       // tangent-space parameters actually estimated
  double residual_variance = 0.0;  // 2 * final_cost / (num_residuals - num_free_params)
  // Per observation (problem order): the distance in px between the measured pixel and the
  // projection of its solved ray.
  std::vector<double> observation_error_px;
};

// Validates the problem (sizes, indices, finiteness, at least two frames, non-identical points,
// options) and solves it. Errors: kInvalidArgument, kTooFewPoints, kDegenerateInput,
// kDegenerateMotion, kNonFinite, kSolverFailure.
Result<RotatingBundleResult> SolveRotatingBundle(const RotatingBundleProblem& problem,
                                                 const RotatingBundleOptions& options = {});

}  // namespace ptzcal::calib
