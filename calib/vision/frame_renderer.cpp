#include "calib/vision/frame_renderer.h"

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "calib/vision/render_math.h"
#include "calib/vision/undistort.h"

namespace ptzcal::calib::vision {
namespace {

// A band of rows rendered on a thread of its own is at least this tall.
constexpr int kMinBandRows = 32;

constexpr double kPi = std::numbers::pi;

uint64_t MixSeed(uint64_t a, uint64_t b) {
  // splitmix64 of a combination, so nearby seeds give unrelated streams.
  uint64_t z = a * 0x9E3779B97F4A7C15ULL + b + 0x632BE59BD9B4E019ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  z ^= z >> 31;
  return z == 0 ? 1 : z;
}

// Level 0 is the texture; each next level is an area average of the previous one at half the
// size. INTER_AREA keeps the corner convention exact for any size (pixel i of a level covers
// [i * s, (i + 1) * s) of the level below), unlike pyrDown, whose 5-tap kernel is centred on
// even pixels and would shift each level by a quarter of its pixel.
FrameRenderer::Pyramid BuildPyramid(const cv::Mat& texture_8u, bool wrap_x) {
  FrameRenderer::Pyramid p;
  p.wrap_x = wrap_x;
  cv::Mat level;
  texture_8u.convertTo(level, CV_32F);
  p.levels.push_back(level);
  while (p.levels.back().cols >= 16 && p.levels.back().rows >= 16) {
    const cv::Mat& prev = p.levels.back();
    cv::Mat next;
    cv::resize(prev, next, cv::Size((prev.cols + 1) / 2, (prev.rows + 1) / 2), 0, 0, cv::INTER_AREA);
    p.levels.push_back(next);
  }
  return p;
}

// Bilinear sample of one level at (x, y), given in level-0 corner coordinates.
float SampleLevel(const FrameRenderer::Pyramid& p, int l, double x, double y) {
  const cv::Mat& m = p.levels[static_cast<size_t>(l)];
  const cv::Mat& m0 = p.levels[0];
  // Level l is exactly 2^-l of level 0 unless an odd size was rounded up on the way.
  const double sx = m.cols << l == m0.cols ? render_math::Exp2Int(-l) : static_cast<double>(m.cols) / m0.cols;
  const double sy = m.rows << l == m0.rows ? render_math::Exp2Int(-l) : static_cast<double>(m.rows) / m0.rows;
  const double xs = x * sx - 0.5;
  const double ys = y * sy - 0.5;
  const double fx0 = std::floor(xs);
  const double fy0 = std::floor(ys);
  const double ax = xs - fx0;
  const double ay = ys - fy0;
  int x0 = static_cast<int>(fx0);
  int x1 = x0 + 1;
  int y0 = std::clamp(static_cast<int>(fy0), 0, m.rows - 1);
  int y1 = std::clamp(static_cast<int>(fy0) + 1, 0, m.rows - 1);
  if (p.wrap_x) {
    x0 = ((x0 % m.cols) + m.cols) % m.cols;
    x1 = ((x1 % m.cols) + m.cols) % m.cols;
  } else {
    x0 = std::clamp(x0, 0, m.cols - 1);
    x1 = std::clamp(x1, 0, m.cols - 1);
  }
  const float* r0 = m.ptr<float>(y0);
  const float* r1 = m.ptr<float>(y1);
  const double top = (1.0 - ax) * r0[x0] + ax * r0[x1];
  const double bottom = (1.0 - ax) * r1[x0] + ax * r1[x1];
  return static_cast<float>((1.0 - ay) * top + ay * bottom);
}

// Trilinear: the level whose texel matches the footprint of the sample point (in level-0 texels).
float SampleFootprint(const FrameRenderer::Pyramid& p, double x, double y, double footprint) {
  if (!(footprint > 1.0)) return SampleLevel(p, 0, x, y);
  const int last = static_cast<int>(p.levels.size()) - 1;
  const double lod = std::min(render_math::Log2(footprint), static_cast<double>(last));
  const int l0 = static_cast<int>(std::floor(lod));
  const double t = lod - l0;
  const float a = SampleLevel(p, l0, x, y);
  if (l0 >= last || t <= 0.0) return a;
  const float b = SampleLevel(p, l0 + 1, x, y);
  return static_cast<float>((1.0 - t) * a + t * b);
}

// Panorama coordinates of n rays (need not be unit). Latitude asin(y / |d|) as
// atan2(y, |(x, z)|): the same angle, and better conditioned near the poles. A loop of its own,
// free of branches, so that it vectorises.
PTZCAL_RENDER_ROW_LOOP void PanoramaCoords(size_t n, const double* dx, const double* dy, const double* dz,
                                           double width, double height, double* x, double* y) {
  const double x_scale = width / (2.0 * kPi);
  const double y_scale = height / kPi;
  for (size_t i = 0; i < n; ++i) {
    const double lon = render_math::Atan2(dx[i], dz[i]);
    const double lat = render_math::Atan2(dy[i], std::sqrt(dx[i] * dx[i] + dz[i] * dz[i]));
    x[i] = (lon + kPi) * x_scale;
    y[i] = (lat + 0.5 * kPi) * y_scale;
  }
}

// Where a ray from `origin` meets the plane, in texture coordinates; nullopt when it never does
// (parallel or behind). `inside` tells whether the hit is within the rectangle.
struct PlaneHit {
  double t, tx, ty;
  bool inside;
};
std::optional<PlaneHit> IntersectPlane(const FrameRenderer::PlaneData& pd, const Eigen::Vector3d& origin,
                                       const Eigen::Vector3d& d) {
  const double denom = pd.normal.dot(d);
  if (std::abs(denom) < 1e-12) return std::nullopt;
  const double t = pd.normal.dot(pd.plane.centre_m - origin) / denom;
  if (!(t > 1e-9)) return std::nullopt;
  const Eigen::Vector3d rel = origin + t * d - pd.plane.centre_m;
  const double a = rel.dot(pd.plane.axis_u) / pd.plane.half_width_m;
  const double b = rel.dot(pd.plane.axis_v) / pd.plane.half_height_m;
  const cv::Mat& tex = pd.texture.levels[0];
  return PlaneHit{t, 0.5 * (a + 1.0) * tex.cols, 0.5 * (b + 1.0) * tex.rows,
                  std::abs(a) <= 1.0 && std::abs(b) <= 1.0};
}

struct MoverFrame {
  const FrameRenderer::MoverData* data;
  Eigen::Vector3d centre, e1, e2;
  double cos_radius, sin_radius;
};

void MoverCoords(const MoverFrame& m, const Eigen::Vector3d& d_unit, double* x, double* y) {
  const cv::Mat& tex = m.data->texture.levels[0];
  *x = 0.5 * (d_unit.dot(m.e1) / m.sin_radius + 1.0) * tex.cols;
  *y = 0.5 * (d_unit.dot(m.e2) / m.sin_radius + 1.0) * tex.rows;
}

double Footprint(double x, double y, double xr, double yr, double xd, double yd, double wrap_w) {
  double dxr = xr - x;
  double dxd = xd - x;
  if (wrap_w > 0.0) {
    if (dxr > 0.5 * wrap_w) dxr -= wrap_w;
    if (dxr < -0.5 * wrap_w) dxr += wrap_w;
    if (dxd > 0.5 * wrap_w) dxd -= wrap_w;
    if (dxd < -0.5 * wrap_w) dxd += wrap_w;
  }
  // Neither neighbour is far enough to need hypot's overflow care.
  const double dyr = yr - y, dyd = yd - y;
  return std::sqrt(std::max(dxr * dxr + dyr * dyr, dxd * dxd + dyd * dyd));
}

// Footprint(..., wrap_w) of the panorama at the n sample points of a row (a: this row, one more
// point than n; b: the row below), the same arithmetic as a loop without branches.
void PanoramaFootprints(size_t n, const double* xa, const double* ya, const double* xb, const double* yb,
                        double wrap_w, double* footprint) {
  for (size_t i = 0; i < n; ++i) {
    double dxr = xa[i + 1] - xa[i];
    double dxd = xb[i] - xa[i];
    dxr = dxr > 0.5 * wrap_w ? dxr - wrap_w : dxr;
    dxr = dxr < -0.5 * wrap_w ? dxr + wrap_w : dxr;
    dxd = dxd > 0.5 * wrap_w ? dxd - wrap_w : dxd;
    dxd = dxd < -0.5 * wrap_w ? dxd + wrap_w : dxd;
    const double dyr = ya[i + 1] - ya[i], dyd = yb[i] - ya[i];
    footprint[i] = std::sqrt(std::max(dxr * dxr + dyr * dyr, dxd * dxd + dyd * dyd));
  }
}

Result<cv::Mat> ToGrey8(const cv::Mat& in, const std::string& what) {
  if (in.depth() != CV_8U || (in.channels() != 1 && in.channels() != 3))
    return MakeError(Errc::kInvalidArgument, what + " must be an 8-bit grey or BGR image");
  if (in.cols < 8 || in.rows < 8) return MakeError(Errc::kInvalidArgument, what + " is too small");
  cv::Mat grey;
  if (in.channels() == 3) cv::cvtColor(in, grey, cv::COLOR_BGR2GRAY);
  else grey = in.clone();
  return grey;
}

bool IsOrthonormal(const Eigen::Vector3d& u, const Eigen::Vector3d& v) {
  return std::abs(u.norm() - 1.0) < 1e-9 && std::abs(v.norm() - 1.0) < 1e-9 &&
         std::abs(u.dot(v)) < 1e-9;
}

// The footprint at which the procedural sky is read for one sample point. Its texels are made on demand, so the level is chosen
// from the pixel's footprint rather than the sample's, with texels of 0.7 to 1.4 pixels on the finer
// of the two levels blended: about one texel per pixel, not four per pixel as for supersample 2,
// keeps a new view cheap (a mock frame is rendered while the daemon waits for it), while the
// s x s samples of a pixel still spread over it.
double SkyFootprint(double sample_footprint, int supersample) {
  return sample_footprint * supersample * std::numbers::sqrt2;
}

}  // namespace

size_t FrameRenderer::SkyCacheBytes() const { return sky_ ? sky_->CachedBytes() : 0; }

Eigen::Matrix3d InfiniteHomography(const FrameGroundTruth& a, const FrameGroundTruth& b) {
  return b.intrinsics.K() * b.ref_from_cam.transpose() * a.ref_from_cam * a.intrinsics.K().inverse();
}

namespace {

// Doubles (or resizes) a noise field with bicubic interpolation; with wrap_x and an exact
// doubling, the field stays periodic in x.
cv::Mat UpsampleNoise(const cv::Mat& field, const cv::Size& size, bool wrap_x) {
  cv::Mat out;
  if (wrap_x && size.width == 2 * field.cols) {
    constexpr int kPad = 3;
    cv::Mat padded;
    cv::copyMakeBorder(field, padded, 0, 0, kPad, kPad, cv::BORDER_WRAP);
    cv::Mat big;
    cv::resize(padded, big, cv::Size(2 * padded.cols, size.height), 0, 0, cv::INTER_CUBIC);
    out = big(cv::Rect(2 * kPad, 0, size.width, size.height)).clone();
  } else {
    cv::resize(field, out, size, 0, 0, cv::INTER_CUBIC);
  }
  return out;
}

// Sum of octaves of band-limited noise from the coarsest level (about 4 texels) up to the
// finest `finest_cell` texels, built coarse to fine: each level is the previous one upsampled
// plus fresh white noise, so every octave costs one resize of its own size.
cv::Mat OctaveNoise(int width, int height, int coarsest_levels_from_top, int skip_finest, cv::RNG& rng,
                    bool wrap_x) {
  std::vector<cv::Size> sizes{cv::Size(width, height)};
  while (sizes.back().width >= 8 && sizes.back().height >= 8 &&
         static_cast<int>(sizes.size()) <= coarsest_levels_from_top)
    sizes.push_back(cv::Size((sizes.back().width + 1) / 2, (sizes.back().height + 1) / 2));
  cv::Mat acc;
  for (int l = static_cast<int>(sizes.size()) - 1; l >= 0; --l) {
    const cv::Size& sz = sizes[static_cast<size_t>(l)];
    if (acc.empty()) acc = cv::Mat(sz, CV_32F, cv::Scalar(0.0));
    else acc = UpsampleNoise(acc, sz, wrap_x);
    if (l < skip_finest) continue;
    cv::Mat noise(sz, CV_32F);
    rng.fill(noise, cv::RNG::NORMAL, 0.0, 1.0);
    acc += noise;
  }
  return acc;
}

}  // namespace

cv::Mat MakeProceduralTexture(int width, int height, uint64_t seed, bool wrap_x) {
  cv::RNG rng(MixSeed(seed, 0x7E47));
  // Coarse structure: all octaves but the two finest, normalised to mean 128, sd 40.
  cv::Mat coarse = OctaveNoise(width, height, 30, 2, rng, wrap_x);
  cv::Scalar mean, stddev;
  cv::meanStdDev(coarse, mean, stddev);
  const double gain = 40.0 / std::max(stddev[0], 1e-9);
  cv::Mat tex;
  coarse.convertTo(tex, CV_8U, gain, 128.0 - gain * mean[0]);

  // Blobs, bars and edges: sharp, well localised structure at scales from a few texels up.
  const int num_shapes = std::max(20, width * height / 5000);
  const double max_size = std::max(4.0, std::min(width, height) / 40.0);
  for (int i = 0; i < num_shapes; ++i) {
    const int kind = rng.uniform(0, 3);
    const double size = std::exp(rng.uniform(std::log(2.5), std::log(max_size)));
    const int margin = static_cast<int>(size) + 2;
    if (width <= 2 * margin || height <= 2 * margin) continue;
    const cv::Point centre(rng.uniform(margin, width - margin), rng.uniform(margin, height - margin));
    const cv::Scalar grey(rng.uniform(0, 256));
    if (kind == 0) {
      cv::ellipse(tex, centre,
                  cv::Size(static_cast<int>(size), std::max(1, static_cast<int>(size * rng.uniform(0.3, 1.0)))),
                  rng.uniform(0.0, 180.0), 0.0, 360.0, grey, cv::FILLED, cv::LINE_AA);
    } else if (kind == 1) {
      const cv::RotatedRect rect(centre,
                                 cv::Size2f(static_cast<float>(size * 2.0), static_cast<float>(size * rng.uniform(0.3, 1.5))),
                                 static_cast<float>(rng.uniform(0.0, 180.0)));
      cv::Point2f pts[4];
      rect.points(pts);
      std::vector<cv::Point> poly;
      for (const cv::Point2f& p : pts)
        poly.emplace_back(static_cast<int>(std::lround(p.x)), static_cast<int>(std::lround(p.y)));
      cv::fillConvexPoly(tex, poly, grey, cv::LINE_AA);
    } else {
      const double ang = rng.uniform(0.0, kPi);
      const cv::Point d(static_cast<int>(size * std::cos(ang)), static_cast<int>(size * std::sin(ang)));
      cv::line(tex, centre - d, centre + d, grey, rng.uniform(1, 3), cv::LINE_AA);
    }
  }

  // Fine texture over everything, shapes included, so that no region is flat.
  cv::Mat fine = OctaveNoise(width, height, 3, 1, rng, wrap_x);
  cv::Mat out;
  tex.convertTo(out, CV_32F);
  out += 14.0 * fine;
  out.convertTo(tex, CV_8U);
  return tex;
}

Result<FrameRenderer> FrameRenderer::Create(const SceneOptions& options) {
  FrameRenderer r;
  if (!options.panorama.empty()) {
    auto grey = ToGrey8(options.panorama, "panorama");
    if (!grey) return std::unexpected(grey.error());
    r.panorama_ = BuildPyramid(*grey, true);
  } else {
    if (options.panorama_width < 256 || options.panorama_width > 16384 || options.panorama_width % 64 != 0)
      return MakeError(Errc::kInvalidArgument, "panorama_width must be a multiple of 64 in [256, 16384]");
    r.nominal_panorama_width_ = options.panorama_width;
    if (options.stored_procedural_panorama) {
      r.panorama_ = BuildPyramid(
          MakeProceduralTexture(options.panorama_width, options.panorama_width / 2, options.seed, true), true);
    } else {
      r.sky_ = std::make_shared<const ProceduralSky>(options.seed, options.sky_cache_bytes);
    }
  }
  if (options.flat_sky.enabled) {
    const FlatSky& fs = options.flat_sky;
    if (!std::isfinite(fs.horizon_elevation_deg) || !std::isfinite(fs.grey_at_horizon) || !std::isfinite(fs.grey_at_zenith))
      return MakeError(Errc::kNonFinite, "flat sky: non-finite value");
    if (!(fs.horizon_elevation_deg > -90.0 && fs.horizon_elevation_deg < 90.0))
      return MakeError(Errc::kInvalidArgument, "flat sky: horizon_elevation_deg must be in (-90, 90)");
  }
  r.flat_sky_ = options.flat_sky;
  for (size_t i = 0; i < options.planes.size(); ++i) {
    const TexturedPlane& p = options.planes[i];
    const std::string name = "plane " + std::to_string(i);
    if (!p.centre_m.allFinite() || !p.axis_u.allFinite() || !p.axis_v.allFinite() ||
        !std::isfinite(p.half_width_m) || !std::isfinite(p.half_height_m))
      return MakeError(Errc::kNonFinite, name + ": non-finite geometry");
    if (!IsOrthonormal(p.axis_u, p.axis_v))
      return MakeError(Errc::kInvalidArgument, name + ": axis_u and axis_v must be orthonormal");
    if (p.half_width_m <= 0.0 || p.half_height_m <= 0.0)
      return MakeError(Errc::kInvalidArgument, name + ": half sizes must be positive");
    cv::Mat tex;
    if (p.texture.empty()) {
      if (p.texture_size < 32 || p.texture_size > 4096)
        return MakeError(Errc::kInvalidArgument, name + ": texture_size must be in [32, 4096]");
      tex = MakeProceduralTexture(p.texture_size, p.texture_size, MixSeed(p.texture_seed, i), false);
    } else {
      auto grey = ToGrey8(p.texture, name + " texture");
      if (!grey) return std::unexpected(grey.error());
      tex = *grey;
    }
    r.planes_.push_back({p, p.axis_u.cross(p.axis_v), BuildPyramid(tex, false)});
  }
  for (size_t i = 0; i < options.movers.size(); ++i) {
    const MovingObject& m = options.movers[i];
    const std::string name = "mover " + std::to_string(i);
    if (!m.direction.allFinite() || !m.angular_velocity_rad.allFinite() || !std::isfinite(m.radius_rad))
      return MakeError(Errc::kNonFinite, name + ": non-finite geometry");
    if (m.direction.norm() < 1e-12) return MakeError(Errc::kInvalidArgument, name + ": zero direction");
    if (!(m.radius_rad > 0.0 && m.radius_rad < 0.5 * kPi))
      return MakeError(Errc::kInvalidArgument, name + ": radius_rad must be in (0, pi/2)");
    cv::Mat tex;
    if (m.texture.empty()) {
      // As many texels across as the panorama has over the same angle, so that a mover carries
      // as much detail per pixel as the background it hides (no more features, no fewer).
      const double texels_per_rad = r.PanoramaWidth() / (2.0 * kPi);
      const int side = std::clamp(static_cast<int>(std::lround(2.0 * std::sin(m.radius_rad) * texels_per_rad)), 32, 4096);
      tex = MakeProceduralTexture(side, side, MixSeed(m.texture_seed, 1000 + i), false);
    } else {
      auto grey = ToGrey8(m.texture, name + " texture");
      if (!grey) return std::unexpected(grey.error());
      tex = *grey;
    }
    MoverData md;
    md.mover = m;
    md.direction = m.direction.normalized();
    const Eigen::Vector3d helper =
        std::abs(md.direction.y()) < 0.9 ? Eigen::Vector3d::UnitY() : Eigen::Vector3d::UnitX();
    md.axis_e1 = helper.cross(md.direction).normalized();
    md.axis_e2 = md.direction.cross(md.axis_e1);
    md.texture = BuildPyramid(tex, false);
    r.movers_.push_back(std::move(md));
  }
  return r;
}

Result<RenderedFrame> FrameRenderer::Render(const FrameSpec& spec) const {
  const ImageSize& size = spec.image_size;
  if (size.width < 8 || size.height < 8 || size.width > 8192 || size.height > 8192)
    return MakeError(Errc::kInvalidArgument, "image size must be in [8, 8192] on each side");
  if (spec.supersample < 1 || spec.supersample > 8)
    return MakeError(Errc::kInvalidArgument, "supersample must be in 1..8");
  if (spec.threads < 0 || spec.threads > 256) return MakeError(Errc::kInvalidArgument, "threads must be in 0..256");
  const Intrinsics& k = spec.intrinsics;
  if (!k.IsFinite() || !spec.centre_offset_m.allFinite() || !std::isfinite(spec.noise_sigma) ||
      !std::isfinite(spec.angles.pan_deg) || !std::isfinite(spec.angles.tilt_deg) ||
      !std::isfinite(spec.angles.roll_deg))
    return MakeError(Errc::kNonFinite, "frame spec has a non-finite value");
  if (k.fx <= 0.0 || k.fy <= 0.0) return MakeError(Errc::kInvalidArgument, "fx and fy must be positive");
  if (spec.noise_sigma < 0.0) return MakeError(Errc::kInvalidArgument, "noise_sigma must be >= 0");
  if (spec.jpeg_quality < 0 || spec.jpeg_quality > 100)
    return MakeError(Errc::kInvalidArgument, "jpeg_quality must be in 0..100");
  if (!std::isfinite(spec.exposure_ev) || !std::isfinite(spec.vignetting))
    return MakeError(Errc::kNonFinite, "frame spec has a non-finite value");
  if (std::abs(spec.exposure_ev) > 10.0) return MakeError(Errc::kInvalidArgument, "exposure_ev must be in [-10, 10]");
  if (!(spec.vignetting >= 0.0 && spec.vignetting < 1.0))
    return MakeError(Errc::kInvalidArgument, "vignetting must be in [0, 1)");

  const int s = spec.supersample;
  const Eigen::Matrix3d ref_from_cam = OrientationFromPanTiltRollDeg(spec.angles);
  const Eigen::Vector3d origin = ref_from_cam * spec.centre_offset_m;
  std::optional<RadialScaleTable> undistorter;
  if (spec.distortion.model != DistortionModel::kNone) {
    // The extra row and column of sample points used for footprints lie within one pixel outside.
    auto u = RadialUndistorter::Create(spec.distortion, MaxNormalizedRadius(k, size, 2.0));
    if (!u) return std::unexpected(u.error());
    auto table = RadialScaleTable::Create(*u);
    if (!table) return std::unexpected(table.error());
    undistorter = std::move(*table);
  }

  std::vector<MoverFrame> movers;
  for (const MoverData& md : movers_) {
    const Eigen::Vector3d w = md.mover.angular_velocity_rad * spec.frame_index;
    const double angle = w.norm();
    const Eigen::Matrix3d rot = angle > 0.0 ? Eigen::AngleAxisd(angle, w / angle).toRotationMatrix()
                                            : Eigen::Matrix3d::Identity();
    movers.push_back({&md, rot * md.direction, rot * md.axis_e1, rot * md.axis_e2,
                      std::cos(md.mover.radius_rad), std::sin(md.mover.radius_rad)});
  }

  const int sw = size.width * s;
  const int sh = size.height * s;
  const double pano_w = sky_ ? ProceduralSky::FinestWidth() : panorama_.levels[0].cols;
  const double pano_h = sky_ ? 0.5 * ProceduralSky::FinestWidth() : panorama_.levels[0].rows;

  // Rays of one row of sample points, one more than the row, for footprints; unit vectors, as
  // three arrays so that the loops over them vectorise.
  struct Rays {
    std::vector<double> x, y, z;
    Eigen::Vector3d operator[](size_t i) const { return {x[i], y[i], z[i]}; }
  };
  auto compute_row = [&](int j, Rays* rays) -> Result<void> {
    const size_t n = static_cast<size_t>(sw) + 1;
    rays->x.resize(n);
    rays->y.resize(n);
    rays->z.resize(n);
    double* rx = rays->x.data();
    double* ry = rays->y.data();
    double* rz = rays->z.data();
    const double v = (j + 0.5) / s;
    const double yd = (v - k.cy) / k.fy;
    const double x_offset = k.cx + k.skew * yd;
    const double inv_fx = 1.0 / k.fx;
    const double inv_s = 1.0 / s;
    // Normalised image coordinates first (undistorted where there is distortion), then the
    // rotation and the normalisation in one loop without branches.
    for (size_t i = 0; i < n; ++i) {
      const double u = (static_cast<double>(i) + 0.5) * inv_s;
      rx[i] = (u - x_offset) * inv_fx;
      ry[i] = yd;
    }
    if (undistorter) {
      // xd is linear along the row, so the distorted radius is largest at one of its ends: one
      // range check for the row.
      const double rd_ends = std::max(std::sqrt(rx[0] * rx[0] + yd * yd), std::sqrt(rx[n - 1] * rx[n - 1] + yd * yd));
      if (auto in_range = undistorter->Scale(rd_ends); !in_range) return std::unexpected(in_range.error());
      for (size_t i = 0; i < n; ++i) {
        const double xd = rx[i];
        const double scale = undistorter->ScaleInRange(std::sqrt(xd * xd + yd * yd));
        rx[i] = xd * scale;
        ry[i] = yd * scale;
      }
    }
    const Eigen::Matrix3d& m = ref_from_cam;
    for (size_t i = 0; i < n; ++i) {
      const double x = rx[i], y = ry[i];
      const double dx = m(0, 0) * x + m(0, 1) * y + m(0, 2);
      const double dy = m(1, 0) * x + m(1, 1) * y + m(1, 2);
      const double dz = m(2, 0) * x + m(2, 1) * y + m(2, 2);
      const double inv_norm = 1.0 / std::sqrt(dx * dx + dy * dy + dz * dz);
      rx[i] = dx * inv_norm;
      ry[i] = dy * inv_norm;
      rz[i] = dz * inv_norm;
    }
    return {};
  };

  // The sample points of the pixel row being made (s rows), box-filtered into the pixel row as
  // soon as its last sample row is done: a few kB instead of a full frame of sample points.
  RenderedFrame frame;
  cv::Mat radiance(size.height, size.width, CV_32F);
  frame.mover_mask = cv::Mat(size.height, size.width, CV_8U, cv::Scalar(0));
  const double inv = 1.0 / (s * s);
  const bool any_movers = !movers.empty();  // else no sample is of kind 2 and the mask stays 0
  auto filter_pixel_row = [&](int r, const cv::Mat& samples, const cv::Mat& kind) {
    float* out = radiance.ptr<float>(r);
    uint8_t* mask = frame.mover_mask.ptr<uint8_t>(r);
    if (!any_movers) {
      for (int c = 0; c < size.width; ++c) {
        double sum = 0.0;
        for (int a = 0; a < s; ++a) {
          const float* srow = samples.ptr<float>(a) + c * s;
          for (int b = 0; b < s; ++b) sum += srow[b];
        }
        out[c] = static_cast<float>(sum * inv);
      }
      return;
    }
    for (int c = 0; c < size.width; ++c) {
      double sum = 0.0;
      bool saw_mover = false;
      for (int a = 0; a < s; ++a) {
        const float* srow = samples.ptr<float>(a);
        const uint8_t* krow = kind.ptr<uint8_t>(a);
        for (int b = 0; b < s; ++b) {
          sum += srow[c * s + b];
          saw_mover = saw_mover || krow[c * s + b] == 2;
        }
      }
      out[c] = static_cast<float>(sum * inv);
      if (saw_mover) mask[c] = 255;
    }
  };
  const bool flat_sky = flat_sky_.enabled;
  const double sin_horizon = std::sin(flat_sky_.horizon_elevation_deg * kPi / 180.0);
  // Bands of pixel rows rendered concurrently, each with its own sample rows, sky sampler and
  // counts: every pixel is computed exactly as by one band (a row's footprints use the next
  // sample row, which the band computes too), so the frame does not depend on the split.
  struct BandCounts {
    long mover = 0, plane = 0, sky = 0;
  };
  auto render_band = [&](int j_begin, int j_end, BandCounts* counts) -> Result<void> {
    std::optional<ProceduralSky::Sampler> sky_sampler;
    if (sky_) sky_sampler.emplace(*sky_);
    Rays row_a, row_b;
    if (auto ok = compute_row(j_begin, &row_a); !ok) return std::unexpected(ok.error());
    std::vector<double> pano_x_a(static_cast<size_t>(sw) + 1), pano_y_a(pano_x_a.size());
    std::vector<double> pano_x_b(pano_x_a.size()), pano_y_b(pano_x_a.size());
    PanoramaCoords(row_a.x.size(), row_a.x.data(), row_a.y.data(), row_a.z.data(), pano_w, pano_h, pano_x_a.data(),
                   pano_y_a.data());
    std::vector<double> pano_fp(static_cast<size_t>(sw)), sky_fp_row(sky_sampler ? pano_fp.size() : 0);
    const bool panorama_only = planes_.empty() && movers.empty() && !flat_sky;
    std::vector<int> sky_index(sky_sampler ? static_cast<size_t>(sw) : 0);
    std::vector<double> sky_x(sky_index.size()), sky_y(sky_index.size()), sky_fp(sky_index.size());
    std::vector<float> sky_value(sky_index.size());
    cv::Mat samples(s, sw, CV_32F);
    cv::Mat kind(s, sw, CV_8U);  // 0 panorama, 1 plane, 2 mover, 3 flat sky
    long& num_mover = counts->mover;
    long& num_plane = counts->plane;
    long& num_sky = counts->sky;
    for (int j = j_begin; j < j_end; ++j) {
      if (auto ok = compute_row(j + 1, &row_b); !ok) return std::unexpected(ok.error());
      PanoramaCoords(row_b.x.size(), row_b.x.data(), row_b.y.data(), row_b.z.data(), pano_w, pano_h, pano_x_b.data(),
                     pano_y_b.data());
      PanoramaFootprints(static_cast<size_t>(sw), pano_x_a.data(), pano_y_a.data(), pano_x_b.data(), pano_y_b.data(),
                         pano_w, pano_fp.data());
      if (sky_sampler)
        for (size_t i = 0; i < pano_fp.size(); ++i) sky_fp_row[i] = SkyFootprint(pano_fp[i], s);
      float* out = samples.ptr<float>(j % s);
      uint8_t* kind_row = kind.ptr<uint8_t>(j % s);
      if (panorama_only) {
        // Every sample point shows the panorama (kind 0, which the filter need not read without
        // movers): the row in one call.
        if (sky_sampler) {
          sky_sampler->SampleRow(sw, pano_x_a.data(), pano_y_a.data(), sky_fp_row.data(), out);
        } else {
          for (size_t i = 0; i < static_cast<size_t>(sw); ++i)
            out[i] = SampleFootprint(panorama_, pano_x_a[i], pano_y_a[i], pano_fp[i]);
        }
        std::swap(row_a, row_b);
        std::swap(pano_x_a, pano_x_b);
        std::swap(pano_y_a, pano_y_b);
        if (j % s == s - 1) filter_pixel_row(j / s, samples, kind);
        continue;
      }
      int num_sky_row = 0;
      for (int i = 0; i < sw; ++i) {
        const size_t ii = static_cast<size_t>(i);
        const Eigen::Vector3d d = row_a[ii];
        const Eigen::Vector3d d_right = row_a[ii + 1];
        const Eigen::Vector3d d_down = row_b[ii];
        // Nearest plane first: planes are the only surfaces at finite depth.
        const PlaneData* best_plane = nullptr;
        PlaneHit best_hit{std::numeric_limits<double>::infinity(), 0, 0, false};
        for (const PlaneData& pd : planes_) {
          const auto hit = IntersectPlane(pd, origin, d);
          if (hit && hit->inside && hit->t < best_hit.t) {
            best_hit = *hit;
            best_plane = &pd;
          }
        }
        if (best_plane != nullptr) {
          const auto hr = IntersectPlane(*best_plane, origin, d_right);
          const auto hd = IntersectPlane(*best_plane, origin, d_down);
          double fp = 1.0;
          if (hr && hd) fp = Footprint(best_hit.tx, best_hit.ty, hr->tx, hr->ty, hd->tx, hd->ty, 0.0);
          out[i] = SampleFootprint(best_plane->texture, best_hit.tx, best_hit.ty, fp);
          kind_row[i] = 1;
          ++num_plane;
          continue;
        }
        const MoverFrame* mover = nullptr;
        for (const MoverFrame& m : movers)
          if (d.dot(m.centre) > m.cos_radius) {
            mover = &m;
            break;
          }
        if (mover != nullptr) {
          double x, y, xr, yr, xd, yd;
          MoverCoords(*mover, d, &x, &y);
          MoverCoords(*mover, d_right, &xr, &yr);
          MoverCoords(*mover, d_down, &xd, &yd);
          out[i] = SampleFootprint(mover->data->texture, x, y, Footprint(x, y, xr, yr, xd, yd, 0.0));
          kind_row[i] = 2;
          ++num_mover;
          continue;
        }
        if (flat_sky) {
          const double sin_elevation = -d.y();  // d is unit
          if (sin_elevation > sin_horizon) {
            // Linear in the sine of the elevation from the horizon to the zenith: smooth, no texture.
            const double t = (sin_elevation - sin_horizon) / std::max(1e-9, 1.0 - sin_horizon);
            out[i] = static_cast<float>((1.0 - t) * flat_sky_.grey_at_horizon + t * flat_sky_.grey_at_zenith);
            kind_row[i] = 3;
            ++num_sky;
            continue;
          }
        }
        const double fp = pano_fp[ii];
        kind_row[i] = 0;
        if (sky_sampler) {
          // Gathered and sampled with the rest of the row's panorama samples below.
          sky_index[static_cast<size_t>(num_sky_row)] = i;
          sky_x[static_cast<size_t>(num_sky_row)] = pano_x_a[ii];
          sky_y[static_cast<size_t>(num_sky_row)] = pano_y_a[ii];
          sky_fp[static_cast<size_t>(num_sky_row)] = sky_fp_row[ii];
          ++num_sky_row;
        } else {
          out[i] = SampleFootprint(panorama_, pano_x_a[ii], pano_y_a[ii], fp);
        }
      }
      if (num_sky_row > 0) {
        sky_sampler->SampleRow(num_sky_row, sky_x.data(), sky_y.data(), sky_fp.data(), sky_value.data());
        for (int n = 0; n < num_sky_row; ++n) out[sky_index[static_cast<size_t>(n)]] = sky_value[static_cast<size_t>(n)];
      }
      std::swap(row_a, row_b);
      std::swap(pano_x_a, pano_x_b);
      std::swap(pano_y_a, pano_y_b);
      if (j % s == s - 1) filter_pixel_row(j / s, samples, kind);
    }
    return {};
  };
  const int bands = std::clamp(spec.threads > 0 ? spec.threads : static_cast<int>(std::thread::hardware_concurrency()), 1,
                               std::max(1, size.height / kMinBandRows));
  std::vector<BandCounts> counts(static_cast<size_t>(bands));
  std::vector<Result<void>> band_ok(static_cast<size_t>(bands));
  {
    std::vector<std::jthread> workers;
    for (int b = 1; b < bands; ++b)
      workers.emplace_back([&, b] {
        band_ok[b] = render_band(size.height * b / bands * s, size.height * (b + 1) / bands * s, &counts[b]);
      });
    band_ok[0] = render_band(0, size.height / bands * s, &counts[0]);
  }
  for (const Result<void>& ok : band_ok)
    if (!ok) return std::unexpected(ok.error());
  long num_mover = 0, num_plane = 0, num_sky = 0;
  for (const BandCounts& c : counts) {
    num_mover += c.mover;
    num_plane += c.plane;
    num_sky += c.sky;
  }


  if (spec.exposure_ev != 0.0 || spec.vignetting != 0.0) {
    constexpr double kGamma = 2.2;
    const double gain = std::exp2(spec.exposure_ev);
    const double r_max2 = std::max({std::pow(k.cx, 2) + std::pow(k.cy, 2),
                                    std::pow(size.width - k.cx, 2) + std::pow(k.cy, 2),
                                    std::pow(k.cx, 2) + std::pow(size.height - k.cy, 2),
                                    std::pow(size.width - k.cx, 2) + std::pow(size.height - k.cy, 2)});
    for (int r = 0; r < size.height; ++r) {
      float* row = radiance.ptr<float>(r);
      for (int c = 0; c < size.width; ++c) {
        const double r2 = std::pow(c + 0.5 - k.cx, 2) + std::pow(r + 0.5 - k.cy, 2);
        const double v = 1.0 - spec.vignetting * r2 / r_max2;
        const double linear = std::pow(std::max(0.0, static_cast<double>(row[c])) / 255.0, kGamma) * gain * v;
        row[c] = static_cast<float>(255.0 * std::pow(std::min(1.0, linear), 1.0 / kGamma));
      }
    }
  }

  cv::Mat noisy = radiance.clone();
  if (spec.noise_sigma > 0.0) {
    cv::RNG rng(MixSeed(spec.noise_seed, static_cast<uint64_t>(spec.frame_index) + 0x5EED));
    cv::Mat noise(noisy.size(), CV_32F);
    rng.fill(noise, cv::RNG::NORMAL, 0.0, spec.noise_sigma);
    noisy += noise;
  }
  noisy.convertTo(frame.grey, CV_8U);  // rounds to nearest and saturates
  if (spec.jpeg_quality > 0) {
    std::vector<uint8_t> buffer;
    if (!cv::imencode(".jpg", frame.grey, buffer, {cv::IMWRITE_JPEG_QUALITY, spec.jpeg_quality}))
      return MakeError(Errc::kIo, "JPEG encoding failed");
    frame.grey = cv::imdecode(buffer, cv::IMREAD_GRAYSCALE);
    if (frame.grey.empty()) return MakeError(Errc::kIo, "JPEG decoding failed");
  }
  if (spec.keep_radiance) frame.radiance = radiance;

  FrameGroundTruth& t = frame.truth;
  t.frame_index = spec.frame_index;
  t.image_size = size;
  t.intrinsics = k;
  t.distortion = spec.distortion;
  t.angles = spec.angles;
  t.ref_from_cam = ref_from_cam;
  t.centre_offset_m = spec.centre_offset_m;
  t.centre_in_ref_m = origin;
  t.noise_sigma = spec.noise_sigma;
  t.jpeg_quality = spec.jpeg_quality;
  const double total = static_cast<double>(sw) * sh;
  t.mover_fraction = num_mover / total;
  t.plane_fraction = num_plane / total;
  t.sky_fraction = num_sky / total;
  t.exposure_ev = spec.exposure_ev;
  t.vignetting = spec.vignetting;
  return frame;
}

}  // namespace ptzcal::calib::vision
