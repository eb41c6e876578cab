#include "daemon/ptzcald/frame_solver.h"

#include <algorithm>
#include <map>

#include "calib/imagecal/image_selfcal.h"
#include "daemon/ptzcald/errors.h"

namespace ptzcal::daemon {
namespace {

// Tracks from the pipeline's inlier matches: features linked by any usable pair are one scene
// point (union-find over (frame, feature)); a track that holds two features of one frame is
// inconsistent and dropped.
std::vector<calib::BundleObservation> TracksOf(const calib::ImageSelfCalResult& r) {
  std::vector<size_t> offset(r.features.size() + 1, 0);
  for (size_t f = 0; f < r.features.size(); ++f) offset[f + 1] = offset[f] + r.features[f].points.size();
  std::vector<size_t> parent(offset.back());
  for (size_t i = 0; i < parent.size(); ++i) parent[i] = i;
  auto find = [&](size_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (const calib::ImagePairReport& p : r.pairs) {
    if (p.status != calib::vision::PairStatus::kOk) continue;
    for (const calib::vision::Match& m : p.inlier_matches) {
      const size_t a = find(offset[p.from] + m.index0), b = find(offset[p.to] + m.index1);
      if (a != b) parent[a] = b;
    }
  }
  std::map<size_t, std::vector<std::pair<int, int>>> members;  // root -> (frame, feature)
  for (size_t f = 0; f < r.features.size(); ++f)
    for (size_t k = 0; k < r.features[f].points.size(); ++k) {
      const size_t root = find(offset[f] + k);
      members[root].emplace_back(static_cast<int>(f), static_cast<int>(k));
    }
  std::vector<calib::BundleObservation> out;
  int id = 0;
  for (const auto& [root, list] : members) {
    if (list.size() < 2) continue;
    std::vector<int> frames;
    for (const auto& [f, k] : list) frames.push_back(f);
    std::sort(frames.begin(), frames.end());
    if (std::adjacent_find(frames.begin(), frames.end()) != frames.end()) continue;
    for (const auto& [f, k] : list) out.push_back({f, id, r.features[f].points[k]});
    ++id;
  }
  return out;
}

}  // namespace

SolveFn MakeFrameSolver() {
  return [](const ZoomSolveInput& input, const RecalibrationSection& plan, const std::atomic<bool>& cancel,
            const SolveProgress& progress) -> Result<ZoomCalibration> {
    std::vector<calib::ImageFrame> frames;
    for (size_t i = 0; i < input.frames.size(); ++i) {
      const CalibrationFrame& f = input.frames[i];
      if (input.head)  // true = scale x reported + offset (docs/bundle.md)
        frames.push_back({"pose" + std::to_string(i), f.grey, input.head->pan_scale * f.pan_deg,
                          input.head->tilt_scale * f.tilt_deg + input.head->tilt_offset_deg, 0});
      else
        frames.push_back({"pose" + std::to_string(i), f.grey, f.pan_deg, f.tilt_deg, 0});
    }
    calib::ImageSelfCalOptions o;
    o.distortion = *calib::ParseDistortionModel(plan.distortion);
    o.prior_sigma_deg = plan.prior_sigma_deg;
    o.estimate_encoder_scale = !input.head;
    o.cancelled = [&cancel] { return cancel.load(); };
    o.progress = progress;
    auto r = calib::SelfCalibrateFromImages(frames, o);
    if (!r) return std::unexpected(FromCalib(r.error()));
    const calib::RotatingBundleResult& b = r->bundle;
    for (const std::string& u : b.unobservable)
      if (u == "focal" || u == "fx" || u == "fy" || u == "principal_point")
        return MakeError(Errc::kPoorlyDetermined, "the poses leave " + u + " unobservable");
    ZoomCalibration z;
    z.zoom = input.zoom;
    z.zoom_raw = input.zoom_raw;
    z.intrinsics = b.intrinsics.at(0);
    z.distortion = b.distortion.at(0);
    if (!b.stddev.empty()) {
      const calib::IntrinsicsStddev& s = b.stddev[0];
      z.stddev = {s.fx.value_or(s.fy.value_or(0.0)), s.fy.value_or(s.fx.value_or(0.0)), s.skew.value_or(0.0),
                  s.cx.value_or(0.0), s.cy.value_or(0.0)};
    } else {
      return MakeError(Errc::kPoorlyDetermined, "no uncertainty could be computed for the result");
    }
    if (input.tracks_out) *input.tracks_out = TracksOf(*r);
    z.rms_px = b.rms_px;
    z.frames = static_cast<int>(r->bundle_frames.size());
    z.pan_scale = input.head ? input.head->pan_scale : b.encoder.pan_scale;
    z.tilt_scale = input.head ? input.head->tilt_scale : b.encoder.tilt_scale;
    if (b.priors_outvoted) {
      // The images win over the head's angles; the result stands, but say so in the log (the
      // caller validates the residual and the standard deviations).
    }
    return z;
  };
}

}  // namespace ptzcal::daemon
