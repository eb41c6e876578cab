// `ptzcal mosaic IMAGE... --calibration FILE -o mosaic.png` : docs/imagecal.md.
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <vector>

#include "calib/core/rotation.h"
#include "calib/io/results_file.h"
#include "calib/mosaic/mosaic.h"
#include "tools/ptzcal/command.h"

namespace ptzcal::tools {
namespace {

namespace io = calib::io;

constexpr const char* kHelp = R"(usage: ptzcal mosaic IMAGE... --calibration FILE -o mosaic.png [options]

Warps the images with a calibration (the JSON `ptzcal selfcal` writes; each image is found by its
frame id, the file name as given to selfcal) into one picture, overlaps averaged.

  --calibration FILE    the result JSON (required)
  -o, --output FILE     the picture (required; format from the extension, e.g. .png)
  --problem ID          the result to use (default: the first)
  --projection P        reference (default), cylindrical, spherical
  --focal-px F          output pixels per unit of the projection (default: the reference's focal)
  --max-side-px N       refuse mosaics larger than N pixels on a side (default 8192)

exit status: 0 written, 1 the mosaic could not be built or written, 2 bad command line or input.
)";

int Usage(const std::string& msg) {
  std::fprintf(stderr, "ptzcal mosaic: %s\n", msg.c_str());
  return kExitUsage;
}

int Run(std::span<const std::string> raw) {
  std::vector<std::string> args(raw.begin(), raw.end());
  for (std::string& a : args)
    if (a == "-o") a = "--output";
  ArgParser ap({"help"}, {"calibration", "output", "problem", "projection", "focal-px", "max-side-px"});
  if (auto err = ap.Parse(args)) return Usage(*err + " (see ptzcal mosaic --help)");
  if (ap.Has("help")) {
    std::fputs(kHelp, stdout);
    return kExitOk;
  }
  if (ap.Positionals().empty()) return Usage("no image given");
  const auto cal_path = ap.Get("calibration");
  const auto out_path = ap.Get("output");
  if (!cal_path) return Usage("--calibration FILE is required");
  if (!out_path) return Usage("-o FILE is required");
  calib::MosaicOptions options;
  if (auto p = ap.Get("projection")) {
    if (*p == "reference") options.projection = calib::MosaicProjection::kReference;
    else if (*p == "cylindrical") options.projection = calib::MosaicProjection::kCylindrical;
    else if (*p == "spherical") options.projection = calib::MosaicProjection::kSpherical;
    else return Usage("--projection: unknown projection '" + *p + "' (reference, cylindrical, spherical)");
  }
  if (ap.Has("focal-px")) {
    if (auto err = ap.GetDouble("focal-px", &options.focal_px)) return Usage(*err);
    if (!(options.focal_px > 0)) return Usage("--focal-px must be > 0");
  }
  if (ap.Has("max-side-px")) {
    long n = 0;
    if (auto err = ap.GetInt("max-side-px", &n)) return Usage(*err);
    if (n < 1 || n > 65536) return Usage("--max-side-px must be in 1..65536");
    options.max_side_px = static_cast<int>(n);
  }

  std::ifstream in(*cal_path);
  if (!in) return Usage(*cal_path + ": cannot be read");
  std::stringstream text;
  text << in.rdbuf();
  auto file = io::ParseResults(text.str());
  if (!file) return Usage(*cal_path + ": " + file.error().message);
  const io::ProblemResult* pr = nullptr;
  for (const io::ProblemResult& r : file->results)
    if (!ap.Get("problem") || r.id == *ap.Get("problem")) {
      pr = &r;
      break;
    }
  if (!pr) return Usage("--problem: no such result in " + *cal_path);
  if (!pr->ok) return Usage(*cal_path + ": result '" + pr->id + "' is an error: " + pr->error);
  for (const std::string& u : pr->unobservable)
    if (u == "focal" || u == "fx" || u == "fy" || u == "rotation")
      return Usage(*cal_path + ": " + u + " is unobservable in this calibration, nothing to warp with");

  std::vector<calib::MosaicFrame> frames;
  for (const std::string& name : ap.Positionals()) {
    const io::FrameResult* fr = nullptr;
    for (const io::FrameResult& f : pr->frames)
      if (f.id == name) fr = &f;
    if (!fr) return Usage("image '" + name + "' has no frame in " + *cal_path);
    calib::MosaicFrame m;
    m.image = cv::imread(name, cv::IMREAD_UNCHANGED);
    if (m.image.empty()) return Usage("cannot read image '" + name + "'");
    if (m.image.type() == CV_8UC4) cv::cvtColor(m.image, m.image, cv::COLOR_BGRA2BGR);
    m.intrinsics = fr->intrinsics;
    m.distortion = fr->distortion ? *fr->distortion : pr->distortion.value_or(calib::Distortion{});
    m.ref_from_cam = calib::OrientationFromPanTiltRollDeg(fr->angles);
    frames.push_back(m);
  }
  auto mosaic = calib::BuildMosaic(frames, options);
  if (!mosaic) {
    std::fprintf(stderr, "ptzcal mosaic: %s\n", mosaic.error().message.c_str());
    return kExitFailure;
  }
  bool ok = false;
  try {
    ok = cv::imwrite(*out_path, mosaic->image);
  } catch (const cv::Exception& e) {
    std::fprintf(stderr, "ptzcal mosaic: %s\n", e.what());
  }
  if (!ok) {
    std::fprintf(stderr, "ptzcal mosaic: cannot write '%s'\n", out_path->c_str());
    return kExitFailure;
  }
  std::fprintf(stderr, "ptzcal mosaic: %d x %d px, %zu frames, %s projection\n", mosaic->geometry.width,
               mosaic->geometry.height, frames.size(), std::string(calib::ToString(options.projection)).c_str());
  return kExitOk;
}

const RegisterCommand kRegister("mosaic", "warp calibrated frames into one picture", Run);

}  // namespace
}  // namespace ptzcal::tools
