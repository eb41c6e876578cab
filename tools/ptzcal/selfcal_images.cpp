// `ptzcal selfcal IMAGE... [--angles FILE]`: docs/imagecal.md.
#include "tools/ptzcal/selfcal_images.h"

#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <vector>

#include "calib/imagecal/image_selfcal.h"
#include "calib/io/atomic_file.h"
#include "calib/io/export.h"
#include "calib/io/results_file.h"
#include "tools/ptzcal/command.h"
#include "tools/ptzcal/progress_display.h"

namespace ptzcal::tools {
namespace {

namespace io = calib::io;

constexpr const char* kHelp = R"(usage: ptzcal selfcal IMAGE... [options]

Self-calibrates a rotating (pan-tilt, optionally zooming) camera from its images; the first image
is the reference. Writes the result schema of the matches path (docs/output-formats.md).

  --angles FILE         CSV with the header image,pan_deg,tilt_deg,zoom (docs/imagecal.md)
  --output FILE         write there (atomically) instead of stdout
  --format F            json (default), opencv-yaml, ros-camera-info
  --frame ID            opencv-yaml / ros-camera-info: the frame to export (default: the reference)
  --distortion M        none, poly (default), analytic, piecewise
  --prior-sigma-deg S   soft priors on the CSV's pan_deg/tilt_deg with sigma S deg (> 0)
  --estimate-encoder-scale  with priors: estimate a pan and a tilt scale factor too
  --principal-point-sigma-px S  weak prior holding the principal point near the image centre
                        (default 3% of the image diagonal)
  --free-principal-point  no principal point prior
  --max-iterations N    the bundle's iteration limit (default 100); a solve that reaches it is
                        reported "not-converged"
  --detector D          sift (default), orb, akaze
  --robust R            lmeds (default), magsac
  --vote-tolerance-deg T  orientation vote against moving objects (0: off, the default)
  --quiet               nothing on stderr but errors
  --progress            progress on stderr even when it is not a terminal (plain lines)

exit status: 0 solved and converged, 1 the calibration failed or did not converge (the reason is
on stderr and in the result) or the output could not be written, 2 bad command line, unreadable
image or malformed angles file.
)";

int Usage(const std::string& msg) {
  std::fprintf(stderr, "ptzcal selfcal: %s\n", msg.c_str());
  return kExitUsage;
}

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream is(line);
  while (std::getline(is, cell, ',')) {
    while (!cell.empty() && (cell.back() == '\r' || cell.back() == ' ')) cell.pop_back();
    while (!cell.empty() && cell.front() == ' ') cell.erase(cell.begin());
    out.push_back(cell);
  }
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

struct AngleRow {
  std::optional<double> pan_deg, tilt_deg, zoom;
};

std::optional<double> ParseCell(const std::string& s, bool* ok) {
  if (s.empty()) return std::nullopt;
  try {
    size_t used = 0;
    const double v = std::stod(s, &used);
    if (used != s.size() || !std::isfinite(v)) *ok = false;
    return v;
  } catch (...) {
    *ok = false;
    return std::nullopt;
  }
}

calib::Result<std::map<std::string, AngleRow>> ReadAngles(const std::string& path) {
  std::ifstream in(path);
  if (!in) return calib::MakeError(calib::Errc::kIo, path + ": cannot be read");
  std::string line;
  if (!std::getline(in, line) || SplitCsv(line) != std::vector<std::string>{"image", "pan_deg", "tilt_deg", "zoom"})
    return calib::MakeError(calib::Errc::kParse, path + ": the header must be image,pan_deg,tilt_deg,zoom");
  std::map<std::string, AngleRow> rows;
  for (int n = 2; std::getline(in, line); ++n) {
    if (line.empty() || line == "\r") continue;
    const auto cells = SplitCsv(line);
    if (cells.size() != 4 || cells[0].empty())
      return calib::MakeError(calib::Errc::kParse, path + ":" + std::to_string(n) + ": expected 4 cells and an image name");
    bool ok = true;
    AngleRow r{ParseCell(cells[1], &ok), ParseCell(cells[2], &ok), ParseCell(cells[3], &ok)};
    if (!ok) return calib::MakeError(calib::Errc::kParse, path + ":" + std::to_string(n) + ": not a finite number");
    if (!rows.emplace(cells[0], r).second)
      return calib::MakeError(calib::Errc::kParse, path + ":" + std::to_string(n) + ": image '" + cells[0] + "' listed twice");
  }
  return rows;
}

}  // namespace

