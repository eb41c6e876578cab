#include "calib/selfcal/synthetic_problem.h"

#include <cmath>
#include <random>

#include "calib/selfcal/selfcal.h"
#include "calib/synthetic/synthetic_scene.h"

namespace ptzcal::calib::selfcal {

Result<SyntheticProblem> MakeSyntheticProblem(const SyntheticProblemOptions& o) {
  if (o.num_frames < 2 || o.num_frames > 1000)
    return MakeError(Errc::kInvalidArgument, "number of frames must be in [2, 1000]");
  if (!(o.focal_px > 0.0) || !std::isfinite(o.focal_px))
    return MakeError(Errc::kInvalidArgument, "focal length must be positive");
  if (o.image_size.width <= 0 || o.image_size.height <= 0)
    return MakeError(Errc::kInvalidArgument, "image size must be positive");
  if (!(o.noise_px >= 0.0) || !std::isfinite(o.noise_px))
    return MakeError(Errc::kInvalidArgument, "noise must be >= 0");
  if (!(o.max_angle_deg >= 0.0) || o.max_angle_deg > 60.0)
    return MakeError(Errc::kInvalidArgument, "max angle must be in [0, 60] deg");
  if (!(o.aspect > 0.0) || !std::isfinite(o.aspect) || !std::isfinite(o.skew) || !o.principal_offset_px.allFinite())
    return MakeError(Errc::kInvalidArgument, "aspect, skew and principal offset must be finite, aspect > 0");
  if (o.points_per_view < 8 || o.points_per_view > 100000)
    return MakeError(Errc::kInvalidArgument, "points per view must be in [8, 100000]");
  if (!o.angles.empty() && o.angles.size() != static_cast<size_t>(o.num_frames - 1))
    return MakeError(Errc::kInvalidArgument, "give one angle pair per non-reference frame");
  if (1.0 + o.zoom_step * (o.num_frames - 1) <= 0.0)
    return MakeError(Errc::kInvalidArgument, "zoom step makes a focal length non-positive");

  std::mt19937_64 rng(o.seed ^ 0x9e3779b97f4a7c15ULL);  // angles independent of the scene's draws
  std::uniform_real_distribution<double> mag(0.25 * o.max_angle_deg, o.max_angle_deg);
  std::bernoulli_distribution sign(0.5);
  const Eigen::Vector2d c = o.image_size.Centre() + o.principal_offset_px;
  std::vector<SyntheticView> views;
  for (int k = 0; k < o.num_frames; ++k) {
    SyntheticView v;
    v.id = "f" + std::to_string(k);
    const double f = o.focal_px * (1.0 + o.zoom_step * k);
    v.intrinsics = {f, f * o.aspect, o.skew, c.x(), c.y()};
    PanTiltRoll a;
    if (k > 0) {
      if (!o.angles.empty()) {
        a = o.angles[k - 1];
      } else {
        a.pan_deg = (sign(rng) ? 1.0 : -1.0) * mag(rng);
        a.tilt_deg = (sign(rng) ? 1.0 : -1.0) * mag(rng);
      }
    }
    v.ref_from_cam = o.composition == Composition::kPhysical
                         ? OrientationFromPanTiltRollDeg(a)
                         : Eigen::Matrix3d(RotX(DegToRad(a.tilt_deg)) * RotY(DegToRad(a.pan_deg)) *
                                           RotZ(DegToRad(a.roll_deg)));
    views.push_back(v);
  }
  SyntheticSceneOptions so;
  so.image_size = o.image_size;
  so.points_per_view = o.points_per_view;
  so.noise_sigma_px = o.noise_px;
  so.seed = o.seed;
  const SyntheticScene scene = MakeRotatingScene(views, so);

  SyntheticProblem out;
  io::MatchProblem& p = out.problem;
  p.id = o.id;
  p.image_size = o.image_size;
  io::ProblemResult& t = out.truth;
  t.id = o.id;
  t.ok = true;
  t.method = "truth";
  for (int k = 0; k < o.num_frames; ++k) {
    const PanTiltRoll a = PanTiltRollFromOrientation(views[k].ref_from_cam);
    io::MatchFrame mf{views[k].id, std::nullopt, std::nullopt, std::nullopt};
    if (o.write_angles && k > 0) {
      mf.pan_deg = a.pan_deg;
      mf.tilt_deg = a.tilt_deg;
    }
    p.frames.push_back(mf);
    io::FrameResult fr;
    fr.id = views[k].id;
    fr.intrinsics = views[k].intrinsics;
    fr.angles = a;
    fr.focal_ratio = views[k].intrinsics.fx / views[0].intrinsics.fx;
    t.frames.push_back(fr);
    if (k == 0) continue;
    io::MatchPair q{views[0].id, views[k].id, scene.Correspondences(0, k)};
    if (q.points.size() < 8)
      return MakeError(Errc::kTooFewPoints, "frame " + views[k].id + " shares only " +
                                                std::to_string(q.points.size()) +
                                                " points with the reference: use smaller angles");
    p.pairs.push_back(std::move(q));
  }
  auto rms = ResultTransferRms(p, t);
  if (!rms) return std::unexpected(rms.error());
  t.rms_px = *rms;
  return out;
}

}  // namespace ptzcal::calib::selfcal
