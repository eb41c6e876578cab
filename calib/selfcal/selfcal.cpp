#include "calib/selfcal/selfcal.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <span>

#include "calib/core/distortion_inverse.h"
#include "calib/core/rotation.h"
#include "calib/geometry/chaining.h"
#include "calib/geometry/hartley_rotating.h"
#include "calib/geometry/homography.h"
#include "calib/geometry/two_view.h"
#include "calib/pantilt/pan_tilt_closed_form.h"
#include "calib/pantilt/varying_focal_linear.h"
#include "calib/selfcal/selfcal_internal.h"

namespace ptzcal::calib::selfcal {
namespace {

using io::FrameResult;
using io::MatchProblem;
using io::ProblemResult;

struct MethodName {
  Method method;
  std::string_view name;
};
constexpr MethodName kMethodNames[] = {
    {Method::kAuto, "auto"},
    {Method::kPanTiltClosedForm, "pan-tilt-closed-form"},
    {Method::kVaryingFocalLinear, "varying-focal-linear"},
    {Method::kRotatingLinear, "rotating-linear"},
    {Method::kTwoViewZeroSkew, "two-view-zero-skew"},
    {Method::kTwoViewSquarePixels, "two-view-square-pixels"},
    {Method::kPanTiltRefined, "pan-tilt-refined"},
    {Method::kRotatingBundle, "rotating-bundle"},
};

std::string Fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.6g", v);
  return buf;
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Pixel <-> centred coordinates (the principal point assumed by the Kim-Hong methods).
Eigen::Matrix3d CentringTransform(const ImageSize& size) {
  Eigen::Matrix3d t = Eigen::Matrix3d::Identity();
  t(0, 2) = -0.5 * size.width;
  t(1, 2) = -0.5 * size.height;
  return t;
}

ProblemResult Failure(const MatchProblem& p, std::string_view method, const std::string& why) {
  ProblemResult r;
  r.id = p.id;
  r.ok = false;
  r.method = std::string(method);
  r.error = why;
  return r;
}

ProblemResult Start(const MatchProblem& p, Method m) {
  ProblemResult r;
  r.id = p.id;
  r.ok = true;
  r.method = std::string(ToString(m));
  return r;
}

void AddUnobservable(ProblemResult* r, std::string_view name) {
  if (std::find(r->unobservable.begin(), r->unobservable.end(), name) == r->unobservable.end())
    r->unobservable.emplace_back(name);
}

// Kim-Hong methods: one (f0, fk, orientation) per frame, combined into one f0.
struct PerFrameFocal {
  double f0 = 0.0;
  double ratio = 1.0;
  bool observable = false;
  Eigen::Matrix3d ref_from_cam = Eigen::Matrix3d::Identity();
};

ProblemResult AssembleVaryingFocal(const MatchProblem& p, Method m,
                                   const std::vector<PerFrameFocal>& per_frame, double nominal_f0) {
  ProblemResult r = Start(p, m);
  std::vector<double> f0s;
  for (size_t k = 1; k < per_frame.size(); ++k)
    if (per_frame[k].observable) f0s.push_back(per_frame[k].f0);
  // The reference's focal length is estimated once per frame paired with it; the median keeps
  // one poorly conditioned pair (small angle) from dragging it.
  const bool observable = !f0s.empty();
  const double f0 = observable ? Median(f0s) : nominal_f0;
  if (!observable) AddUnobservable(&r, "focal");
  const Eigen::Vector2d c = p.image_size.Centre();
  for (size_t k = 0; k < p.frames.size(); ++k) {
    FrameResult f;
    f.id = p.frames[k].id;
    f.focal_ratio = k == 0 ? 1.0 : per_frame[k].ratio;
    f.intrinsics = Intrinsics::SquarePixels(f0 * f.focal_ratio, c.x(), c.y());
    f.angles = k == 0 ? PanTiltRoll{} : PanTiltRollFromOrientation(per_frame[k].ref_from_cam);
    r.frames.push_back(f);
  }
  return r;
}

ProblemResult SolvePanTiltClosedForm(const MatchProblem& p, const internal::Links& links) {
  const std::string_view name = ToString(Method::kPanTiltClosedForm);
  std::vector<PerFrameFocal> per_frame(p.frames.size());
  PanTiltPointsOptions opts;
  for (size_t k = 1; k < p.frames.size(); ++k) {
    auto c = PanTiltFromPoints(links.carried[k], p.image_size, opts);
    if (!c) return Failure(p, name, "frame \"" + p.frames[k].id + "\": " + c.error().ToString());
    per_frame[k] = {c->calibration.f0_px, c->calibration.focal_ratio, c->calibration.focal_observable,
                    c->calibration.ref_from_cam};
  }
  return AssembleVaryingFocal(p, Method::kPanTiltClosedForm, per_frame,
                              opts.closed_form.nominal_f0_px);
}

ProblemResult SolveVaryingFocalLinear(const MatchProblem& p, const internal::Links& links) {
  const std::string_view name = ToString(Method::kVaryingFocalLinear);
  std::vector<PerFrameFocal> per_frame(p.frames.size());
  const Eigen::Matrix3d t = CentringTransform(p.image_size);
  VaryingFocalOptions opts;
  opts.conditioning_scale_px = 0.5 * (p.image_size.width + p.image_size.height);
  for (size_t k = 1; k < p.frames.size(); ++k) {
    const Eigen::Matrix3d h_centred = t * links.h_from_ref[k] * t.inverse();
    auto c = VaryingFocalFromHomography(h_centred, opts);
    if (!c) return Failure(p, name, "frame \"" + p.frames[k].id + "\": " + c.error().ToString());
    per_frame[k] = {c->f0_px, c->focal_ratio, true, c->ref_from_cam};
  }
  return AssembleVaryingFocal(p, Method::kVaryingFocalLinear, per_frame, 1000.0);
}

ProblemResult ConstantK(const MatchProblem& p, Method m, const Intrinsics& k,
                        const std::vector<Eigen::Matrix3d>& ref_from_cam,
                        const std::vector<std::string>& unobservable) {
  ProblemResult r = Start(p, m);
  for (size_t i = 0; i < p.frames.size(); ++i) {
    FrameResult f;
    f.id = p.frames[i].id;
    f.intrinsics = k;
    f.focal_ratio = 1.0;
    f.angles = i == 0 ? PanTiltRoll{} : PanTiltRollFromOrientation(ref_from_cam[i]);
    r.frames.push_back(f);
  }
  for (const std::string& u : unobservable) AddUnobservable(&r, u);
  return r;
}

ProblemResult SolveRotatingLinear(const MatchProblem& p, const internal::Links& links) {
  const std::string_view name = ToString(Method::kRotatingLinear);
  if (p.frames.size() < 3)
    return Failure(p, name, "too few points: needs at least 3 frames (2 homographies), got " +
                                std::to_string(p.frames.size()));
  RotatingLinearOptions opts;
  opts.image_size = p.image_size;
  // The weighted form (every pair's own DLT, weighted by its covariance) when every pair gives
  // one; Hartley's equations on the chained transforms otherwise.
  std::vector<PairwiseHomography> edges;
  for (const auto& pair : p.pairs) {
    auto edge = FitPairwiseHomography(p.FrameIndex(pair.from), p.FrameIndex(pair.to), pair.points);
    if (!edge) break;
    edges.push_back(*edge);
  }
  if (!edges.empty() && edges.size() == p.pairs.size()) {
    auto w = CalibrateRotatingWeighted(static_cast<int>(p.frames.size()), edges, opts);
    if (!w) return Failure(p, name, w.error().ToString());
    if (w->ref_from_cam.size() != p.frames.size())
      return Failure(p, name, "solver failure: rotating-linear returned a wrong number of rotations");
    return ConstantK(p, Method::kRotatingLinear, w->intrinsics, w->ref_from_cam, w->unobservable);
  }
  std::vector<Eigen::Matrix3d> hs(links.h_from_ref.begin() + 1, links.h_from_ref.end());
  auto c = CalibrateRotatingLinear(hs, opts);
  if (!c) return Failure(p, name, c.error().ToString());
  if (c->ref_from_cam.size() != p.frames.size())
    return Failure(p, name, "solver failure: rotating-linear returned a wrong number of rotations");
  return ConstantK(p, Method::kRotatingLinear, c->intrinsics, c->ref_from_cam, c->unobservable);
}

ProblemResult SolveTwoView(const MatchProblem& p, const internal::Links& links, Method m) {
  const std::string_view name = ToString(m);
  if (p.frames.size() != 2)
    return Failure(p, name, "invalid argument: " + std::string(name) + " takes exactly 2 frames, got " +
                                std::to_string(p.frames.size()));
  TwoViewOptions opts;
  opts.image_size = p.image_size;
  opts.constraint = m == Method::kTwoViewZeroSkew ? TwoViewConstraint::kZeroSkew
                                                  : TwoViewConstraint::kSquarePixels;
  auto c = CalibrateTwoView(links.h_from_ref[1], opts);
  if (!c) return Failure(p, name, c.error().ToString());
  if (c->ref_from_cam.size() != 2)
    return Failure(p, name, "solver failure: two-view returned a wrong number of rotations");
  return ConstantK(p, m, c->intrinsics, c->ref_from_cam, c->unobservable);
}

// Hardware angles that disagree with the images get a warning (the closed forms do not use them).
void CheckHardwareAngles(const MatchProblem& p, ProblemResult* r) {
  if (!r->ok) return;
  for (size_t k = 0; k < p.frames.size() && k < r->frames.size(); ++k) {
    const io::MatchFrame& f = p.frames[k];
    const auto check = [&](const std::optional<double>& hw, double est, const char* what) {
      if (!hw) return;
      const double diff = std::abs(std::remainder(*hw - est, 360.0));
      if (diff > internal::kAngleDisagreementDeg)
        r->warnings.push_back("frame \"" + f.id + "\": hardware " + what + " " + Fmt(*hw) +
                              " disagrees with the images' " + Fmt(est) + " by " + Fmt(diff) + " deg");
    };
    // Compared relative to the reference: the images see only relative orientations.
    const io::MatchFrame& ref = p.frames[0];
    const PanTiltRoll& est0 = r->frames[0].angles;
    const auto relative = [](const std::optional<double>& hw, const std::optional<double>& hw0, double est0) {
      return hw && hw0 ? std::optional<double>(*hw - *hw0 + est0) : hw;
    };
    if (k > 0) {
      check(relative(f.pan_deg, ref.pan_deg, est0.pan_deg), r->frames[k].angles.pan_deg, "pan_deg");
      check(relative(f.tilt_deg, ref.tilt_deg, est0.tilt_deg), r->frames[k].angles.tilt_deg, "tilt_deg");
    }
  }
}

ProblemResult RunClosedForm(const MatchProblem& p, const internal::Links& links, Method m) {
  switch (m) {
    case Method::kPanTiltClosedForm: return SolvePanTiltClosedForm(p, links);
    case Method::kVaryingFocalLinear: return SolveVaryingFocalLinear(p, links);
    case Method::kRotatingLinear: return SolveRotatingLinear(p, links);
    case Method::kTwoViewZeroSkew:
    case Method::kTwoViewSquarePixels: return SolveTwoView(p, links, m);
    default: return Failure(p, ToString(m), "invalid argument: not a closed form");
  }
}

// Finishes a result: rms_px from the implied homographies, angle warnings.
ProblemResult Finish(const MatchProblem& p, ProblemResult r) {
  if (!r.ok) return r;
  auto rms = ResultTransferRms(p, r);
  if (!rms) return Failure(p, r.method, rms.error().ToString());
  r.rms_px = *rms;
  CheckHardwareAngles(p, &r);
  return r;
}

}  // namespace

namespace internal {

Result<Links> LinkFrames(const MatchProblem& p) {
  const int n = static_cast<int>(p.frames.size());
  if (n < 2) return MakeError(Errc::kInvalidArgument, "needs at least 2 frames");
  if (p.image_size.width <= 0 || p.image_size.height <= 0)
    return MakeError(Errc::kInvalidArgument, "image_size must be positive");
  std::vector<ImagePairMatches> matches;
  for (size_t i = 0; i < p.pairs.size(); ++i) {
    const io::MatchPair& q = p.pairs[i];
    const int a = p.FrameIndex(q.from), b = p.FrameIndex(q.to);
    if (a < 0 || b < 0 || a == b)
      return MakeError(Errc::kInvalidArgument, "pairs[" + std::to_string(i) + "] names unknown frames");
    for (const Eigen::Vector4d& x : q.points)
      if (!x.allFinite()) return MakeError(Errc::kNonFinite, "pairs[" + std::to_string(i) + "]: non-finite point");
    matches.push_back({a, b, q.points});
  }
  ChainOptions opts;
  opts.reference = 0;
  auto chain = ChainTransforms(n, matches, opts);
  if (!chain) return std::unexpected(chain.error());
  Links links;
  links.h_from_ref.assign(n, Eigen::Matrix3d::Identity());
  links.carried.assign(n, {});
  for (size_t i = 0; i < chain->unreachable.size(); ++i) {
    const int k = chain->unreachable[i];
    const std::string why = i < chain->unreachable_reasons.size() ? chain->unreachable_reasons[i] : "";
    links.unreachable.emplace_back(k, "cannot be linked to the reference frame \"" + p.frames[0].id + "\"" +
                                          (why.empty() ? "" : ": " + why));
  }
  if (!links.unreachable.empty()) return links;
  for (int k = 0; k < n; ++k) {
    if (!chain->transforms[k]) {
      links.unreachable.emplace_back(k, "has no transform to the reference frame");
      continue;
    }
    links.h_from_ref[k] = chain->transforms[k]->h_from_ref;
  }
  if (!links.unreachable.empty()) return links;
  // Every match of frame k, carried back to the reference through the other frame's transform:
  // (x_ref, x_k). Matches with the reference itself are carried by the identity, exactly.
  std::vector<Eigen::Matrix3d> ref_from_h(n);
  for (int k = 0; k < n; ++k) ref_from_h[k] = links.h_from_ref[k].inverse();
  for (const ImagePairMatches& m : matches) {
    for (int side = 0; side < 2; ++side) {
      const int k = side == 0 ? m.image_b : m.image_a;      // the frame being linked
      const int other = side == 0 ? m.image_a : m.image_b;  // carried back through this one
      if (k == 0) continue;
      for (const Eigen::Vector4d& x : m.points) {
        const Eigen::Vector2d x_other = side == 0 ? x.head<2>() : x.tail<2>();
        const Eigen::Vector2d x_k = side == 0 ? x.tail<2>() : x.head<2>();
        Eigen::Vector2d x_ref = x_other;
        if (other != 0) {
          const Eigen::Vector3d y = ref_from_h[other] * x_other.homogeneous();
          if (!(std::abs(y.z()) > 1e-12 * y.norm())) continue;  // carried to infinity: unusable
          x_ref = y.hnormalized();
        }
        links.carried[k].emplace_back(x_ref.x(), x_ref.y(), x_k.x(), x_k.y());
      }
    }
  }
  return links;
}

}  // namespace internal

std::string_view ToString(Method m) {
  for (const MethodName& n : kMethodNames)
    if (n.method == m) return n.name;
  return "unknown";
}

std::optional<Method> ParseMethod(std::string_view name) {
  for (const MethodName& n : kMethodNames)
    if (n.name == name) return n.method;
  return std::nullopt;
}

bool IsAvailable(Method m) {
  switch (m) {
    case Method::kPanTiltRefined: return internal::kHavePanTiltRefine;
    case Method::kRotatingBundle: return internal::kHaveBundle;
    default: return true;
  }
}

std::vector<Method> AvailableMethods() {
  std::vector<Method> out;
  for (const MethodName& n : kMethodNames)
    if (IsAvailable(n.method)) out.push_back(n.method);
  return out;
}

Result<FixedParams> ParseFixList(std::string_view list) {
  FixedParams f;
  f.skew = false;
  size_t pos = 0;
  while (pos <= list.size()) {
    const size_t comma = std::min(list.find(',', pos), list.size());
    const std::string_view name = list.substr(pos, comma - pos);
    if (name == "focal") f.focal = true;
    else if (name == "skew") f.skew = true;
    else if (name == "principal-point") f.principal_point = true;
    else if (name == "distortion") f.distortion = true;
    else if (name == "rotation") f.rotation = true;
    else if (name == "none" || name.empty()) {}
    else
      return MakeError(Errc::kInvalidArgument,
                       "--fix: unknown parameter '" + std::string(name) +
                           "' (use focal, skew, principal-point, distortion, rotation or none)");
    pos = comma + 1;
  }
  return f;
}

Result<std::pair<Loss, double>> ParseLoss(std::string_view text) {
  const size_t colon = text.find(':');
  const std::string_view name = text.substr(0, colon);
  double scale = 1.0;
  if (colon != std::string_view::npos) {
    const std::string s(text.substr(colon + 1));
    char* end = nullptr;
    scale = std::strtod(s.c_str(), &end);
    if (s.empty() || end != s.c_str() + s.size() || !std::isfinite(scale) || scale <= 0.0)
      return MakeError(Errc::kInvalidArgument, "--loss: scale '" + s + "' is not a positive number of px");
  }
  if (name == "none") return std::pair{Loss::kNone, scale};
  if (name == "huber") return std::pair{Loss::kHuber, scale};
  if (name == "cauchy") return std::pair{Loss::kCauchy, scale};
  return MakeError(Errc::kInvalidArgument,
                   "--loss: unknown loss '" + std::string(name) + "' (use none, huber:S or cauchy:S)");
}

Result<double> ResultTransferRms(const MatchProblem& p, const ProblemResult& r) {
  if (r.frames.size() != p.frames.size())
    return MakeError(Errc::kInvalidArgument, "the result has " + std::to_string(r.frames.size()) +
                                                 " frames, the problem " + std::to_string(p.frames.size()));
  const size_t n = p.frames.size();
  std::vector<Eigen::Matrix3d> h_from_ref(n);  // H_k_from_0 = K_k R_k^T K_0^-1
  std::vector<Intrinsics> k(n);
  for (size_t i = 0; i < n; ++i) {
    k[i] = r.frames[i].intrinsics;
    if (!k[i].IsFinite() || k[i].fx == 0.0 || k[i].fy == 0.0)
      return MakeError(Errc::kNonFinite, "frame \"" + r.frames[i].id + "\": intrinsics not usable");
  }
  const Eigen::Matrix3d k0_inv = k[0].K().inverse();
  for (size_t i = 0; i < n; ++i)
    h_from_ref[i] = k[i].K() * OrientationFromPanTiltRollDeg(r.frames[i].angles).transpose() * k0_inv;
  const auto undistort = [&](size_t frame, Eigen::Vector2d* px) -> Result<void> {
    const std::optional<Distortion>& d = r.frames[frame].distortion ? r.frames[frame].distortion : r.distortion;
    if (!d || d->model == DistortionModel::kNone) return {};
    auto u = UndistortPixel(k[frame], *d, *px);
    if (!u) return std::unexpected(u.error());
    *px = u->point;
    return {};
  };
  double sum = 0.0;
  size_t count = 0;
  for (const io::MatchPair& q : p.pairs) {
    const int a = p.FrameIndex(q.from), b = p.FrameIndex(q.to);
    if (a < 0 || b < 0) return MakeError(Errc::kInvalidArgument, "pair names an unknown frame");
    const Eigen::Matrix3d h_b_from_a = h_from_ref[b] * h_from_ref[a].inverse();
    for (const Eigen::Vector4d& x : q.points) {
      Eigen::Vector2d xa = x.head<2>(), xb = x.tail<2>();
      if (auto e = undistort(a, &xa); !e) return std::unexpected(e.error());
      if (auto e = undistort(b, &xb); !e) return std::unexpected(e.error());
      const double e2 = SymmetricTransferErrorSq(h_b_from_a, Eigen::Vector4d(xa.x(), xa.y(), xb.x(), xb.y()));
      if (!std::isfinite(e2))
        return MakeError(Errc::kNonFinite, "a point maps to infinity under the result's homography");
      sum += e2;
      count += 2;
    }
  }
  return count ? std::sqrt(sum / static_cast<double>(count)) : 0.0;
}

namespace {

// The problem without the frames in `drop` (and without the pairs that name them).
MatchProblem WithoutFrames(const MatchProblem& p, const std::vector<int>& drop) {
  MatchProblem q;
  q.id = p.id;
  q.image_size = p.image_size;
  std::vector<bool> dropped(p.frames.size(), false);
  for (int k : drop) dropped[k] = true;
  for (size_t k = 0; k < p.frames.size(); ++k)
    if (!dropped[k]) q.frames.push_back(p.frames[k]);
  for (const io::MatchPair& pair : p.pairs) {
    const int a = p.FrameIndex(pair.from), b = p.FrameIndex(pair.to);
    if (a >= 0 && b >= 0 && !dropped[a] && !dropped[b]) q.pairs.push_back(pair);
  }
  return q;
}

ProblemResult SolveLinked(const MatchProblem& p, const internal::Links& links, const Options& options,
                          Solution* solution) {
  switch (options.method) {
    case Method::kPanTiltClosedForm:
    case Method::kVaryingFocalLinear:
    case Method::kRotatingLinear:
    case Method::kTwoViewZeroSkew:
    case Method::kTwoViewSquarePixels:
      return Finish(p, RunClosedForm(p, links, options.method));
    case Method::kPanTiltRefined:
    case Method::kRotatingBundle: {
      // Kim-Hong's refinement refines their own closed form; the bundle starts from auto's choice.
      ProblemResult start = options.method == Method::kPanTiltRefined
                                ? Finish(p, RunClosedForm(p, links, Method::kPanTiltClosedForm))
                                : internal::BestClosedForm(p, links);
      if (!start.ok) return Failure(p, ToString(options.method), "no closed-form start: " + start.error);
      return Finish(p, internal::Refine(p, links, start, options.method, options, solution));
    }
    case Method::kAuto: {
      ProblemResult best = internal::BestClosedForm(p, links);
      if (!best.ok || options.stop_at_closed_form) return best;
      // No rotation (Kim-Hong's pure zoom): the bundle cannot observe more than the ratio the
      // closed form already gives.
      if (std::find(best.unobservable.begin(), best.unobservable.end(), "focal") != best.unobservable.end())
        return best;
      // auto is the full pipeline: every closed form the data allows, the best on the data, then
      // the bundle.
      ProblemResult refined = Finish(p, internal::Refine(p, links, best, Method::kRotatingBundle, options, solution));
      if (!refined.ok) {
        if (solution) {
          solution->bundle.reset();
          solution->observations.clear();
        }
        best.warnings.push_back("rotating-bundle failed, closed form reported: " + refined.error);
        return best;
      }
      return refined;
    }
  }
  return Failure(p, ToString(options.method), "invalid argument: unknown method");
}

}  // namespace

double DefaultPrincipalPointSigmaPx(const ImageSize& size) {
  return kDefaultPrincipalPointSigmaFraction * std::hypot(size.width, size.height);
}

Solution Solve(const MatchProblem& p, const Options& options) {
  Solution solution;
  if (!IsAvailable(options.method)) {
    solution.result = Failure(p, ToString(options.method), "invalid argument: method not built in this ptzcal");
    return solution;
  }
  auto links = internal::LinkFrames(p);
  if (!links) {
    solution.result = Failure(p, ToString(options.method), links.error().ToString());
    return solution;
  }
  if (links->unreachable.empty()) {
    solution.result = SolveLinked(p, *links, options, &solution);
    return solution;
  }
  // Frames no pair links to the reference are left out, by name, and the rest solved.
  std::vector<int> drop;
  std::vector<io::LeftOutFrame> left_out;
  for (const auto& [k, why] : links->unreachable) {
    drop.push_back(k);
    left_out.push_back({p.frames[k].id, why});
  }
  const MatchProblem rest = WithoutFrames(p, drop);
  if (rest.frames.size() < 2) {
    std::string why = "no frame can be linked to the reference frame \"" + p.frames[0].id + "\"";
    for (const io::LeftOutFrame& l : left_out) why += "; frame \"" + l.id + "\" " + l.reason;
    solution.result = Failure(p, ToString(options.method), "too few points: " + why);
    solution.result.left_out = left_out;
    return solution;
  }
  solution = Solve(rest, options);
  ProblemResult& r = solution.result;
  for (const io::LeftOutFrame& l : left_out)
    r.warnings.insert(r.warnings.begin(), "frame \"" + l.id + "\" left out: " + l.reason);
  r.left_out.insert(r.left_out.begin(), left_out.begin(), left_out.end());
  return solution;
}

ProblemResult SolveProblem(const MatchProblem& p, const Options& options) { return Solve(p, options).result; }

std::optional<BundleStart> BundleStartOf(const Solution& solution) {
  if (!solution.result.ok || !solution.bundle || solution.bundle->frames.size() != solution.result.frames.size())
    return std::nullopt;
  BundleStart b;
  for (size_t k = 0; k < solution.result.frames.size(); ++k) {
    b.frame_ids.push_back(solution.result.frames[k].id);
    b.ref_from_cam.push_back(solution.bundle->frames[k].ref_from_cam);
  }
  b.intrinsics = solution.bundle->intrinsics;
  b.distortion = solution.bundle->distortion;
  return b;
}

Result<io::CameraCalibrationExport> ExportFrame(const ProblemResult& r, std::string_view frame_id,
                                                const std::string& camera_name, const ImageSize& image_size,
                                                std::vector<std::string>* warnings) {
  if (!r.ok) return MakeError(Errc::kInvalidArgument, "the calibration failed, nothing to export: " + r.error);
  if (!r.converged)
    return MakeError(Errc::kInvalidArgument, "the solver did not converge, nothing to export: " +
                                                 r.termination.value_or("no termination message"));
  for (const std::string& u : r.unobservable)
    if (u == "focal" || u == "fx" || u == "fy" || u == "principal_point" || u == "skew")
      return MakeError(Errc::kInvalidArgument, u + " is unobservable, no camera matrix to export");
  const FrameResult* frame = nullptr;
  for (const FrameResult& f : r.frames)
    if (f.id == frame_id) frame = &f;
  if (!frame) return MakeError(Errc::kInvalidArgument, "no frame '" + std::string(frame_id) + "' in the result");
  io::CameraCalibrationExport e;
  e.camera_name = camera_name;
  e.image_size = image_size;
  e.intrinsics = frame->intrinsics;
  if (frame->distortion) e.distortion = *frame->distortion;
  else if (r.distortion) e.distortion = *r.distortion;
  e.stddev = frame->stddev;
  e.rms_px = r.rms_px;
  if (std::find(r.unobservable.begin(), r.unobservable.end(), "distortion") != r.unobservable.end()) {
    e.distortion = Distortion::Identity(e.distortion.model, e.distortion.r2);
    e.warnings.push_back("the distortion is unobservable from these frames: the " +
                         std::string(ToString(e.distortion.model)) +
                         " model's identity (no distortion) is written, not an estimate");
  }
  if (std::find(r.prior_dominated.begin(), r.prior_dominated.end(), "principal_point") != r.prior_dominated.end())
    e.warnings.push_back("the frames do not pin the principal point: cx, cy are mostly the prior around the "
                         "image centre");
  if (warnings) warnings->insert(warnings->end(), e.warnings.begin(), e.warnings.end());
  return e;
}

namespace internal {

ProblemResult BestClosedForm(const MatchProblem& p, const Links& links) {
  std::vector<Method> candidates = {Method::kPanTiltClosedForm};
  if (p.frames.size() >= 3) candidates.push_back(Method::kRotatingLinear);
  if (p.frames.size() == 2) {
    candidates.push_back(Method::kTwoViewSquarePixels);
    candidates.push_back(Method::kTwoViewZeroSkew);
  }
  std::optional<ProblemResult> best;
  std::string errors;
  for (Method m : candidates) {
    ProblemResult r = Finish(p, RunClosedForm(p, links, m));
    if (!r.ok) {
      errors += (errors.empty() ? "" : "; ") + r.method + ": " + r.error;
      continue;
    }
    // A later (more general) candidate must fit clearly better to replace an earlier one.
    if (!best || r.rms_px < kAutoImprovement * best->rms_px - kAutoTieFloorPx) best = std::move(r);
  }
  if (!best) return Failure(p, "auto", "no closed form applies: " + errors);
  return *best;
}

}  // namespace internal

io::ResultsFile SolveAll(const io::MatchesFile& file, const Options& options) {
  io::ResultsFile out;
  for (const MatchProblem& p : file.problems) out.results.push_back(SolveProblem(p, options));
  return out;
}

}  // namespace ptzcal::calib::selfcal
