// `ptzcal render`: writes a synthetic frame set rendered by calib/vision/frame_renderer.h, a PNG
// per frame with its ground truth JSON beside it, plus angles.csv in the format `ptzcal selfcal
// --angles` reads (docs/vision.md describes every flag and field).
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "calib/io/atomic_file.h"
#include "calib/vision/frame_renderer.h"
#include "tools/ptzcal/command.h"

namespace ptzcal::tools {
namespace {

namespace cv_ = calib::vision;

constexpr const char* kHelp = R"(usage: ptzcal render --output-dir DIR [options]

Renders a synthetic PTZ frame set with exact ground truth: DIR/<prefix>NNN.png and
DIR/<prefix>NNN.json per frame, and DIR/angles.csv (image,pan_deg,tilt_deg,zoom).
Frame 0 is the reference (pan = tilt = roll = 0 unless --angles says otherwise).

  --output-dir DIR        where the set goes (created if missing; required)
  --count N               number of frames (default 9; ignored with --angles)
  --size WxH              image size in pixels (default 640x480)
  --focal-px F            focal length fx = fy in px (default 800)
  --cx PX, --cy PX        principal point (default: the image centre)
  --angles LIST           explicit pan:tilt[:roll] in degrees per frame, frame 0 first,
                          e.g. "0:0,10:5,-8:3:1"
  --max-angle-deg A       without --angles: frames 1.. have pan and tilt uniform in [-A, A]
                          (default 10), drawn from --seed
  --distortion MODEL      none (default), poly, analytic or piecewise (calib/core/distortion.h)
  --coeffs LIST           the model's coefficients, comma separated: poly/analytic k1,k2;
                          piecewise f1,d1,f2 (default: the identity)
  --r2 R                  piecewise only: outer radius, normalised units (default 1)
  --noise SIGMA           Gaussian sensor noise, grey levels (default 0)
  --jpeg Q                JPEG-compress each frame at quality Q in 1..100 before saving (default 0:
                          off; the file is still PNG, holding the decoded JPEG)
  --supersample S         sample points per pixel along each axis, 1..8 (default 2)
  --seed N                scene, angle and noise seed (default 1)
  --panorama FILE         an equirectangular image to use as the scene (default: procedural)
  --panorama-width W      texel density of procedural movers, multiple of 64 (default 4096)
  --movers N              N moving textured discs (radius 4 deg) near the reference view,
                          moving 0.5 deg per frame in random directions (default 0)
  --planes N              N textured 1 m x 1 m planes at 2..5 m in front of the reference view
                          (default 0)
  --centre-offset X,Y,Z   camera centre offset from the rotation axes in the camera's axes,
                          metres (default 0,0,0); with planes this gives parallax
  --prefix P              file name prefix (default "frame_")
)";

int Usage(const std::string& msg) {
  std::fprintf(stderr, "ptzcal render: %s\n", msg.c_str());
  return kExitUsage;
}

bool ParseDouble(std::string_view s, double* out) {
  auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), *out);
  return ec == std::errc() && p == s.data() + s.size() && std::isfinite(*out);
}

bool ParseList(std::string_view s, char sep, std::vector<double>* out) {
  out->clear();
  while (true) {
    const size_t k = std::min(s.find(sep), s.size());
    double v = 0.0;
    if (!ParseDouble(s.substr(0, k), &v)) return false;
    out->push_back(v);
    if (k == s.size()) return true;
    s = s.substr(k + 1);
  }
}

