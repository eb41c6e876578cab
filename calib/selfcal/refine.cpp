// The nonlinear methods of `ptzcal selfcal`: the closed-form result `start` is
// handed to the rotating-camera bundle (calib/bundle/rotating_bundle.h) as its initial value. The
// pair rows of the matches file become bundle observations; rows that share a pixel in a frame
// are one scene point (the file's "pairs may share points").
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <numeric>

#include "calib/core/rotation.h"
#include "calib/selfcal/selfcal_internal.h"

#include "calib/bundle/rotating_bundle.h"
#ifdef PTZCAL_SELFCAL_HAVE_PANTILT_REFINE
#include "calib/pantilt/pan_tilt_refine.h"
#endif

namespace ptzcal::calib::selfcal::internal {
namespace {

io::ProblemResult RefineFailure(const io::MatchProblem& p, Method m, const std::string& why) {
  io::ProblemResult r;
  r.id = p.id;
  r.ok = false;
  r.method = std::string(ToString(m));
  r.error = why;
  return r;
}

// The one track builder: union-find over (frame, pixel) observations, every pair row joining its
// two ends. A track that holds two different pixels of one frame is inconsistent (two features
// matched to one, or a chain through a wrong match) and is dropped whole.
class Tracks {
 public:
  int Node(int frame, const Eigen::Vector2d& px) {
    const auto key = std::make_tuple(frame, px.x(), px.y());
    auto [it, inserted] = ids_.try_emplace(key, static_cast<int>(parent_.size()));
    if (inserted) {
      parent_.push_back(it->second);
      obs_.push_back({frame, 0, px});
    }
    return it->second;
  }
  int Find(int a) {
    while (parent_[a] != a) a = parent_[a] = parent_[parent_[a]];
    return a;
  }
  void Join(int a, int b) { parent_[Find(a)] = Find(b); }
  // Observations of the consistent tracks, with dense point ids.
  std::vector<BundleObservation> Observations(int* inconsistent) {
    std::map<int, std::vector<int>> members;  // root -> observations
    for (size_t i = 0; i < obs_.size(); ++i) members[Find(static_cast<int>(i))].push_back(static_cast<int>(i));
    std::vector<BundleObservation> out;
    int point = 0;
    *inconsistent = 0;
    for (const auto& [root, list] : members) {
      if (list.size() < 2) continue;
      std::vector<int> frames;
      for (int i : list) frames.push_back(obs_[i].frame);
      std::sort(frames.begin(), frames.end());
      if (std::adjacent_find(frames.begin(), frames.end()) != frames.end()) {
        ++*inconsistent;
        continue;
      }
      for (int i : list) {
        BundleObservation o = obs_[i];
        o.point = point;
        out.push_back(o);
      }
      ++point;
    }
    return out;
  }

