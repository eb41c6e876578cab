// `ptzcal synth`: writes a synthetic matches problem and its hidden truth (the README demo;
// docs/cli.md).
#include <charconv>
#include <cstdio>
#include <string>

#include "calib/io/atomic_file.h"
#include "calib/io/matches_file.h"
#include "calib/io/results_file.h"
#include "calib/selfcal/synthetic_problem.h"
#include "tools/ptzcal/command.h"

namespace ptzcal::tools {
namespace {

namespace io = calib::io;
namespace sc = calib::selfcal;

constexpr const char* kHelp = R"(usage: ptzcal synth --output MATCHES.json [--truth TRUTH.json] [options]

Generates one self-calibration problem of a camera rotating about its centre, with known
intrinsics and angles, and writes it as a matches file (docs/matches-format.md); the truth goes
to --truth in the shape of a selfcal result (docs/output-formats.md).

  --output FILE         the matches file (required; "-" for stdout)
  --truth FILE          the hidden truth (optional)
  --seed N              random seed (default 1)
  --noise-px S          Gaussian noise sigma on every coordinate, px (default 0.5)
  --focal-px F          focal length of the reference frame, px (default 1000)
  --zoom-step R         frame k has focal F * (1 + R k) (default 0.1; 0 = constant zoom)
  --frames N            number of frames including the reference (default 3)
  --max-angle-deg A     pan and tilt of each frame drawn from +-[A/4, A] (default 5)
  --angles LIST         explicit pan:tilt pairs in degrees for frames 1.., e.g. "2:1,-3:0.5"
  --composition C       physical (default: R_y(pan) R_x(tilt)) or kim-hong (R_x(tilt) R_y(pan))
  --image-size WxH      (default 640x480)
  --points N            points drawn per view (default 100)
  --no-angles           do not write the frames' pan_deg / tilt_deg
  --id ID               problem id (default "synthetic")
)";

int Usage(const std::string& msg) {
  std::fprintf(stderr, "ptzcal synth: %s\n", msg.c_str());
  return kExitUsage;
}

bool ParseDouble(std::string_view s, double* out) {
  auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), *out);
  return ec == std::errc() && p == s.data() + s.size() && std::isfinite(*out);
}

int Run(std::span<const std::string> args) {
  ArgParser ap({"help", "no-angles"}, {"output", "truth", "seed", "noise-px", "focal-px", "zoom-step", "frames",
                                       "max-angle-deg", "angles", "composition", "image-size", "points", "id"});
  if (auto err = ap.Parse(args)) return Usage(*err + " (see ptzcal synth --help)");
  if (ap.Has("help")) {
    std::fputs(kHelp, stdout);
    return kExitOk;
  }
  if (!ap.Positionals().empty()) return Usage("unexpected argument '" + ap.Positionals()[0] + "'");
  const auto output = ap.Get("output");
  if (!output) return Usage("--output FILE is required (see ptzcal synth --help)");

  sc::SyntheticProblemOptions o;
  long n = 0;
  if (ap.Has("seed")) {
    if (auto e = ap.GetInt("seed", &n)) return Usage(*e);
    if (n < 0) return Usage("--seed must be >= 0");
    o.seed = static_cast<uint64_t>(n);
  }
  if (auto e = ap.GetDouble("noise-px", &o.noise_px)) return Usage(*e);
  if (auto e = ap.GetDouble("focal-px", &o.focal_px)) return Usage(*e);
  if (auto e = ap.GetDouble("zoom-step", &o.zoom_step)) return Usage(*e);
  if (auto e = ap.GetDouble("max-angle-deg", &o.max_angle_deg)) return Usage(*e);
  if (ap.Has("frames")) {
    if (auto e = ap.GetInt("frames", &n)) return Usage(*e);
    if (n < 2 || n > 1000) return Usage("--frames must be in [2, 1000]");
    o.num_frames = static_cast<int>(n);
  }
  if (ap.Has("points")) {
    if (auto e = ap.GetInt("points", &n)) return Usage(*e);
    if (n < 8 || n > 100000) return Usage("--points must be in [8, 100000]");
    o.points_per_view = static_cast<int>(n);
  }
  if (auto a = ap.Get("angles")) {
    std::string_view rest = *a;
    while (!rest.empty()) {
      const size_t comma = std::min(rest.find(','), rest.size());
      const std::string_view item = rest.substr(0, comma);
      const size_t colon = item.find(':');
      calib::PanTiltRoll ptr;
      if (colon == std::string_view::npos || !ParseDouble(item.substr(0, colon), &ptr.pan_deg) ||
          !ParseDouble(item.substr(colon + 1), &ptr.tilt_deg))
        return Usage("--angles: '" + std::string(item) + "' is not pan:tilt in degrees");
      o.angles.push_back(ptr);
      rest = comma < rest.size() ? rest.substr(comma + 1) : std::string_view();
    }
    if (!ap.Has("frames")) o.num_frames = static_cast<int>(o.angles.size()) + 1;
  }
  if (auto c = ap.Get("composition")) {
    if (*c == "physical") o.composition = sc::Composition::kPhysical;
    else if (*c == "kim-hong") o.composition = sc::Composition::kKimHong;
    else return Usage("--composition: '" + *c + "' (physical or kim-hong)");
  }
  if (auto s = ap.Get("image-size")) {
    const size_t x = s->find('x');
    double w = 0, h = 0;
    if (x == std::string::npos || !ParseDouble(std::string_view(*s).substr(0, x), &w) ||
        !ParseDouble(std::string_view(*s).substr(x + 1), &h) || w < 1 || h < 1 || w != static_cast<int>(w) ||
        h != static_cast<int>(h) || w > 1e5 || h > 1e5)
      return Usage("--image-size: '" + *s + "' is not WIDTHxHEIGHT");
    o.image_size = {static_cast<int>(w), static_cast<int>(h)};
  }
  if (ap.Has("no-angles")) o.write_angles = false;
  if (auto id = ap.Get("id")) o.id = *id;

  auto made = sc::MakeSyntheticProblem(o);
  if (!made) return Usage(made.error().ToString());
  io::MatchesFile matches;
  matches.problems.push_back(made->problem);
  io::ResultsFile truth;
  truth.results.push_back(made->truth);

  const auto write = [](const std::string& path, const std::string& text) -> bool {
    if (path == "-") {
      std::fwrite(text.data(), 1, text.size(), stdout);
      return std::fflush(stdout) == 0;
    }
    auto w = io::WriteFileAtomic(path, text);
    if (!w) std::fprintf(stderr, "ptzcal synth: %s\n", w.error().ToString().c_str());
    return w.has_value();
  };
  if (!write(*output, io::MatchesToJson(matches))) return kExitFailure;
  if (auto t = ap.Get("truth"); t && !write(*t, io::ResultsToJson(truth))) return kExitFailure;
  return kExitOk;
}

const RegisterCommand kRegister("synth", "write a synthetic matches problem and its truth", Run);

}  // namespace
}  // namespace ptzcal::tools