nlohmann::json TruthJson(const cv_::FrameGroundTruth& t, const std::string& image, uint64_t seed,
                         int supersample) {
  nlohmann::json j;
  j["format"] = "ptzcal-render-truth";
  j["version"] = 1;
  j["image"] = image;
  j["frame_index"] = t.frame_index;
  j["width"] = t.image_size.width;
  j["height"] = t.image_size.height;
  j["intrinsics"] = {{"fx", t.intrinsics.fx}, {"fy", t.intrinsics.fy}, {"skew", t.intrinsics.skew},
                     {"cx", t.intrinsics.cx}, {"cy", t.intrinsics.cy}};
  std::vector<double> coeffs(t.distortion.coeffs.begin(),
                             t.distortion.coeffs.begin() + calib::NumDistortionCoeffs(t.distortion.model));
  j["distortion"] = {{"model", std::string(calib::ToString(t.distortion.model))}, {"coeffs", coeffs},
                     {"r2", t.distortion.r2}};
  j["pan_deg"] = t.angles.pan_deg;
  j["tilt_deg"] = t.angles.tilt_deg;
  j["roll_deg"] = t.angles.roll_deg;
  nlohmann::json r = nlohmann::json::array();
  for (int i = 0; i < 3; ++i) r.push_back({t.ref_from_cam(i, 0), t.ref_from_cam(i, 1), t.ref_from_cam(i, 2)});
  j["ref_from_cam"] = r;
  j["centre_offset_m"] = {t.centre_offset_m.x(), t.centre_offset_m.y(), t.centre_offset_m.z()};
  j["centre_in_ref_m"] = {t.centre_in_ref_m.x(), t.centre_in_ref_m.y(), t.centre_in_ref_m.z()};
  j["noise_sigma"] = t.noise_sigma;
  j["jpeg_quality"] = t.jpeg_quality;
  j["supersample"] = supersample;
  j["seed"] = seed;
  j["mover_fraction"] = t.mover_fraction;
  j["plane_fraction"] = t.plane_fraction;
  return j;
}

