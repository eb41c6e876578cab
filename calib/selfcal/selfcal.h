// The `ptzcal selfcal` pipeline: from one parsed matches problem (calib/io/matches_file.h) to one
// result (calib/io/results_file.h). Per frame, a DLT homography from the reference frame
// (Hartley Section 5.1-5.2: every match of a frame, carried back to the reference through the
// frames already placed, so a frame paired several times gets one estimate), then the chosen
// closed form:
//   pan-tilt-closed-form   Kim-Hong Section 2.3 eqs 11-15 (square pixels, principal point at the
//                          image centre, varying focal length; centred coordinates)
//   varying-focal-linear   Kim-Hong Section 2.1 eqs 5-10, the "previous" method (conditioned)
//   rotating-linear        Hartley Section 6 eq 4, constant K from >= 2 homographies
//   two-view-zero-skew     Hartley Section 11 eq 8, exactly two frames
//   two-view-square-pixels Hartley Section 11, the quadratic, exactly two frames
// and, when the refinement libraries are built, the nonlinear methods:
//   pan-tilt-refined       Kim-Hong Section 3 (LM on the matches, shared f0)
//   rotating-bundle        Hartley Section 8 generalised (calib/bundle/rotating_bundle.h)
// The solvers themselves live in calib/geometry, calib/pantilt and calib/bundle; this module only
// arranges their inputs, combines their per-pair answers and reports them in the project's
// conventions (calib/core/rotation.h angles, pixel intrinsics). docs/cli.md describes `auto`.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "calib/bundle/rotating_bundle.h"
#include "calib/core/distortion.h"
#include "calib/core/error.h"
#include "calib/io/matches_file.h"
#include "calib/io/results_file.h"

namespace ptzcal::calib::selfcal {

enum class Method {
  kAuto,
  kPanTiltClosedForm,
  kVaryingFocalLinear,
  kRotatingLinear,
  kTwoViewZeroSkew,
  kTwoViewSquarePixels,
  kPanTiltRefined,
  kRotatingBundle,
};

// The names used on the command line and in "method" of the result.
std::string_view ToString(Method m);
std::optional<Method> ParseMethod(std::string_view name);
// Every method this build can run (the nonlinear ones only when their libraries were built).
std::vector<Method> AvailableMethods();
bool IsAvailable(Method m);

enum class Loss { kNone, kHuber, kCauchy };

// Parameters held fixed in the nonlinear methods (`--fix`). The closed forms assume their own
// constraints whatever is asked here (docs/cli.md lists which apply to which method).
struct FixedParams {
  bool focal = false;            // fx and fy at the closed-form start
  bool skew = true;              // 0 (the default: the PTZ model has none)
  bool principal_point = false;  // at the closed-form start (the image centre for Kim-Hong)
  bool distortion = false;       // at the identity of the chosen model
  bool rotation = false;         // at the hardware angles (needs pan_deg/tilt_deg on every frame)
};

// The principal point's prior sigma when none is given: this fraction of the image diagonal.
inline constexpr double kDefaultPrincipalPointSigmaFraction = 0.03;
double DefaultPrincipalPointSigmaPx(const ImageSize& size);

// The bundle's start taken from an earlier solve of the same frames (Options::bundle_start): the
// closed forms still choose the zoom groups and what is unobservable, but the bundle starts at
// these values instead of theirs.
struct BundleStart {
  std::vector<std::string> frame_ids;         // the frames, in the problem's order
  std::vector<Eigen::Matrix3d> ref_from_cam;  // per frame, as RotatingBundleResult::frames
  std::vector<Intrinsics> intrinsics;         // per zoom group
  std::vector<Distortion> distortion;         // per zoom group
};

struct Options {
  Method method = Method::kAuto;
  // Nonlinear methods only: the distortion model estimated (rotating-bundle) and the angle priors.
  DistortionModel distortion = DistortionModel::kNone;
  std::optional<double> prior_sigma_deg;
  FixedParams fixed;
  Loss loss = Loss::kNone;
  double loss_scale_px = 1.0;

