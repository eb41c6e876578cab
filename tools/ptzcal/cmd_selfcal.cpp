// `ptzcal selfcal`: self-calibration of rotating cameras from a matches file (docs/cli.md,
// docs/matches-format.md, docs/output-formats.md).
#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include "calib/io/atomic_file.h"
#include "calib/io/export.h"
#include "calib/io/matches_file.h"
#include "calib/io/results_file.h"
#include "calib/selfcal/selfcal.h"
#include "tools/ptzcal/command.h"
#include "tools/ptzcal/selfcal_images.h"

namespace ptzcal::tools {
namespace {

namespace io = calib::io;
namespace sc = calib::selfcal;

constexpr const char* kHelp = R"(usage: ptzcal selfcal IMAGE... [--angles FILE] [options]   (docs/imagecal.md)
       ptzcal selfcal --matches FILE [options]

The first form self-calibrates from the images themselves (`ptzcal selfcal IMAGE... --help` lists
its options, as does docs/imagecal.md); the second, described here, from a matches file.

Self-calibrates every problem of a matches file (docs/matches-format.md) and writes the results
(docs/output-formats.md).

  --matches FILE        the input (required)
  --method M            auto (default), pan-tilt-closed-form, varying-focal-linear,
                        rotating-linear, two-view-zero-skew, two-view-square-pixels,
                        pan-tilt-refined, rotating-bundle (the last two when built)
  --output FILE         write there (atomically) instead of stdout
  --format F            json (default), opencv-yaml, ros-camera-info
  --problem ID          opencv-yaml / ros-camera-info: the problem to export (default: the first)
  --frame ID            opencv-yaml / ros-camera-info: the frame to export (default: the reference)
  rotating-bundle (and auto, which ends in it when the bundle is built) only:
  --distortion M        none (default), poly, analytic, piecewise
  --prior-sigma-deg S   soft priors on the frames' pan_deg/tilt_deg with sigma S deg (> 0)
  --fix LIST            comma-separated: focal, skew, principal-point, distortion, rotation, none
                        (default: skew)
  --loss L              none (default), huber:S, cauchy:S (S in px)

exit status: 0 every problem solved, 1 some problem failed (its result says why) or the output
could not be written, 2 bad command line or a matches file that cannot be read or is malformed.
)";

// The bundle options (--distortion, --prior-sigma-deg, --fix, --loss) apply to the bundle only.
bool UsesBundle(sc::Method m) { return m == sc::Method::kAuto || m == sc::Method::kRotatingBundle; }

int Usage(const std::string& msg) {
  std::fprintf(stderr, "ptzcal selfcal: %s\n", msg.c_str());
  return kExitUsage;
}

int Run(std::span<const std::string> args) {
  // `ptzcal selfcal IMAGE... [--angles FILE]`: self-calibration from images (selfcal_images.cpp).
  const bool has_matches = std::ranges::any_of(
      args, [](const std::string& a) { return a == "--matches" || a.starts_with("--matches="); });
  if (!has_matches && !(args.size() == 1 && (args[0] == "--help" || args[0] == "-h"))) return RunSelfcalImages(args);
  ArgParser ap({"help"}, {"matches", "method", "output", "format", "problem", "frame", "distortion",
                          "prior-sigma-deg", "fix", "loss"});
  if (auto err = ap.Parse(args)) return Usage(*err + " (see ptzcal selfcal --help)");
  if (ap.Has("help")) {
    std::fputs(kHelp, stdout);
    return kExitOk;
  }
  if (!ap.Positionals().empty()) return Usage("unexpected argument '" + ap.Positionals()[0] + "'");
  const auto matches_path = ap.Get("matches");
  if (!matches_path) return Usage("--matches FILE is required (see ptzcal selfcal --help)");

  sc::Options options;
  if (auto m = ap.Get("method")) {
    auto parsed = sc::ParseMethod(*m);
    if (!parsed) return Usage("--method: unknown method '" + *m + "'");
    if (!sc::IsAvailable(*parsed)) return Usage("--method: " + *m + " is not built in this ptzcal");
    options.method = *parsed;
  }
  const std::string format = ap.Get("format").value_or("json");
  if (format != "json" && format != "opencv-yaml" && format != "ros-camera-info")
    return Usage("--format: unknown format '" + format + "' (json, opencv-yaml, ros-camera-info)");
  if (format == "json" && (ap.Has("problem") || ap.Has("frame")))
    return Usage("--problem and --frame select what opencv-yaml / ros-camera-info export");

  const bool nonlinear_built = sc::IsAvailable(sc::Method::kRotatingBundle);
  const bool nonlinear = UsesBundle(options.method) && (options.method != sc::Method::kAuto || nonlinear_built);
  const auto needs_nonlinear = [&](const char* opt) {
    return Usage(std::string("--") + opt + " applies to the bundle (rotating-bundle" +
                 (nonlinear_built ? ", auto" : "") + "), not to --method " +
                 std::string(sc::ToString(options.method)));
  };
  if (auto d = ap.Get("distortion")) {
    auto m = calib::ParseDistortionModel(*d);
    if (!m) return Usage("--distortion: unknown model '" + *d + "' (none, poly, analytic, piecewise)");
    if (*m != calib::DistortionModel::kNone && !nonlinear) return needs_nonlinear("distortion");
    options.distortion = *m;
  }
  if (ap.Has("prior-sigma-deg")) {
    double s = 0.0;
    if (auto err = ap.GetDouble("prior-sigma-deg", &s)) return Usage(*err);
    if (!(s > 0.0)) return Usage("--prior-sigma-deg must be > 0 (use --fix rotation for known angles)");
    if (!nonlinear) return needs_nonlinear("prior-sigma-deg");
    options.prior_sigma_deg = s;
  }
  if (auto f = ap.Get("fix")) {
    auto fixed = sc::ParseFixList(*f);
    if (!fixed) return Usage(fixed.error().message);
    if (!nonlinear) return needs_nonlinear("fix");
    options.fixed = *fixed;
  }
  if (auto l = ap.Get("loss")) {
    auto loss = sc::ParseLoss(*l);
    if (!loss) return Usage(loss.error().message);
    if (!nonlinear && loss->first != sc::Loss::kNone) return needs_nonlinear("loss");
    options.loss = loss->first;
    options.loss_scale_px = loss->second;
  }

  auto file = io::ReadMatchesFile(*matches_path);
  if (!file) {
    std::fprintf(stderr, "ptzcal selfcal: %s\n", file.error().message.c_str());
    return kExitUsage;
  }
  const io::ResultsFile results = sc::SolveAll(*file, options);
  bool all_ok = true;
  for (const io::ProblemResult& r : results.results) {
    if (!r.ok) {
      all_ok = false;
      std::fprintf(stderr, "ptzcal selfcal: problem \"%s\": %s\n", r.id.c_str(), r.error.c_str());
    }
  }

  std::string text;
  if (format == "json") {
    text = io::ResultsToJson(results);
  } else {
    const io::ProblemResult* chosen = nullptr;
    const io::MatchProblem* problem = nullptr;
    const std::string want = ap.Get("problem").value_or(file->problems[0].id);
    for (size_t i = 0; i < results.results.size(); ++i) {
      if (results.results[i].id == want) {
        chosen = &results.results[i];
        problem = &file->problems[i];
      }
    }
    if (!chosen) return Usage("--problem: no problem has the id '" + want + "'");
    if (!chosen->ok) return kExitFailure;  // the reason is on stderr already
    for (const std::string& u : chosen->unobservable) {
      if (u == "focal" || u == "fx" || u == "fy" || u == "principal_point" || u == "skew") {
        std::fprintf(stderr, "ptzcal selfcal: problem \"%s\": %s is unobservable, no camera matrix to export\n",
                     chosen->id.c_str(), u.c_str());
        return kExitFailure;
      }
    }
    const std::string frame_id = ap.Get("frame").value_or(chosen->frames.at(0).id);
    const io::FrameResult* frame = nullptr;
    for (const io::FrameResult& f : chosen->frames)
      if (f.id == frame_id) frame = &f;
    if (!frame) return Usage("--frame: problem '" + want + "' has no frame '" + frame_id + "'");
    io::CameraCalibrationExport e;
    e.camera_name = chosen->id + "/" + frame->id;
    e.image_size = problem->image_size;
    e.intrinsics = frame->intrinsics;
    if (frame->distortion) e.distortion = *frame->distortion;
    else if (chosen->distortion) e.distortion = *chosen->distortion;
    e.stddev = frame->stddev;
    e.rms_px = chosen->rms_px;
    text = format == "opencv-yaml" ? io::ToOpenCvYaml(e) : io::ToRosCameraInfo(e);
  }

  if (auto out = ap.Get("output")) {
    auto w = io::WriteFileAtomic(*out, text);
    if (!w) {
      std::fprintf(stderr, "ptzcal selfcal: %s\n", w.error().ToString().c_str());
      return kExitFailure;
    }
  } else {
    std::fwrite(text.data(), 1, text.size(), stdout);
    if (std::fflush(stdout) != 0) return kExitFailure;
  }
  return all_ok ? kExitOk : kExitFailure;
}

const RegisterCommand kRegister("selfcal", "self-calibrate rotating cameras from images or a matches file", Run);

}  // namespace
}  // namespace ptzcal::tools