int Run(std::span<const std::string> args) {
  ArgParser ap({"help"}, {"output-dir", "count", "size", "focal-px", "cx", "cy", "angles", "max-angle-deg",
                          "distortion", "coeffs", "r2", "noise", "jpeg", "supersample", "seed", "panorama",
                          "panorama-width", "movers", "planes", "centre-offset", "prefix"});
  if (auto err = ap.Parse(args)) return Usage(*err + " (see ptzcal render --help)");
  if (ap.Has("help")) {
    std::fputs(kHelp, stdout);
    return kExitOk;
  }
  if (!ap.Positionals().empty()) return Usage("unexpected argument '" + ap.Positionals()[0] + "'");
  const auto dir = ap.Get("output-dir");
  if (!dir) return Usage("--output-dir DIR is required (see ptzcal render --help)");

  long n = 0;
  uint64_t seed = 1;
  if (ap.Has("seed")) {
    if (auto e = ap.GetInt("seed", &n)) return Usage(*e);
    if (n < 0) return Usage("--seed must be >= 0");
    seed = static_cast<uint64_t>(n);
  }
  int count = 9;
  if (ap.Has("count")) {
    if (auto e = ap.GetInt("count", &n)) return Usage(*e);
    if (n < 1 || n > 10000) return Usage("--count must be in [1, 10000]");
    count = static_cast<int>(n);
  }
  calib::ImageSize size{640, 480};
  if (auto s = ap.Get("size")) {
    std::vector<double> wh;
    if (!ParseList(*s, 'x', &wh) || wh.size() != 2 || wh[0] != std::floor(wh[0]) || wh[1] != std::floor(wh[1]) ||
        wh[0] < 8 || wh[1] < 8 || wh[0] > 8192 || wh[1] > 8192)
      return Usage("--size: '" + *s + "' is not WIDTHxHEIGHT with sides in [8, 8192]");
    size = {static_cast<int>(wh[0]), static_cast<int>(wh[1])};
  }
  double focal = 800.0, cx = 0.5 * size.width, cy = 0.5 * size.height;
  if (auto e = ap.GetDouble("focal-px", &focal)) return Usage(*e);
  if (auto e = ap.GetDouble("cx", &cx)) return Usage(*e);
  if (auto e = ap.GetDouble("cy", &cy)) return Usage(*e);
  if (!(focal > 0.0)) return Usage("--focal-px must be positive");

  std::vector<calib::PanTiltRoll> angles;
  if (auto a = ap.Get("angles")) {
    std::string_view rest = *a;
    while (!rest.empty()) {
      const size_t comma = std::min(rest.find(','), rest.size());
      std::vector<double> v;
      if (!ParseList(rest.substr(0, comma), ':', &v) || v.size() < 2 || v.size() > 3)
        return Usage("--angles: '" + std::string(rest.substr(0, comma)) + "' is not pan:tilt[:roll]");
      angles.push_back({v[0], v[1], v.size() == 3 ? v[2] : 0.0});
      rest = comma < rest.size() ? rest.substr(comma + 1) : std::string_view();
    }
    if (angles.empty()) return Usage("--angles is empty");
  } else {
    double max_angle = 10.0;
    if (auto e = ap.GetDouble("max-angle-deg", &max_angle)) return Usage(*e);
    if (!(max_angle >= 0.0 && max_angle <= 89.0)) return Usage("--max-angle-deg must be in [0, 89]");
    std::mt19937_64 rng(seed * 7919 + 17);
    std::uniform_real_distribution<double> u(-max_angle, max_angle);
    angles.push_back({0.0, 0.0, 0.0});
    for (int i = 1; i < count; ++i) {
      const double pan = u(rng);
      const double tilt = u(rng);
      angles.push_back({pan, tilt, 0.0});
    }
  }

  calib::Distortion dist;
  if (auto m = ap.Get("distortion")) {
    auto model = calib::ParseDistortionModel(*m);
    if (!model) return Usage("--distortion: '" + *m + "' (none, poly, analytic or piecewise)");
    dist = calib::Distortion::Identity(*model);
  }
  if (auto r2 = ap.Get("r2")) {
    if (dist.model != calib::DistortionModel::kPiecewise) return Usage("--r2 is for --distortion piecewise");
    if (auto e = ap.GetDouble("r2", &dist.r2)) return Usage(*e);
  }
  if (auto c = ap.Get("coeffs")) {
    std::vector<double> v;
    if (!ParseList(*c, ',', &v) || static_cast<int>(v.size()) != calib::NumDistortionCoeffs(dist.model))
      return Usage("--coeffs: expected " + std::to_string(calib::NumDistortionCoeffs(dist.model)) +
                   " numbers for model " + std::string(calib::ToString(dist.model)));
    for (size_t i = 0; i < v.size(); ++i) dist.coeffs[i] = v[i];
  }

  cv_::FrameSpec base;
  base.image_size = size;
  base.intrinsics = calib::Intrinsics::SquarePixels(focal, cx, cy);
  base.distortion = dist;
  base.noise_seed = seed;
  if (auto e = ap.GetDouble("noise", &base.noise_sigma)) return Usage(*e);
  if (ap.Has("jpeg")) {
    if (auto e = ap.GetInt("jpeg", &n)) return Usage(*e);
    base.jpeg_quality = static_cast<int>(n);
  }
  if (ap.Has("supersample")) {
    if (auto e = ap.GetInt("supersample", &n)) return Usage(*e);
    base.supersample = static_cast<int>(n);
  }
  if (auto c = ap.Get("centre-offset")) {
    std::vector<double> v;
    if (!ParseList(*c, ',', &v) || v.size() != 3) return Usage("--centre-offset: expected X,Y,Z in metres");
    base.centre_offset_m = {v[0], v[1], v[2]};
  }

  cv_::SceneOptions so;
  so.seed = seed;
  if (auto p = ap.Get("panorama")) {
    so.panorama = cv::imread(*p, cv::IMREAD_GRAYSCALE);
    if (so.panorama.empty()) {
      std::fprintf(stderr, "ptzcal render: cannot read panorama image '%s'\n", p->c_str());
      return kExitFailure;
    }
  }
  if (ap.Has("panorama-width")) {
    if (auto e = ap.GetInt("panorama-width", &n)) return Usage(*e);
    so.panorama_width = static_cast<int>(n);
  }
  std::mt19937_64 scene_rng(seed * 104729 + 3);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const double half_fov_x = std::atan(0.5 * size.width / focal);
  const double half_fov_y = std::atan(0.5 * size.height / focal);
  if (ap.Has("movers")) {
    if (auto e = ap.GetInt("movers", &n)) return Usage(*e);
    if (n < 0 || n > 100) return Usage("--movers must be in [0, 100]");
    for (long i = 0; i < n; ++i) {
      cv_::MovingObject m;
      const double az = (2.0 * u01(scene_rng) - 1.0) * half_fov_x;
      const double el = (2.0 * u01(scene_rng) - 1.0) * half_fov_y;
      m.direction = Eigen::Vector3d(std::tan(az), std::tan(el), 1.0);
      const double heading = 2.0 * 3.141592653589793 * u01(scene_rng);
      m.angular_velocity_rad = calib::DegToRad(0.5) * Eigen::Vector3d(-std::sin(heading), std::cos(heading), 0.0);
      m.radius_rad = calib::DegToRad(4.0);
      m.texture_seed = seed + 1000 + static_cast<uint64_t>(i);
      so.movers.push_back(m);
    }
  }
  if (ap.Has("planes")) {
    if (auto e = ap.GetInt("planes", &n)) return Usage(*e);
    if (n < 0 || n > 100) return Usage("--planes must be in [0, 100]");
    for (long i = 0; i < n; ++i) {
      cv_::TexturedPlane p;
      const double depth = 2.0 + 3.0 * u01(scene_rng);
      const double az = (2.0 * u01(scene_rng) - 1.0) * half_fov_x;
      const double el = (2.0 * u01(scene_rng) - 1.0) * half_fov_y;
      p.centre_m = depth * Eigen::Vector3d(std::tan(az), std::tan(el), 1.0);
      p.half_width_m = 0.5;
      p.half_height_m = 0.5;
      p.texture_seed = seed + 2000 + static_cast<uint64_t>(i);
      so.planes.push_back(p);
    }
  }
  const std::string prefix = ap.Get("prefix").value_or("frame_");
  if (prefix.find('/') != std::string::npos) return Usage("--prefix must not contain '/'");

  auto renderer = cv_::FrameRenderer::Create(so);
  if (!renderer) return Usage(renderer.error().ToString());
  std::error_code ec;
  std::filesystem::create_directories(*dir, ec);
  if (ec) {
    std::fprintf(stderr, "ptzcal render: cannot create '%s': %s\n", dir->c_str(), ec.message().c_str());
    return kExitFailure;
  }
  std::string csv = "image,pan_deg,tilt_deg,zoom\n";
  for (size_t i = 0; i < angles.size(); ++i) {
    cv_::FrameSpec spec = base;
    spec.frame_index = static_cast<int>(i);
    spec.angles = angles[i];
    auto frame = renderer->Render(spec);
    if (!frame) {
      std::fprintf(stderr, "ptzcal render: frame %zu: %s\n", i, frame.error().ToString().c_str());
      return frame.error().code == calib::Errc::kInvalidArgument ? kExitUsage : kExitFailure;
    }
    char name[64];
    std::snprintf(name, sizeof(name), "%03zu", i);
    const std::string stem = prefix + name;
    std::vector<uint8_t> png;
    if (!cv::imencode(".png", frame->grey, png)) {
      std::fprintf(stderr, "ptzcal render: PNG encoding failed\n");
      return kExitFailure;
    }
    const std::string base_path = (std::filesystem::path(*dir) / stem).string();
    auto w = calib::io::WriteFileAtomic(base_path + ".png",
                                        std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
    if (w) w = calib::io::WriteFileAtomic(base_path + ".json",
                                          TruthJson(frame->truth, stem + ".png", seed, spec.supersample).dump(2) + "\n");
    if (!w) {
      std::fprintf(stderr, "ptzcal render: %s\n", w.error().ToString().c_str());
      return kExitFailure;
    }
    char row[160];
    std::snprintf(row, sizeof(row), ",%.17g,%.17g,\n", angles[i].pan_deg, angles[i].tilt_deg);
    csv += stem + ".png" + row;
  }
  if (auto w = calib::io::WriteFileAtomic((std::filesystem::path(*dir) / "angles.csv").string(), csv); !w) {
    std::fprintf(stderr, "ptzcal render: %s\n", w.error().ToString().c_str());
    return kExitFailure;
  }
  return kExitOk;
}

const RegisterCommand kRegister("render", "render a synthetic PTZ frame set with its ground truth", Run);

}  // namespace
}  // namespace ptzcal::tools
