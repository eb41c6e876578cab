#include "calib/io/export.h"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace ptzcal::calib::io {
namespace {

// Shortest text that reads back to the same double, always with a '.' or an exponent so that
// YAML readers (and cv::FileStorage) see a real number, not an integer.
std::string Num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof(buf), "%.17g", v);
  std::string s(buf);
  for (int prec = 1; prec < 17; ++prec) {
    std::snprintf(buf, sizeof(buf), "%.*g", prec, v);
    if (std::strtod(buf, nullptr) == v) {
      s = buf;
      break;
    }
  }
  if (s.find_first_of(".eEn") == std::string::npos) s += ".";
  return s;
}

std::string JoinNums(const std::vector<double>& v, const char* sep) {
  std::string out;
  for (size_t i = 0; i < v.size(); ++i) {
    if (i) out += sep;
    out += Num(v[i]);
  }
  return out;
}

std::vector<double> KData(const Intrinsics& k) {
  return {k.fx, k.skew, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0};
}

std::string OpenCvMatrix(const std::string& name, int rows, int cols, const std::vector<double>& d) {
  return name + ": !!opencv-matrix\n   rows: " + std::to_string(rows) + "\n   cols: " +
         std::to_string(cols) + "\n   dt: d\n   data: [ " + JoinNums(d, ", ") + " ]\n";
}

std::string RosMatrix(const std::string& name, int rows, int cols, const std::vector<double>& d) {
  return name + ":\n  rows: " + std::to_string(rows) + "\n  cols: " + std::to_string(cols) +
         "\n  data: [" + JoinNums(d, ", ") + "]\n";
}

// A camera name is written as a double-quoted YAML scalar; only printable ASCII is kept so the
// result is valid for every YAML reader.
std::string QuotedName(const std::string& name) {
  std::string out = "\"";
  for (char c : name) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (c >= 0x20 && c < 0x7f) {
      out += c;
    } else {
      out += '_';
    }
  }
  return out + "\"";
}

}  // namespace

OpenCvDistortion ToOpenCvDistortion(const Distortion& distortion, const Intrinsics& intrinsics,
                                    const ImageSize& image_size) {
  OpenCvDistortion out;
  switch (distortion.model) {
    case DistortionModel::kNone:
      return out;
    case DistortionModel::kPoly:
      out.k1 = distortion.coeffs[0];
      out.k2 = distortion.coeffs[1];
      return out;
    case DistortionModel::kAnalytic:
    case DistortionModel::kPiecewise:
      break;
  }
  out.exact = false;
  // Largest undistorted normalised radius in the image: the corner farthest from the principal
  // point, through K^-1 (the distortion is small beside it for any invertible model).
  const Eigen::Matrix3d k_inv = intrinsics.K().inverse();
  double r_max = 0.0;
  const std::array<Eigen::Vector2d, 4> corners{
      Eigen::Vector2d(0.0, 0.0), Eigen::Vector2d(image_size.width, 0.0),
      Eigen::Vector2d(0.0, image_size.height), Eigen::Vector2d(image_size.width, image_size.height)};
  for (const auto& c : corners) {
    const Eigen::Vector3d x = k_inv * Eigen::Vector3d(c.x(), c.y(), 1.0);
    r_max = std::max(r_max, std::hypot(x.x() / x.z(), x.y() / x.z()));
  }
  if (!(r_max > 0.0) || !std::isfinite(r_max)) return out;
  constexpr int kSamples = 200;
  Eigen::MatrixXd a(kSamples, 3);
  Eigen::VectorXd b(kSamples);
  std::vector<double> radii(kSamples);
  for (int i = 0; i < kSamples; ++i) {
    const double r = r_max * (i + 1) / kSamples;
    radii[i] = r;
    const double rr = r * r;
    a(i, 0) = rr;
    a(i, 1) = rr * rr;
    a(i, 2) = rr * rr * rr;
    b(i) = RadialFactor(distortion.model, distortion.coeffs.data(), r, distortion.r2) - 1.0;
  }
  // Columns scaled to unit norm: r^6 at r ~ 1 is otherwise badly conditioned against r^2.
  Eigen::Vector3d scale = a.colwise().norm().transpose();
  for (int j = 0; j < 3; ++j) a.col(j) /= scale(j);
  Eigen::Vector3d k = a.colPivHouseholderQr().solve(b);
  for (int j = 0; j < 3; ++j) k(j) /= scale(j);
  if (!k.allFinite()) return out;
  out.k1 = k(0);
  out.k2 = k(1);
  out.k3 = k(2);
  const double f_px = std::max(std::abs(intrinsics.fx), std::abs(intrinsics.fy));
  for (double r : radii) {
    const double rr = r * r;
    const double fit = 1.0 + k(0) * rr + k(1) * rr * rr + k(2) * rr * rr * rr;
    const double exact = RadialFactor(distortion.model, distortion.coeffs.data(), r, distortion.r2);
    out.max_fit_error_px = std::max(out.max_fit_error_px, std::abs(r * (fit - exact)) * f_px);
  }
  return out;
}