std::optional<std::string> ParsePrincipalPointOptions(const ArgParser& ap, calib::selfcal::Options* options) {
  if (ap.Has("principal-point-sigma-px")) {
    if (ap.Has("free-principal-point")) return "--principal-point-sigma-px and --free-principal-point exclude each other";
    double s = 0.0;
    if (auto err = ap.GetDouble("principal-point-sigma-px", &s)) return *err;
    if (!(s > 0.0) || !std::isfinite(s)) return "--principal-point-sigma-px must be > 0";
    options->principal_point_sigma_px = s;
  }
  options->free_principal_point = ap.Has("free-principal-point");
  return std::nullopt;
}

std::optional<std::string> ExportText(const io::ProblemResult& result, const std::string& frame_id,
                                      const std::string& camera_name, const calib::ImageSize& size,
                                      const std::string& format) {
  std::vector<std::string> warnings;
  auto e = calib::selfcal::ExportFrame(result, frame_id, camera_name, size, &warnings);
  if (!e) {
    std::fprintf(stderr, "ptzcal selfcal: problem \"%s\": %s\n", result.id.c_str(), e.error().message.c_str());
    return std::nullopt;
  }
  for (const std::string& w : warnings) std::fprintf(stderr, "ptzcal selfcal: warning: %s\n", w.c_str());
  return format == "opencv-yaml" ? io::ToOpenCvYaml(*e) : io::ToRosCameraInfo(*e);
}

int WriteOutput(const ArgParser& ap, const std::string& text) {
  if (auto out = ap.Get("output")) {
    auto w = io::WriteFileAtomic(*out, text);
    if (!w) {
      std::fprintf(stderr, "ptzcal selfcal: %s\n", w.error().ToString().c_str());
      return kExitFailure;
    }
    return kExitOk;
  }
  std::fwrite(text.data(), 1, text.size(), stdout);
  return std::fflush(stdout) == 0 ? kExitOk : kExitFailure;
}

int ReportStatus(const io::ProblemResult& r, bool quiet) {
  if (!r.ok) {
    std::fprintf(stderr, "ptzcal selfcal: problem \"%s\": %s\n", r.id.c_str(), r.error.c_str());
    return kExitFailure;
  }
  if (!r.converged) {
    std::fprintf(stderr, "ptzcal selfcal: problem \"%s\": not converged: %s\n", r.id.c_str(),
                 r.termination.value_or("no termination message").c_str());
    return kExitFailure;
  }
  if (!quiet)
    for (const io::LeftOutFrame& l : r.left_out)
      std::fprintf(stderr, "ptzcal selfcal: warning: problem \"%s\": frame \"%s\" left out: %s\n", r.id.c_str(),
                   l.id.c_str(), l.reason.c_str());
  return kExitOk;
}

