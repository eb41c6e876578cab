// The nonlinear methods of `ptzcal selfcal`: the closed-form result `start` is
// handed to the rotating-camera bundle (calib/bundle/rotating_bundle.h) as its initial value. The
// pair rows of the matches file become bundle observations; rows that share a pixel in a frame
// are one scene point (the file's "pairs may share points").
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>

#include "calib/core/rotation.h"
#include "calib/selfcal/selfcal_internal.h"

#ifdef PTZCAL_SELFCAL_HAVE_BUNDLE
#include "calib/bundle/rotating_bundle.h"
#endif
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

#ifdef PTZCAL_SELFCAL_HAVE_BUNDLE

// Union-find over (frame, pixel) observations: every pair row joins its two ends.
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
  // Observations with dense point ids; a point seen twice in one frame (an inconsistent file)
  // keeps its first observation there.
  std::vector<BundleObservation> Observations() {
    std::map<int, int> point_of_root;
    std::map<std::pair<int, int>, bool> seen;
    std::vector<BundleObservation> out;
    for (size_t i = 0; i < obs_.size(); ++i) {
      const int root = Find(static_cast<int>(i));
      auto [it, inserted] = point_of_root.try_emplace(root, static_cast<int>(point_of_root.size()));
      if (!seen.try_emplace({it->second, obs_[i].frame}, true).second) continue;
      BundleObservation o = obs_[i];
      o.point = it->second;
      out.push_back(o);
    }
    return out;
  }

 private:
  std::map<std::tuple<int, double, double>, int> ids_;
  std::vector<int> parent_;
  std::vector<BundleObservation> obs_;
};

io::IntrinsicsStddev ToIo(const IntrinsicsStddev& s) { return {s.fx, s.fy, s.skew, s.cx, s.cy}; }

io::ProblemResult RunBundle(const io::MatchProblem& p, const io::ProblemResult& start,
                            const Options& options) {
  const Method m = Method::kRotatingBundle;
  RotatingBundleProblem bp;
  bp.image_size = p.image_size;
  Tracks tracks;
  for (const io::MatchPair& q : p.pairs) {
    const int a = p.FrameIndex(q.from), b = p.FrameIndex(q.to);
    for (const Eigen::Vector4d& x : q.points) tracks.Join(tracks.Node(a, x.head<2>()), tracks.Node(b, x.tail<2>()));
  }
  bp.observations = tracks.Observations();

  // Zoom groups: frames the closed form gave the same intrinsics share one (constant-K methods give
  // one group; Kim-Hong methods one per distinct focal length).
  std::vector<int> group_of(p.frames.size(), -1);
  for (size_t k = 0; k < p.frames.size(); ++k) {
    const Intrinsics& ik = start.frames[k].intrinsics;
    for (size_t g = 0; g < bp.groups.size() && group_of[k] < 0; ++g) {
      const Intrinsics& ig = bp.groups[g].intrinsics;
      if (std::abs(ik.fx - ig.fx) <= 1e-9 * std::abs(ig.fx) && std::abs(ik.fy - ig.fy) <= 1e-9 * std::abs(ig.fy))
        group_of[k] = static_cast<int>(g);
    }
    if (group_of[k] < 0) {
      group_of[k] = static_cast<int>(bp.groups.size());
      BundleZoomGroup g;
      g.intrinsics = ik;
      g.distortion = Distortion::Identity(options.distortion, 0.0);
      bp.groups.push_back(g);
    }
  }
  const bool fix_rotations = options.fixed.rotation;
  for (size_t k = 0; k < p.frames.size(); ++k) {
    BundleFrame f;
    f.id = p.frames[k].id;
    f.zoom_group = group_of[k];
    f.ref_from_cam = OrientationFromPanTiltRollDeg(start.frames[k].angles);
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

  RotatingBundleOptions bo;
  bo.fixed.fx = bo.fixed.fy = options.fixed.focal;
  bo.fixed.cx = bo.fixed.cy = options.fixed.principal_point;
  bo.zero_skew = options.fixed.skew;
  // Frames with their own focal length still share one lens centre and skew.
  bo.shared.skew = bo.shared.cx = bo.shared.cy = true;
  const bool kim_hong_start =
      start.method == ToString(Method::kPanTiltClosedForm) || start.method == ToString(Method::kVaryingFocalLinear);
  bo.square_pixels = kim_hong_start;
  bo.distortion_model = options.distortion;
  bo.fix_distortion = options.fixed.distortion;
  bo.rotation_model = BundleRotationModel::kGeneral;
  bo.prior_sigma_deg = options.prior_sigma_deg;
  bo.fix_rotations = fix_rotations;
  bo.loss = options.loss == Loss::kHuber    ? BundleLoss::kHuber
            : options.loss == Loss::kCauchy ? BundleLoss::kCauchy
                                            : BundleLoss::kNone;
  bo.loss_scale_px = options.loss_scale_px;

  auto solved = SolveRotatingBundle(bp, bo);
  if (!solved) return RefineFailure(p, m, solved.error().ToString());
  const RotatingBundleResult& br = *solved;
  if (br.frames.size() != p.frames.size() || br.intrinsics.size() != bp.groups.size())
    return RefineFailure(p, m, "solver failure: the bundle returned a result of the wrong shape");

  io::ProblemResult r;
  r.id = p.id;
  r.ok = true;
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
  r.termination = br.termination;
  if (br.priors_outvoted)
    r.warnings.push_back("the hardware angles disagree grossly with the images: their priors were outvoted");
  if (!br.converged) r.warnings.push_back("the bundle did not report convergence: " + br.termination);
  return r;
}

#endif  // PTZCAL_SELFCAL_HAVE_BUNDLE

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
  if (!pr.converged) r.warnings.push_back("the refinement did not report convergence: " + pr.termination);
  return r;
}

#endif  // PTZCAL_SELFCAL_HAVE_PANTILT_REFINE

}  // namespace

io::ProblemResult Refine(const io::MatchProblem& p, const Links& links, const io::ProblemResult& start,
                         Method method, const Options& options) {
  if (!start.ok) return RefineFailure(p, method, "no closed-form start: " + start.error);
  if (start.frames.size() != p.frames.size())
    return RefineFailure(p, method, "invalid argument: start has the wrong number of frames");
#ifdef PTZCAL_SELFCAL_HAVE_BUNDLE
  if (method == Method::kRotatingBundle) return RunBundle(p, start, options);
#endif
#ifdef PTZCAL_SELFCAL_HAVE_PANTILT_REFINE
  if (method == Method::kPanTiltRefined) return RunPanTiltRefine(p, links, start);
#endif
  (void)links;
  (void)options;
  return RefineFailure(p, method, "invalid argument: " + std::string(ToString(method)) +
                                      " is not built in this ptzcal");
}

}  // namespace ptzcal::calib::selfcal::internal
