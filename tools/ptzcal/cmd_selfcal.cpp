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
  --principal-point-sigma-px S  weak prior holding the principal point near the image centre
                        (default 3% of the image diagonal)
  --free-principal-point  no principal point prior
  --max-iterations N    the bundle's iteration limit (default 100); a solve that reaches it is
                        reported "not-converged"
  --quiet               nothing on stderr but errors

exit status: 0 every problem solved and converged, 1 some problem failed or did not converge (its
result says why) or the output could not be written, 2 bad command line or a matches file that
cannot be read or is malformed.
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
  ArgParser ap({"help", "free-principal-point", "quiet"},
               {"matches", "method", "output", "format", "problem", "frame", "distortion", "prior-sigma-deg", "fix",
                "loss", "principal-point-sigma-px", "max-iterations"});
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

  if (ap.Has("principal-point-sigma-px") && !nonlinear) return needs_nonlinear("principal-point-sigma-px");
  if (auto err = ParsePrincipalPointOptions(ap, &options)) return Usage(*err);
  if (ap.Has("max-iterations")) {
    long n = 0;
    if (auto err = ap.GetInt("max-iterations", &n)) return Usage(*err);
    if (n < 1 || n > 100000) return Usage("--max-iterations must be in [1, 100000]");
    options.max_iterations = static_cast<int>(n);
  }

  auto file = io::ReadMatchesFile(*matches_path);
  if (!file) {
    std::fprintf(stderr, "ptzcal selfcal: %s\n", file.error().message.c_str());
    return kExitUsage;
  }
  const io::ResultsFile results = sc::SolveAll(*file, options);
  const bool quiet = ap.Has("quiet");
  int status = kExitOk;
  for (const io::ProblemResult& r : results.results)
    if (ReportStatus(r, quiet) != kExitOk) status = kExitFailure;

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
    const std::string frame_id = ap.Get("frame").value_or(chosen->frames.at(0).id);
    if (std::none_of(chosen->frames.begin(), chosen->frames.end(), [&](const io::FrameResult& f) { return f.id == frame_id; }))
      return Usage("--frame: problem '" + want + "' has no frame '" + frame_id + "'");
    auto t = ExportText(*chosen, frame_id, chosen->id + "/" + frame_id, problem->image_size, format);
    if (!t) return kExitFailure;
    text = std::move(*t);
  }
  const int written = WriteOutput(ap, text);
  return written != kExitOk ? written : status;
}

const RegisterCommand kRegister("selfcal", "self-calibrate rotating cameras from images or a matches file", Run);

}  // namespace
}  // namespace ptzcal::tools