int RunSelfcalImages(std::span<const std::string> args) {
  ArgParser ap({"help", "estimate-encoder-scale", "free-principal-point", "quiet", "progress"},
               {"angles", "output", "format", "frame", "distortion", "prior-sigma-deg", "detector", "robust",
                "principal-point-sigma-px", "vote-tolerance-deg", "max-iterations"});
  if (auto err = ap.Parse(args)) return Usage(*err + " (see ptzcal selfcal --help)");
  if (ap.Has("help")) {
    std::fputs(kHelp, stdout);
    return kExitOk;
  }
  const auto& images = ap.Positionals();
  if (images.size() < 2) return Usage("self-calibration from images needs at least two images");
  const std::string format = ap.Get("format").value_or("json");
  if (format != "json" && format != "opencv-yaml" && format != "ros-camera-info")
    return Usage("--format: unknown format '" + format + "' (json, opencv-yaml, ros-camera-info)");
  const bool quiet = ap.Has("quiet");

  calib::ImageSelfCalOptions options;
  if (auto d = ap.Get("distortion")) {
    auto m = calib::ParseDistortionModel(*d);
    if (!m) return Usage("--distortion: unknown model '" + *d + "'");
    options.solve.distortion = *m;
  }
  if (auto d = ap.Get("detector")) {
    auto t = calib::vision::ParseDetectorType(*d);
    if (!t) return Usage("--detector: unknown detector '" + *d + "' (sift, orb, akaze)");
    options.features.detector = *t;
  }
  if (auto r = ap.Get("robust")) {
    if (*r == "lmeds") options.robust.method = calib::vision::RobustMethod::kLmeds;
    else if (*r == "magsac") options.robust.method = calib::vision::RobustMethod::kMagsac;
    else return Usage("--robust: unknown method '" + *r + "' (lmeds, magsac)");
  }
  if (ap.Has("prior-sigma-deg")) {
    double s = 0.0;
    if (auto err = ap.GetDouble("prior-sigma-deg", &s)) return Usage(*err);
    if (!(s > 0.0)) return Usage("--prior-sigma-deg must be > 0");
    if (!ap.Has("angles")) return Usage("--prior-sigma-deg needs --angles");
    options.solve.prior_sigma_deg = s;
  }
  if (ap.Has("estimate-encoder-scale")) {
    if (!ap.Has("prior-sigma-deg")) return Usage("--estimate-encoder-scale needs --prior-sigma-deg");
    options.solve.estimate_encoder_scale = true;
  }
  if (ap.Has("vote-tolerance-deg")) {
    double t = 0.0;
    if (auto err = ap.GetDouble("vote-tolerance-deg", &t)) return Usage(*err);
    if (!(t >= 0.0)) return Usage("--vote-tolerance-deg must be >= 0");
    options.vote_tolerance_deg = t;
  }
  if (auto err = ParsePrincipalPointOptions(ap, &options.solve)) return Usage(*err);
  if (ap.Has("max-iterations")) {
    long n = 0;
    if (auto err = ap.GetInt("max-iterations", &n)) return Usage(*err);
    if (n < 1 || n > 100000) return Usage("--max-iterations must be in [1, 100000]");
    options.solve.max_iterations = static_cast<int>(n);
  }
  std::map<std::string, AngleRow> rows;
  if (auto a = ap.Get("angles")) {
    auto r = ReadAngles(*a);
    if (!r) return Usage(r.error().message);
    rows = std::move(*r);
    for (const auto& [name, row] : rows) {
      (void)row;
      if (std::find(images.begin(), images.end(), name) == images.end())
        return Usage(*a + ": image '" + name + "' is not among the images given");
    }
  }

  // Zoom groups: distinct raw zoom positions in order of first appearance, the reference's first;
  // an empty zoom cell means the reference's setting.
  std::vector<calib::ImageFrame> frames;
  std::vector<double> zooms;
  std::optional<double> ref_zoom;
  if (auto it = rows.find(images[0]); it != rows.end()) ref_zoom = it->second.zoom;
  if (ref_zoom) zooms.push_back(*ref_zoom);
  for (const std::string& name : images) {
    calib::ImageFrame f;
    f.id = name;
    f.grey = cv::imread(name, cv::IMREAD_GRAYSCALE);
    if (f.grey.empty()) return Usage("cannot read image '" + name + "'");
    std::optional<double> z;
    if (auto it = rows.find(name); it != rows.end()) {
      f.pan_deg = it->second.pan_deg;
      f.tilt_deg = it->second.tilt_deg;
      z = it->second.zoom;
    }
    if (!z) z = ref_zoom;
    if (z) {
      auto at = std::find(zooms.begin(), zooms.end(), *z);
      f.zoom_group = static_cast<int>(at - zooms.begin());
      if (at == zooms.end()) zooms.push_back(*z);
    }
    frames.push_back(std::move(f));
  }

  ProgressDisplay display(quiet ? ProgressDisplay::Mode::kOff
                                : ap.Has("progress") ? ProgressDisplay::Mode::kLines
                                                     : ProgressDisplay::Mode::kAuto);
  options.progress = [&display](const std::string& stage, int step, int total) { display.Update(stage, step, total); };
  io::ResultsFile results;
  auto solved = calib::SelfCalibrateFromImages(frames, options);
  display.Finish();
  io::ProblemResult pr;
  if (!solved) {
    pr.id = "images";
    pr.method = "auto";
    pr.ok = false;
    pr.error = solved.error().message;
  } else {
    pr = std::move(solved->result);
  }
  results.results.push_back(pr);
  const int status = ReportStatus(pr, quiet);

  std::string text;
  if (format == "json") {
    text = io::ResultsToJson(results);
  } else {
    if (status != kExitOk) return kExitFailure;
    const std::string frame_id = ap.Get("frame").value_or(pr.frames.empty() ? std::string() : pr.frames[0].id);
    auto t = ExportText(pr, frame_id, frame_id, {frames[0].grey.cols, frames[0].grey.rows}, format);
    if (!t) return kExitFailure;
    text = std::move(*t);
  }
  const int written = WriteOutput(ap, text);
  return written != kExitOk ? written : status;
}

}  // namespace ptzcal::tools