static std::string WarningComments(const CameraCalibrationExport& c) {
  std::string out;
  for (const std::string& w : c.warnings) {
    std::string line;
    for (char ch : w) line += (ch == '\n' || ch == '\r') ? ' ' : ch;
    out += "# warning: " + line + "\n";
  }
  return out;
}

std::string ToOpenCvYaml(const CameraCalibrationExport& c) {
  const OpenCvDistortion d = ToOpenCvDistortion(c.distortion, c.intrinsics, c.image_size);
  std::string y = "%YAML:1.0\n---\n";
  y += "# ptzcal calibration of " + QuotedName(c.camera_name) + "\n";
  y += "# pixel centres at integer coordinates (OpenCV's convention)\n";
  y += WarningComments(c);
  y += "image_width: " + std::to_string(c.image_size.width) + "\n";
  y += "image_height: " + std::to_string(c.image_size.height) + "\n";
  y += OpenCvMatrix("camera_matrix", 3, 3, KData(ToOpenCvIntrinsics(c.intrinsics)));
  if (!d.exact) {
    y += "# OpenCV has no \"" + std::string(ToString(c.distortion.model)) +
         "\" model: distortion_coefficients is a least-squares fit of k1, k2, k3 over the image "
         "(largest error " +
         Num(d.max_fit_error_px) +
         " px); the exact model is in ptzcal_distortion_model and ptzcal_distortion_coefficients.\n";
  }
  y += OpenCvMatrix("distortion_coefficients", 5, 1, {d.k1, d.k2, d.p1, d.p2, d.k3});
  y += "ptzcal_distortion_model: \"" + std::string(ToString(c.distortion.model)) + "\"\n";
  const int n = NumDistortionCoeffs(c.distortion.model);
  if (!d.exact) {
    std::vector<double> coeffs(c.distortion.coeffs.begin(), c.distortion.coeffs.begin() + n);
    y += OpenCvMatrix("ptzcal_distortion_coefficients", 1, n, coeffs);
    if (c.distortion.model == DistortionModel::kPiecewise)
      y += "ptzcal_distortion_r2: " + Num(c.distortion.r2) + "\n";
    y += "ptzcal_distortion_fit_max_error_px: " + Num(d.max_fit_error_px) + "\n";
  }
  if (c.stddev) {
    const auto put = [&y](const char* name, const std::optional<double>& v) {
      if (v) y += std::string("ptzcal_stddev_") + name + ": " + Num(*v) + "\n";
    };
    put("fx", c.stddev->fx);
    put("fy", c.stddev->fy);
    put("skew", c.stddev->skew);
    put("cx", c.stddev->cx);
    put("cy", c.stddev->cy);
  }
  if (c.rms_px) y += "rms_px: " + Num(*c.rms_px) + "\n";
  return y;
}

std::string ToRosCameraInfo(const CameraCalibrationExport& c) {
  const OpenCvDistortion d = ToOpenCvDistortion(c.distortion, c.intrinsics, c.image_size);
  std::string y = "# ptzcal calibration; pixel centres at integer coordinates (ROS's convention)\n";
  y += WarningComments(c);
  if (!d.exact) {
    y += "# ROS has no \"" + std::string(ToString(c.distortion.model)) +
         "\" model: D is a least-squares plumb_bob fit over the image (largest error " +
         Num(d.max_fit_error_px) + " px).\n";
  }
  y += "image_width: " + std::to_string(c.image_size.width) + "\n";
  y += "image_height: " + std::to_string(c.image_size.height) + "\n";
  y += "camera_name: " + QuotedName(c.camera_name) + "\n";
  const Intrinsics k = ToOpenCvIntrinsics(c.intrinsics);
  y += RosMatrix("camera_matrix", 3, 3, KData(k));
  y += "distortion_model: plumb_bob\n";
  y += RosMatrix("distortion_coefficients", 1, 5, {d.k1, d.k2, d.p1, d.p2, d.k3});
  y += RosMatrix("rectification_matrix", 3, 3, {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0});
  y += RosMatrix("projection_matrix", 3, 4,
                 {k.fx, k.skew, k.cx, 0.0, 0.0, k.fy, k.cy, 0.0, 0.0, 0.0, 1.0, 0.0});
  return y;
}

}  // namespace ptzcal::calib::io