 private:
  std::map<std::tuple<int, double, double>, int> ids_;
  std::vector<int> parent_;
  std::vector<BundleObservation> obs_;
};

io::IntrinsicsStddev ToIo(const IntrinsicsStddev& s) { return {s.fx, s.fy, s.skew, s.cx, s.cy}; }

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// Zoom groups: with zoom readings, frames of equal zoom (a frame without one: the reference's)
// share one group, started at the median focal length the closed form gave its frames. Without,
// frames the closed form gave the same intrinsics share one (constant-K methods give one group;
// Kim-Hong methods one per distinct focal length).
std::vector<int> ZoomGroups(const io::MatchProblem& p, const io::ProblemResult& start, DistortionModel model,
                            std::vector<BundleZoomGroup>* groups) {
  std::vector<int> group_of(p.frames.size(), -1);
  const bool have_zoom = std::any_of(p.frames.begin(), p.frames.end(), [](const io::MatchFrame& f) { return f.zoom.has_value(); });
  if (have_zoom) {
    std::vector<std::optional<double>> keys;
    for (size_t k = 0; k < p.frames.size(); ++k) {
      const std::optional<double> key = p.frames[k].zoom ? p.frames[k].zoom : p.frames[0].zoom;
      auto at = std::find(keys.begin(), keys.end(), key);
      group_of[k] = static_cast<int>(at - keys.begin());
      if (at == keys.end()) keys.push_back(key);
    }
    for (size_t g = 0; g < keys.size(); ++g) {
      std::vector<double> focals;
      const Intrinsics* first = nullptr;
      for (size_t k = 0; k < p.frames.size(); ++k) {
        if (group_of[k] != static_cast<int>(g)) continue;
        if (!first) first = &start.frames[k].intrinsics;
        focals.push_back(start.frames[k].intrinsics.fx);
      }
      BundleZoomGroup bg;
      bg.intrinsics = *first;
      const double f = Median(focals);
      bg.intrinsics.fy *= f / bg.intrinsics.fx;
      bg.intrinsics.fx = f;
      bg.distortion = Distortion::Identity(model, 0.0);
      groups->push_back(bg);
    }
    return group_of;
  }
  for (size_t k = 0; k < p.frames.size(); ++k) {
    const Intrinsics& ik = start.frames[k].intrinsics;
    for (size_t g = 0; g < groups->size() && group_of[k] < 0; ++g) {
      const Intrinsics& ig = (*groups)[g].intrinsics;
      if (std::abs(ik.fx - ig.fx) <= 1e-9 * std::abs(ig.fx) && std::abs(ik.fy - ig.fy) <= 1e-9 * std::abs(ig.fy))
        group_of[k] = static_cast<int>(g);
    }
    if (group_of[k] < 0) {
      group_of[k] = static_cast<int>(groups->size());
      BundleZoomGroup g;
      g.intrinsics = ik;
      g.distortion = Distortion::Identity(model, 0.0);
      groups->push_back(g);
    }
  }
  return group_of;
}

// The tracks to remove after a first solve: those with an observation further from the
// solution than options.outlier_sigmas robust standard deviations (from the median residual
// length, which for Gaussian pixel noise of sigma per axis is 1.1774 sigma).
std::vector<bool> InconsistentTracks(const RotatingBundleProblem& bp, const RotatingBundleResult& br,
                                     const Options& options, double* sigma_px) {
  const double sigma = Median(br.observation_error_px) / 1.1774;
  *sigma_px = sigma;
  const double threshold = std::max(options.outlier_floor_px, options.outlier_sigmas * sigma);
  std::vector<bool> bad(br.rays.size(), false);
  for (size_t i = 0; i < bp.observations.size() && i < br.observation_error_px.size(); ++i)
    if (br.observation_error_px[i] > threshold) bad[bp.observations[i].point] = true;
  return bad;
}

// A preliminary solve's tracks: every stride-th of many, and then more until every pair of frames
// that tracks link keeps at least kPairTracks of them (all it has, if fewer: a zoom step, a small
// overlap), so that every frame is placed as the full set would place it for the alignment's
// purposes. Point ids dense again.
std::vector<BundleObservation> ThinnedTracks(const std::vector<BundleObservation>& obs) {
  constexpr int kTracks = 800;      // kept, about, from a large set
  constexpr int kPairTracks = 60;   // kept at least, per linked pair of frames
  int num_points = 0;
  for (const BundleObservation& o : obs) num_points = std::max(num_points, o.point + 1);
  const int stride = num_points / kTracks;
  if (stride < 2) return obs;
  std::vector<std::vector<int>> frames_of(num_points);
  for (const BundleObservation& o : obs) frames_of[o.point].push_back(o.frame);
  // Calls fn(pair) for every pair of frames track t links.
  const auto each_pair = [&](int t, auto&& fn) {
    const std::vector<int>& f = frames_of[t];
    for (size_t i = 0; i < f.size(); ++i)
      for (size_t j = i + 1; j < f.size(); ++j) fn(std::minmax(f[i], f[j]));
  };
  std::map<std::pair<int, int>, int> kept_on;
  std::vector<char> keep(num_points, 0);
  const auto add = [&](int t) {
    keep[t] = 1;
    each_pair(t, [&](const std::pair<int, int>& pair) { ++kept_on[pair]; });
  };
  for (int t = 0; t < num_points; t += stride) add(t);
  for (int t = 0; t < num_points; ++t) {
    if (keep[t]) continue;
    bool short_pair = false;
    each_pair(t, [&](const std::pair<int, int>& pair) { short_pair = short_pair || kept_on[pair] < kPairTracks; });
    if (short_pair) add(t);
  }
  std::vector<int> new_id(num_points, -1);
  for (int t = 0, n = 0; t < num_points; ++t)
    if (keep[t]) new_id[t] = n++;
  std::vector<BundleObservation> out;
  for (const BundleObservation& o : obs) {
    if (new_id[o.point] < 0) continue;
    out.push_back(o);
    out.back().point = new_id[o.point];
  }
  return out;
}

// The start fits when it is of the same frames, zoom groups and distortion model.
bool StartFits(const BundleStart& b, const io::MatchProblem& p, const RotatingBundleProblem& bp,
               DistortionModel model) {
  if (b.frame_ids.size() != p.frames.size() || b.ref_from_cam.size() != p.frames.size() ||
      b.intrinsics.size() != bp.groups.size() || b.distortion.size() != bp.groups.size())
    return false;
  for (size_t k = 0; k < p.frames.size(); ++k)
    if (b.frame_ids[k] != p.frames[k].id || !b.ref_from_cam[k].allFinite()) return false;
  for (size_t g = 0; g < bp.groups.size(); ++g)
    if (b.distortion[g].model != model || !b.intrinsics[g].IsFinite()) return false;
  return true;
}

io::ProblemResult RunBundle(const io::MatchProblem& p, const io::ProblemResult& start,
                            const Options& options, Solution* solution) {
  const Method m = Method::kRotatingBundle;
  RotatingBundleProblem bp;
  bp.image_size = p.image_size;
  Tracks tracks;
  for (const io::MatchPair& q : p.pairs) {
    const int a = p.FrameIndex(q.from), b = p.FrameIndex(q.to);
    for (const Eigen::Vector4d& x : q.points) tracks.Join(tracks.Node(a, x.head<2>()), tracks.Node(b, x.tail<2>()));
  }
  int inconsistent = 0;
  bp.observations = tracks.Observations(&inconsistent);
  // A preliminary solve places the frames from a subset of many tracks, and hands on all of them.
  std::vector<BundleObservation> all_tracks;
  if (options.preliminary) {
    all_tracks = bp.observations;
    bp.observations = ThinnedTracks(all_tracks);
  }
  const std::vector<int> group_of = ZoomGroups(p, start, options.distortion, &bp.groups);

  const bool fix_rotations = options.fixed.rotation;
  const bool all_angles = std::all_of(p.frames.begin(), p.frames.end(), [](const io::MatchFrame& f) {
    return f.pan_deg.has_value() && f.tilt_deg.has_value();
  });
  const bool head_model = options.head_rotation_model && all_angles;
  // With the head's model the reference is placed at its reported orientation, so that the frames
  // are in the head's own frame, where the physical pan-tilt composition holds exactly.
  const Eigen::Matrix3d r0 = head_model ? OrientationFromPanTiltRollDeg({*p.frames[0].pan_deg, *p.frames[0].tilt_deg, 0.0})
                                        : Eigen::Matrix3d::Identity();
  for (size_t k = 0; k < p.frames.size(); ++k) {
    BundleFrame f;
    f.id = p.frames[k].id;
    f.zoom_group = group_of[k];
    f.ref_from_cam = r0 * OrientationFromPanTiltRollDeg(start.frames[k].angles);
    f.pan_deg = p.frames[k].pan_deg;
    f.tilt_deg = p.frames[k].tilt_deg;
    if (fix_rotations) {
      if (!f.pan_deg || !f.tilt_deg)
        return RefineFailure(p, m, "invalid argument: --fix rotation needs pan_deg and tilt_deg on every frame (frame \"" +
                                       f.id + "\" has none)");
      f.ref_from_cam = OrientationFromPanTiltRollDeg({*f.pan_deg, *f.tilt_deg, 0.0});
    }
    bp.frames.push_back(f);
  }
  bp.reference_frame = 0;
  if (options.bundle_start && StartFits(*options.bundle_start, p, bp, options.distortion)) {
    const BundleStart& b = *options.bundle_start;
    for (size_t g = 0; g < bp.groups.size(); ++g) {
      bp.groups[g].intrinsics = b.intrinsics[g];
      bp.groups[g].distortion = b.distortion[g];
    }
    if (!fix_rotations)
      for (size_t k = 0; k < bp.frames.size(); ++k) bp.frames[k].ref_from_cam = b.ref_from_cam[k];
  }

  RotatingBundleOptions bo;
  bo.fixed.fx = bo.fixed.fy = options.fixed.focal;
  bo.fixed.cx = bo.fixed.cy = options.fixed.principal_point;
  bo.zero_skew = options.fixed.skew;
  // Frames with their own focal length still share one lens centre and skew.
  bo.shared.skew = bo.shared.cx = bo.shared.cy = true;
  const bool kim_hong_start =
      start.method == ToString(Method::kPanTiltClosedForm) || start.method == ToString(Method::kVaryingFocalLinear);
  bo.square_pixels = options.square_pixels.value_or(kim_hong_start);
  bo.distortion_model = options.distortion;
  bo.fix_distortion = options.fixed.distortion;
  bo.rotation_model = head_model ? BundleRotationModel::kPanTilt : BundleRotationModel::kGeneral;
  bo.prior_sigma_deg = options.prior_sigma_deg;
  bo.estimate_pan_scale = bo.estimate_tilt_scale = options.prior_sigma_deg && options.estimate_encoder_scale;
  bo.fix_rotations = fix_rotations;
  bo.loss = options.loss == Loss::kHuber    ? BundleLoss::kHuber
            : options.loss == Loss::kCauchy ? BundleLoss::kCauchy
                                            : BundleLoss::kNone;
  bo.loss_scale_px = options.loss_scale_px;
  const double pp_sigma = options.principal_point_sigma_px.value_or(DefaultPrincipalPointSigmaPx(p.image_size));
  if (!options.free_principal_point && !options.fixed.principal_point) {
    bo.principal_point_sigma_px = pp_sigma;
    bo.principal_point_prior_px = options.principal_point_prior_px;
  }
  bo.max_iterations = options.max_iterations;
  bo.function_tolerance = options.function_tolerance;
  bo.parameter_tolerance = options.parameter_tolerance;
  bo.num_threads = std::max(1, options.num_threads);
  bo.robust_covariance = options.robust_covariance;
  bo.parallax.mode = options.preliminary ? BundleParallax::kOff : options.parallax;
  bo.compute_uncertainty = !options.preliminary;

  // With a second solve to follow, the first only measures the noise and finds the tracks it
  // cannot explain; the second starts from its solution and is the one reported. So the first
  // stops at a 1e-6 relative change of the cost (far below what moves a residual measurably) and
  // computes no covariance.
  const bool two_solves = !options.preliminary && (options.reject_outlier_tracks || bo.principal_point_sigma_px);
  RotatingBundleOptions bo1 = bo;
  if (two_solves) {
    bo1.compute_uncertainty = false;
    bo1.function_tolerance = std::max(bo.function_tolerance, 1e-6);
    bo1.parameter_tolerance = std::max(bo.parameter_tolerance, 1e-6);
  }
  auto solved = SolveRotatingBundle(bp, bo1);
  if (!solved) return RefineFailure(p, m, solved.error().ToString());
  const BundleParallaxTest first_test = solved->parallax.test;
  int removed = 0;
  // The second solve, from the first's solution: without the tracks it cannot explain, and with
  // the principal point prior weighed against the noise the first solve measured (when neither
  // changes anything, it finishes the first to the caller's tolerances).
  if (two_solves) {
    double sigma_px = 0.0;
    std::vector<bool> bad = InconsistentTracks(bp, *solved, options, &sigma_px);
    if (!options.reject_outlier_tracks) bad.assign(bad.size(), false);
    removed = static_cast<int>(std::count(bad.begin(), bad.end(), true));
    const bool reweigh = bo.principal_point_sigma_px && std::abs(sigma_px - 1.0) > 0.05 && sigma_px > 0.0;
    RotatingBundleProblem again = bp;
    again.observations.clear();
    for (const BundleObservation& o : bp.observations)
      if (!bad[o.point]) again.observations.push_back(o);
    again.initial_rays = solved->rays;
    for (size_t g = 0; g < again.groups.size(); ++g) {
      again.groups[g].intrinsics = solved->intrinsics[g];
      again.groups[g].distortion = solved->distortion[g];
    }
    for (size_t k = 0; k < again.frames.size(); ++k) again.frames[k].ref_from_cam = solved->frames[k].ref_from_cam;
    RotatingBundleOptions bo2 = bo;
    if (sigma_px > 0.0 && (removed > 0 || reweigh)) bo2.principal_point_prior_noise_px = sigma_px;
    // The first solve's verdict on parallax stands: modelled from its solution, or not at all.
    if (solved->parallax.estimated) {
      bo2.parallax.mode = BundleParallax::kOn;
      bo2.parallax.initial_direction = solved->parallax.direction;
      again.initial_parallax = solved->parallax.parallax;
    } else {
      bo2.parallax.mode = BundleParallax::kOff;
    }
    auto second = SolveRotatingBundle(again, bo2);
    if (second) {
      // Iterations of both solves count against the limit the caller set.
      second->iterations += solved->iterations;
      solved = std::move(second);
      bp = std::move(again);
    } else {
      // The first solve, to the caller's tolerances and with its covariance, is the result.
      removed = 0;
      solved = SolveRotatingBundle(bp, bo);
      if (!solved) return RefineFailure(p, m, solved.error().ToString());
    }
  }
  const RotatingBundleResult& br = *solved;
  if (br.frames.size() != p.frames.size() || br.intrinsics.size() != bp.groups.size())
    return RefineFailure(p, m, "solver failure: the bundle returned a result of the wrong shape");

  io::ProblemResult r;
  r.id = p.id;
  r.ok = true;
  r.converged = br.converged;
  r.method = std::string(ToString(m));
  const double f_ref = br.intrinsics[group_of[0]].fx;
  for (size_t k = 0; k < p.frames.size(); ++k) {
    io::FrameResult f;
    f.id = p.frames[k].id;
    const int g = group_of[k];
    f.intrinsics = br.intrinsics[g];
    f.focal_ratio = f.intrinsics.fx / f_ref;
    f.angles = br.frames[k].angles;
    if (static_cast<size_t>(g) < br.stddev.size()) f.stddev = ToIo(br.stddev[g]);
    if (options.distortion != DistortionModel::kNone && bp.groups.size() > 1) f.distortion = br.distortion[g];
    r.frames.push_back(f);
  }
  if (options.distortion != DistortionModel::kNone && bp.groups.size() == 1) r.distortion = br.distortion[0];
  // What the closed form found unobservable the same matches cannot reveal to the bundle either.
  r.unobservable = br.unobservable;
  for (const std::string& u : start.unobservable)
    if (std::find(r.unobservable.begin(), r.unobservable.end(), u) == r.unobservable.end()) r.unobservable.push_back(u);
  // The data pins the principal point when its information is at least three times the prior's:
  // the posterior sd is then below half the prior's sigma.
  if (bo.principal_point_sigma_px && !br.stddev.empty()) {
    const IntrinsicsStddev& sd = br.stddev[group_of[0]];
    if (!sd.cx || !sd.cy || *sd.cx > 0.5 * pp_sigma || *sd.cy > 0.5 * pp_sigma) r.prior_dominated.push_back("principal_point");
  }
  r.termination = br.termination;
  if (options.parallax != BundleParallax::kOff) {
    io::ParallaxReport pa;
    pa.estimated = br.parallax.estimated;
    pa.test_strength = first_test.strength;
    pa.test_anisotropy = first_test.anisotropy;
    if (br.parallax.estimated) {
      pa.direction = std::array<double, 3>{br.parallax.direction.x(), br.parallax.direction.y(), br.parallax.direction.z()};
      pa.direction_sd_deg = br.parallax.direction_sd_deg;
      pa.max_offset_over_distance = br.parallax.max_parallax;
      pa.median_offset_over_distance = br.parallax.median_parallax;
    }
    r.parallax = pa;
  }
  if (br.parallax.estimated) {
    const Eigen::Vector3d& u = br.parallax.direction;
    char text[320];
    std::snprintf(text, sizeof text,
                  "parallax: the camera centre is off the rotation centre, modelled (offset direction (%.3f, %.3f, "
                  "%.3f) in camera axes%s; offset / distance up to %.2g, median %.2g over the tracks)",
                  u.x(), u.y(), u.z(),
                  br.parallax.direction_sd_deg
                      ? (", sd " + std::to_string(*br.parallax.direction_sd_deg).substr(0, 5) + " deg").c_str()
                      : ", direction undetermined",
                  br.parallax.max_parallax, br.parallax.median_parallax);
    r.warnings.push_back(text);
  }
  if (br.priors_outvoted)
    r.warnings.push_back("the hardware angles disagree grossly with the images: their priors were outvoted");
  if (!br.converged) r.warnings.push_back("the bundle did not converge: " + br.termination);
  if (inconsistent > 0)
    r.warnings.push_back(std::to_string(inconsistent) + " tracks left out: each holds two different points of one frame");
  if (removed > 0)
    r.warnings.push_back(std::to_string(removed) + " tracks left out: inconsistent with the first solve, solved again without them");
  if (solution) {
    solution->bundle = br;
    solution->observations = options.preliminary ? std::move(all_tracks) : bp.observations;
    solution->num_tracks = br.rays.empty() ? 0 : static_cast<int>(br.rays.size()) - removed;
    solution->num_observations = static_cast<int>(bp.observations.size());
    solution->removed_tracks = removed;
  }
  return r;
}

#ifdef PTZCAL_SELFCAL_HAVE_PANTILT_REFINE

// Kim-Hong Section 3 from the pan-tilt closed form: (f0, fk, pan_k, tilt_k), f0 shared, with the
// rotation of a physical head (rotation.h, R_y(pan) R_x(tilt)) rather than eq 11's composition, so
// that large moves of a real head are modelled exactly (math notes); the closed form's small roll
// is dropped from the start.
io::ProblemResult RunPanTiltRefine(const io::MatchProblem& p, const Links& links,
                                   const io::ProblemResult& start) {
  const Method m = Method::kPanTiltRefined;
  std::vector<PanTiltFrameMatches> frames(p.frames.size() - 1);
  std::vector<PanTiltFrameParams> initial;
  const double f0 = start.frames[0].intrinsics.fx;
  for (size_t k = 1; k < p.frames.size(); ++k) {
    frames[k - 1].points = links.carried[k];
    const PanTiltRoll& a = start.frames[k].angles;
    initial.push_back({f0 * start.frames[k].focal_ratio, DegToRad(a.pan_deg), DegToRad(a.tilt_deg)});
  }
  PanTiltRefineOptions opts;
  opts.image_size = p.image_size;
  opts.objective = PanTiltObjective::kTwoSided;
  opts.composition = PanTiltComposition::kPhysicalHead;
  auto refined = RefinePanTilt(frames, f0, initial, opts);
  if (!refined) return RefineFailure(p, m, refined.error().ToString());
  const PanTiltRefineResult& pr = *refined;
  if (pr.frames.size() != frames.size()) return RefineFailure(p, m, "solver failure: wrong number of frames");
  const bool focal_known =
      std::find(start.unobservable.begin(), start.unobservable.end(), "focal") == start.unobservable.end();
  io::ProblemResult r;
  r.id = p.id;
  r.ok = true;
  r.method = std::string(ToString(m));
  const Eigen::Vector2d c = p.image_size.Centre();
  const auto stddev = [](double s) -> io::IntrinsicsStddev {
    if (!std::isfinite(s) || s <= 0.0) return {};
    return {s, s, std::nullopt, std::nullopt, std::nullopt};  // fy is fx (square pixels)
  };
  io::FrameResult ref;
  ref.id = p.frames[0].id;
  ref.intrinsics = Intrinsics::SquarePixels(pr.f0_px, c.x(), c.y());
  if (focal_known) ref.stddev = stddev(pr.f0_stddev_px);
  r.frames.push_back(ref);
  for (size_t k = 1; k < p.frames.size(); ++k) {
    const PanTiltRefinedFrame& f = pr.frames[k - 1];
    io::FrameResult out;
    out.id = p.frames[k].id;
    out.intrinsics = Intrinsics::SquarePixels(f.params.fk_px, c.x(), c.y());
    out.focal_ratio = f.focal_ratio;
    out.angles = f.angles;
    if (focal_known) out.stddev = stddev(f.fk_stddev_px);
    r.frames.push_back(out);
  }
  r.unobservable = start.unobservable;
  r.termination = pr.termination;
  if (focal_known && pr.f0_poorly_determined) {
    std::string why = "standard deviation " + std::to_string(pr.f0_stddev_px) + " px";
    if (pr.f0_interval_high_px > 0.0) {
      // The flag comes from the profile-likelihood interval, which is what to report.
      why = "one-sigma profile interval [" + std::to_string(pr.f0_interval_low_px) + ", " +
            (std::isfinite(pr.f0_interval_high_px) ? std::to_string(pr.f0_interval_high_px) : std::string("infinity")) +
            "] px";
    }
    r.warnings.push_back("f0 is poorly determined: " + why + " for f0 = " + std::to_string(pr.f0_px) + " px");
  }
  r.converged = pr.converged;
  if (!pr.converged) r.warnings.push_back("the refinement did not converge: " + pr.termination);
  return r;
}

#endif  // PTZCAL_SELFCAL_HAVE_PANTILT_REFINE

}  // namespace

io::ProblemResult Refine(const io::MatchProblem& p, const Links& links, const io::ProblemResult& start,
                         Method method, const Options& options, Solution* solution) {
  if (!start.ok) return RefineFailure(p, method, "no closed-form start: " + start.error);
  if (start.frames.size() != p.frames.size())
    return RefineFailure(p, method, "invalid argument: start has the wrong number of frames");
  if (method == Method::kRotatingBundle) return RunBundle(p, start, options, solution);
#ifdef PTZCAL_SELFCAL_HAVE_PANTILT_REFINE
  if (method == Method::kPanTiltRefined) return RunPanTiltRefine(p, links, start);
#endif
  (void)links;
  return RefineFailure(p, method, "invalid argument: " + std::string(ToString(method)) +
                                      " is not built in this ptzcal");
}

}  // namespace ptzcal::calib::selfcal::internal
