// `ptzcal selfcal IMAGE... [--angles FILE]`: docs/imagecal.md.
#include "tools/ptzcal/selfcal_images.h"

#include <opencv2/imgcodecs.hpp>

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
  --detector D          sift (default), orb, akaze
  --robust R            lmeds (default), magsac

exit status: 0 solved, 1 the calibration failed (the reason is on stderr and in the result) or the
output could not be written, 2 bad command line, unreadable image or malformed angles file.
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

int RunSelfcalImages(std::span<const std::string> args) {
  ArgParser ap({"help"}, {"angles", "output", "format", "frame", "distortion", "prior-sigma-deg", "detector", "robust"});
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

  calib::ImageSelfCalOptions options;
  if (auto d = ap.Get("distortion")) {
    auto m = calib::ParseDistortionModel(*d);
    if (!m) return Usage("--distortion: unknown model '" + *d + "'");
    options.distortion = *m;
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
    options.prior_sigma_deg = s;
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

  io::ResultsFile results;
  io::ProblemResult pr;
  pr.id = "images";
  pr.method = "rotating-bundle";
  auto solved = calib::SelfCalibrateFromImages(frames, options);
  if (!solved) {
    pr.ok = false;
    pr.error = solved.error().message;
    std::fprintf(stderr, "ptzcal selfcal: %s\n", pr.error.c_str());
  } else {
    const calib::RotatingBundleResult& b = solved->bundle;
    pr.ok = true;
    pr.rms_px = b.rms_px;
    pr.unobservable = b.unobservable;
    pr.termination = b.termination;
    if (b.priors_outvoted) pr.warnings.push_back("some hardware angles were outvoted by the images");
    for (size_t i = 0; i < solved->excluded_frames.size(); ++i)
      pr.warnings.push_back("frame '" + frames[solved->excluded_frames[i]].id + "' excluded: " + solved->excluded_reasons[i]);
    for (const calib::ImagePairReport& p : solved->pairs)
      if (p.status != calib::vision::PairStatus::kOk)
        pr.warnings.push_back("pair " + frames[p.from].id + "-" + frames[p.to].id + ": " + p.reason);
    const double f_ref = b.intrinsics[frames[0].zoom_group].fx;
    for (size_t k = 0; k < b.frames.size(); ++k) {
      const calib::ImageFrame& in = frames[solved->bundle_frames[k]];
      io::FrameResult fr;
      fr.id = in.id;
      fr.intrinsics = b.intrinsics[in.zoom_group];
      fr.angles = b.frames[k].angles;
      fr.focal_ratio = fr.intrinsics.fx / f_ref;
      if (!b.stddev.empty()) {
        const calib::IntrinsicsStddev& s = b.stddev[in.zoom_group];
        fr.stddev = io::IntrinsicsStddev{s.fx, s.fy, s.skew, s.cx, s.cy};
      }
      if (zooms.size() > 1) fr.distortion = b.distortion[in.zoom_group];
      pr.frames.push_back(fr);
    }
    if (zooms.size() <= 1) pr.distortion = b.distortion[0];
  }
  results.results.push_back(pr);

  std::string text;
  if (format == "json") {
    text = io::ResultsToJson(results);
  } else {
    if (!pr.ok) return kExitFailure;
    for (const std::string& u : pr.unobservable)
      if (u == "focal" || u == "fx" || u == "fy" || u == "principal_point" || u == "skew") {
        std::fprintf(stderr, "ptzcal selfcal: %s is unobservable, no camera matrix to export\n", u.c_str());
        return kExitFailure;
      }
    const std::string frame_id = ap.Get("frame").value_or(pr.frames.at(0).id);
    const io::FrameResult* frame = nullptr;
    for (const io::FrameResult& f : pr.frames)
      if (f.id == frame_id) frame = &f;
    if (!frame) return Usage("--frame: no frame '" + frame_id + "' in the result");
    io::CameraCalibrationExport e;
    e.camera_name = frame->id;
    e.image_size = {frames[0].grey.cols, frames[0].grey.rows};
    e.intrinsics = frame->intrinsics;
    e.distortion = frame->distortion ? *frame->distortion : pr.distortion.value_or(calib::Distortion{});
    e.stddev = frame->stddev;
    e.rms_px = pr.rms_px;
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
  return pr.ok ? kExitOk : kExitFailure;
}

}  // namespace ptzcal::tools
