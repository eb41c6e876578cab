// `ptzcal target`: planar-target (Zhang) calibration with Ma, Chen & Moore's distortion models,
// reading Zhang's point files (docs/target.md has the flags, the input layout and the output).
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "calib/core/distortion.h"
#include "calib/io/atomic_file.h"
#include "calib/io/export.h"
#include "calib/target/planar_calibration.h"
#include "calib/target/point_file.h"
#include "tools/ptzcal/command.h"

namespace ptzcal::tools {
namespace {

constexpr int kTargetSchemaVersion = 1;

constexpr const char* kUsage =
    "usage: ptzcal target --model-points FILE --image-points FILE [FILE...]\n"
    "                     [--distortion none|poly|analytic|piecewise] [--format json|opencv-yaml|"
    "ros-camera-info]\n"
    "                     [--image-size WxH] [--output FILE]\n"
    "\n"
    "Planar-target calibration (Zhang's method, all parameters refined together, Ma et al.'s\n"
    "distortion models). Point files hold whitespace-separated (x, y) pairs, Zhang's layout: the\n"
    "model file the target coordinates (plane Z = 0), each image file the pixels of the same points\n"
    "in the same order. At least 3 image files. Files after the first --image-points value are\n"
    "image files too.\n"
    "  --distortion M    none, poly (model 6, default), analytic (model 7), piecewise (model 12)\n"
    "  --format F        json (default), opencv-yaml, ros-camera-info\n"
    "  --image-size WxH  image size for the YAML formats (default: the extent of the points)\n"
    "  --output FILE     write there (atomically) instead of stdout\n"
    "Exit codes: 0 ok, 1 calibration or write failed, 2 bad command line or malformed file.\n";

nlohmann::ordered_json IntrinsicsJson(const calib::Intrinsics& k) {
  return {{"fx", k.fx}, {"fy", k.fy}, {"skew", k.skew}, {"cx", k.cx}, {"cy", k.cy}};
}

std::string ToJson(const calib::PlanarCalibrationResult& r, const std::vector<std::string>& files,
                   const std::optional<calib::ImageSize>& image_size) {
  nlohmann::ordered_json j;
  j["schema_version"] = kTargetSchemaVersion;
  j["J"] = r.J;
  j["rms_px"] = r.rms_px;
  j["residual_sigma_px"] = r.residual_sigma_px;
  j["num_images"] = r.poses.size();
  j["num_observations"] = r.num_observations;
  if (image_size) j["image_size"] = {image_size->width, image_size->height};
  j["intrinsics"] = IntrinsicsJson(r.intrinsics);
  if (r.intrinsics_stddev) {
    const auto& s = *r.intrinsics_stddev;
    j["stddev"] = {{"fx", s.fx}, {"fy", s.fy}, {"skew", s.skew}, {"cx", s.cx}, {"cy", s.cy}};
  } else {
    j["stddev"] = nullptr;
  }
  const int nc = calib::NumDistortionCoeffs(r.distortion.model);
  nlohmann::ordered_json d;
  d["model"] = std::string(calib::ToString(r.distortion.model));
  d["coefficients"] = nlohmann::json::array();
  for (int i = 0; i < nc; ++i) d["coefficients"].push_back(r.distortion.coeffs[i]);
  if (r.distortion.model == calib::DistortionModel::kPiecewise) {
    d["r2"] = r.distortion.r2;
  } else {
    d["r2"] = nullptr;
  }
  if (r.distortion_stddev) {
    d["stddev"] = nlohmann::json::array();
    for (int i = 0; i < nc; ++i) d["stddev"].push_back((*r.distortion_stddev)[i]);
  } else {
    d["stddev"] = nullptr;
  }
  j["distortion"] = d;
  j["closed_form_intrinsics"] = IntrinsicsJson(r.closed_form_intrinsics);
  j["images"] = nlohmann::json::array();
  for (size_t i = 0; i < r.poses.size(); ++i) {
    const auto& p = r.poses[i];
    nlohmann::ordered_json im;
    im["file"] = i < files.size() ? files[i] : "";
    im["cam_from_target_angle_axis"] = {p.cam_from_target_angle_axis.x(),
                                        p.cam_from_target_angle_axis.y(),
                                        p.cam_from_target_angle_axis.z()};
    im["cam_from_target_translation"] = {p.cam_from_target_translation.x(),
                                         p.cam_from_target_translation.y(),
                                         p.cam_from_target_translation.z()};
    j["images"].push_back(im);
  }
  j["termination"] = r.termination;
  j["iterations"] = r.iterations;
  j["r2_updates"] = r.r2_updates;
  return j.dump(2) + "\n";
}

std::optional<calib::ImageSize> ParseImageSize(const std::string& s) {
  const auto x = s.find('x');
  if (x == std::string::npos) return std::nullopt;
  try {
    size_t a = 0, b = 0;
    const int w = std::stoi(s.substr(0, x), &a);
    const int h = std::stoi(s.substr(x + 1), &b);
    if (a != x || b != s.size() - x - 1 || w <= 0 || h <= 0) return std::nullopt;
    return calib::ImageSize{w, h};
  } catch (...) {
    return std::nullopt;
  }
}

int RunTarget(std::span<const std::string> args) {
  ArgParser parser({"help"}, {"model-points", "image-points", "distortion", "format", "output",
                              "image-size"});
  if (auto err = parser.Parse(args)) {
    std::fprintf(stderr, "ptzcal target: %s\n%s", err->c_str(), kUsage);
    return kExitUsage;
  }
  if (parser.Has("help")) {
    std::fputs(kUsage, stdout);
    return kExitOk;
  }
  auto usage_error = [](const std::string& msg) {
    std::fprintf(stderr, "ptzcal target: %s\n", msg.c_str());
    return kExitUsage;
  };
  const auto model_file = parser.Get("model-points");
  if (!model_file) return usage_error("--model-points FILE is required");
  std::vector<std::string> image_files = parser.GetAll("image-points");
  if (image_files.empty()) return usage_error("--image-points FILE... is required");
  for (const auto& p : parser.Positionals()) image_files.push_back(p);

  calib::PlanarCalibrationOptions options;
  if (auto m = parser.Get("distortion")) {
    const auto model = calib::ParseDistortionModel(*m);
    if (!model)
      return usage_error("--distortion: '" + *m + "' is not one of none, poly, analytic, piecewise");
    options.model = *model;
  }
  const std::string format = parser.Get("format").value_or("json");
  if (format != "json" && format != "opencv-yaml" && format != "ros-camera-info")
    return usage_error("--format: '" + format + "' is not one of json, opencv-yaml, ros-camera-info");
  std::optional<calib::ImageSize> image_size;
  if (auto s = parser.Get("image-size")) {
    image_size = ParseImageSize(*s);
    if (!image_size) return usage_error("--image-size: '" + *s + "' is not WIDTHxHEIGHT");
  }

  calib::PlanarTargetObservations obs;
  auto model = calib::ReadPointPairsFile(*model_file);
  if (!model) return usage_error(model.error().message);
  obs.model_points = std::move(*model);
  for (const auto& f : image_files) {
    auto im = calib::ReadPointPairsFile(f);
    if (!im) return usage_error(im.error().message);
    if (im->size() != obs.model_points.size())
      return usage_error(f + ": " + std::to_string(im->size()) + " points, but the model file " +
                         *model_file + " has " + std::to_string(obs.model_points.size()));
    obs.images.push_back(std::move(*im));
  }

  const auto result = calib::CalibratePlanarTarget(obs, options);
  if (!result) {
    std::fprintf(stderr, "ptzcal target: calibration failed: %s\n", result.error().ToString().c_str());
    const auto code = result.error().code;
    const bool input_problem = code == calib::Errc::kTooFewPoints ||
                               code == calib::Errc::kInvalidArgument ||
                               code == calib::Errc::kNonFinite;
    return input_problem ? kExitUsage : kExitFailure;
  }

  std::string text;
  if (format == "json") {
    text = ToJson(*result, image_files, image_size);
  } else {
    if (!image_size) {
      double max_u = 0.0, max_v = 0.0;
      for (const auto& im : obs.images)
        for (const auto& p : im) {
          max_u = std::max(max_u, p.x());
          max_v = std::max(max_v, p.y());
        }
      image_size = calib::ImageSize{static_cast<int>(std::ceil(max_u)) + 1,
                                    static_cast<int>(std::ceil(max_v)) + 1};
      std::fprintf(stderr,
                   "ptzcal target: no --image-size given; writing the extent of the points, %dx%d\n",
                   image_size->width, image_size->height);
    }
    calib::io::CameraCalibrationExport e;
    e.image_size = *image_size;
    e.intrinsics = result->intrinsics;
    e.distortion = result->distortion;
    e.rms_px = result->rms_px;
    if (result->intrinsics_stddev) {
      const auto& s = *result->intrinsics_stddev;
      e.stddev = calib::io::IntrinsicsStddev{s.fx, s.fy, s.skew, s.cx, s.cy};
    }
    text = format == "opencv-yaml" ? calib::io::ToOpenCvYaml(e) : calib::io::ToRosCameraInfo(e);
  }

  if (auto out = parser.Get("output")) {
    if (auto ok = calib::io::WriteFileAtomic(*out, text); !ok) {
      std::fprintf(stderr, "ptzcal target: %s\n", ok.error().ToString().c_str());
      return kExitFailure;
    }
  } else {
    std::fputs(text.c_str(), stdout);
  }
  return kExitOk;
}

const RegisterCommand kRegisterTarget("target",
                                      "planar-target (Zhang) calibration with distortion models",
                                      RunTarget);

}  // namespace
}  // namespace ptzcal::tools