  // The bundle's weak prior on the principal point, centred on the image centre: sigma in px
  // (nullopt: kDefaultPrincipalPointSigmaFraction of the diagonal). free_principal_point drops it.
  std::optional<double> principal_point_sigma_px;
  // The prior's centre when something measured the principal point (e.g. the zoom centre of a PTZ
  // lens zoomed with the head still); nullopt: the image centre.
  std::optional<Eigen::Vector2d> principal_point_prior_px;
  bool free_principal_point = false;
  // The bundle's fy == fx; nullopt: as the closed-form start assumed (the Kim-Hong forms do).
  std::optional<bool> square_pixels;
  // When every frame carries pan_deg and tilt_deg: the bundle models the physical head
  // (R_y(pan) R_x(tilt), no roll) with the reference at its reported orientation, so the
  // solved angles are the head's own. Otherwise a general rotation relative to the reference.
  bool head_rotation_model = false;
  // With angle priors: per-axis encoder scale factors estimated with everything else.
  bool estimate_encoder_scale = false;
  // After the first bundle solve, a track with an observation further from the solution than
  // outlier_sigmas robust standard deviations of the residuals (and at least outlier_floor_px)
  // is removed and the bundle solved again from there.
  bool reject_outlier_tracks = true;
  double outlier_sigmas = 4.0;
  double outlier_floor_px = 1.0;
  // The bundle's camera centre off the rotation centre (RotatingBundleOptions::parallax): kAuto
  // tests the first solve for parallax and, when shown, models it from then on.
  BundleParallax parallax = BundleParallax::kOff;
  // auto only: report the best closed form and stop (the start the bundle would refine).
  bool stop_at_closed_form = false;
  // Ceres' stopping rules and threads for the bundle.
  // The bundle's sandwich covariance (RotatingBundleOptions::robust_covariance).
  bool robust_covariance = false;
  int max_iterations = 100;
  double function_tolerance = 1e-14;
  double parameter_tolerance = 1e-12;
  int num_threads = 1;
  // A solve whose solution only places the frames for a later pass (the image pipeline measures
  // its matches again under it): one bundle solve, without the parallax test, the track
  // rejection, the prior re-weighed by the measured noise, or the covariance (no stddev); of
  // many tracks it solves a subset (every frame pair few tracks link keeps all of its own), and
  // Solution::observations holds every track (their point ids do not index bundle->rays).
  bool preliminary = false;
  // rotating-bundle and auto: start the bundle here. Used only when its frames are the
  // problem's (after any left out), in order, with as many zoom groups and the same distortion
  // model; otherwise the bundle starts from the closed form, as without it.
  std::optional<BundleStart> bundle_start;
};

// Parses the `--fix` list: comma-separated names from focal, skew, principal-point, distortion,
// rotation (and "none" to free everything including skew). kInvalidArgument naming the bad name.
Result<FixedParams> ParseFixList(std::string_view list);
// "none", "huber:S" or "cauchy:S" with S > 0 in px (S defaults to 1).
Result<std::pair<Loss, double>> ParseLoss(std::string_view text);

// What a solve produced beside its result: the bundle behind it (methods that end in it; its
// frames are the result's, in order) and the tracks it used.
struct Solution {
  io::ProblemResult result;
  std::optional<RotatingBundleResult> bundle;
  // The tracks the final bundle solved (frame: index into result.frames; point: into bundle->rays).
  std::vector<BundleObservation> observations;
  int num_tracks = 0;
  int num_observations = 0;
  int removed_tracks = 0;  // inconsistent after the first solve (reject_outlier_tracks)
};

// The start a later solve of the same frames can take from this one (nullopt: no bundle).
std::optional<BundleStart> BundleStartOf(const Solution& solution);

// Solves one problem: the closed forms on Hartley's chaining of the pairs (calib/geometry/
// chaining.h), then the bundle on the tracks the pairs make. Never fails as a whole: a problem
// the method cannot solve comes back with ok = false and the reason in `error`. Frames that
// cannot be linked to the reference are left out (result.left_out, with a warning naming each).
Solution Solve(const io::MatchProblem& problem, const Options& options);
// Solve(problem, options).result (the other problems of a file are solved regardless).
io::ProblemResult SolveProblem(const io::MatchProblem& problem, const Options& options);

// One frame of a result as the calibration an export writes (calib/io/export.h). Refused
// (kInvalidArgument with the reason) when the result is an error or did not converge, or leaves
// focal, fx, fy, skew or the principal point unobservable: no camera matrix could be honest.
// Unobservable distortion is exported as the model's identity, with a warning in the file and in
// *warnings; a prior-dominated principal point exports with a warning too.
Result<io::CameraCalibrationExport> ExportFrame(const io::ProblemResult& result, std::string_view frame_id,
                                                const std::string& camera_name, const ImageSize& image_size,
                                                std::vector<std::string>* warnings);
io::ResultsFile SolveAll(const io::MatchesFile& file, const Options& options);

// The RMS, in px, over every point of every pair and both directions, of the distance between a
// point and its match transferred by the homography the result implies,
// H_k_from_0 = K_k R_k^T K_0^-1 (distortion, if any, removed from the points first).
// kInvalidArgument when the frames of `result` do not match the problem's.
Result<double> ResultTransferRms(const io::MatchProblem& problem, const io::ProblemResult& result);

}  // namespace ptzcal::calib::selfcal
