#include "calib/vision/patch_alignment.h"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <opencv2/core.hpp>

#include <cmath>
#include <vector>

namespace ptzcal::calib::vision {
namespace {

// Keys' cubic convolution kernel (a = -0.5) and its derivative, t >= 0.
double KeysWeight(double t) {
  constexpr double a = -0.5;
  if (t <= 1.0) return ((a + 2.0) * t - (a + 3.0)) * t * t + 1.0;
  if (t < 2.0) return ((a * t - 5.0 * a) * t + 8.0 * a) * t - 4.0 * a;
  return 0.0;
}
double KeysSlope(double t) {
  constexpr double a = -0.5;
  if (t <= 1.0) return (3.0 * (a + 2.0) * t - 2.0 * (a + 3.0)) * t;
  if (t < 2.0) return (3.0 * a * t - 10.0 * a) * t + 8.0 * a;
  return 0.0;
}

// The 4 tap weights at fraction f of taps -1, 0, 1, 2, and their derivatives in f.
void Taps(double f, double w[4], double dw[4]) {
  w[0] = KeysWeight(1.0 + f);
  w[1] = KeysWeight(f);
  w[2] = KeysWeight(1.0 - f);
  w[3] = KeysWeight(2.0 - f);
  dw[0] = KeysSlope(1.0 + f);
  dw[1] = KeysSlope(f);
  dw[2] = -KeysSlope(1.0 - f);
  dw[3] = -KeysSlope(2.0 - f);
}

// The tap weights alone, for a fraction f in [0, 1): Keys' kernel at 1 + f, f, 1 - f, 2 - f in
// closed form (the same polynomials as KeysWeight, without its branches).
void Weights(double f, double w[4]) {
  const double f2 = f * f, f3 = f2 * f;
  w[0] = -0.5 * f3 + f2 - 0.5 * f;
  w[1] = 1.5 * f3 - 2.5 * f2 + 1.0;
  w[2] = -1.5 * f3 + 2.0 * f2 + 0.5 * f;
  w[3] = 0.5 * f3 - 0.5 * f2;
}

// Values and gradients of an 8-bit or float image in project pixels, by Keys' cubic convolution:
// it reproduces the samples at pixel centres and quadratics exactly, and its phase error between
// samples is far below bilinear interpolation's. That matters here: bilinear interpolation pulls
// an aligned position towards the pixel grid by a few hundredths of a pixel, by an amount that
// depends on the sub-pixel phase, and two frames' phases differ by nearly the same fraction over
// a whole overlap, so that error would be shared by every match of the pair. The gradient is the
// interpolant's own derivative (continuous: the kernel is C1).
class Sampler {
 public:
  explicit Sampler(const cv::Mat& m) : m_(m), is_float_(m.type() == CV_32FC1) {}

  bool Valid() const { return !m_.empty() && (m_.type() == CV_8UC1 || m_.type() == CV_32FC1); }

  // The 4x4 taps around (u, v) inside the image.
  bool Inside(double u, double v) const {
    const double x = u - 0.5, y = v - 0.5;
    if (!(std::isfinite(x) && std::isfinite(y))) return false;
    const double x0 = std::floor(x), y0 = std::floor(y);
    return x0 >= 1 && y0 >= 1 && x0 + 2 < m_.cols && y0 + 2 < m_.rows;
  }

  // Needs Inside(u, v).
  double ValueAndGradient(double u, double v, double* gu, double* gv) const {
    const double x = u - 0.5, y = v - 0.5;
    const int c = static_cast<int>(std::floor(x)), r = static_cast<int>(std::floor(y));
    double wx[4], dwx[4], wy[4], dwy[4];
    Taps(x - c, wx, dwx);
    Taps(y - r, wy, dwy);
    double value = 0.0, du = 0.0, dv = 0.0;
    for (int j = 0; j < 4; ++j) {
      double row = 0.0, row_du = 0.0;
      for (int i = 0; i < 4; ++i) {
        const double pixel = At(r - 1 + j, c - 1 + i);
        row += wx[i] * pixel;
        row_du += dwx[i] * pixel;
      }
      value += wy[j] * row;
      du += wy[j] * row_du;
      dv += dwy[j] * row;
    }
    *gu = du;
    *gv = dv;
    return value;
  }

  // The sample's taps: rows r0 .. r0 + 3, columns c0 .. c0 + 3, with weights wy[j] * wx[i].
  void TapWeights(double u, double v, int* r0, int* c0, double wx[4], double wy[4]) const {
    const double x = u - 0.5, y = v - 0.5;
    const int c = static_cast<int>(std::floor(x)), r = static_cast<int>(std::floor(y));
    double dw[4];
    Taps(x - c, wx, dw);
    Taps(y - r, wy, dw);
    *r0 = r - 1;
    *c0 = c - 1;
  }

  // ValueAndGradient at a pixel centre (u - 1/2 and v - 1/2 integers); needs Inside(u, v).
  double AtCentre(double u, double v, double* gu, double* gv) const {
    const int c = static_cast<int>(u - 0.5), r = static_cast<int>(v - 0.5);
    *gu = 0.5 * (At(r, c + 1) - At(r, c - 1));
    *gv = 0.5 * (At(r + 1, c) - At(r - 1, c));
    return At(r, c);
  }

  // Needs Inside(u, v). The value alone: the alignment's inner loop, which needs no gradient
  // of the target (see AlignPatch).
  double Value(double u, double v) const {
    const double x = u - 0.5, y = v - 0.5;
    const int c = static_cast<int>(std::floor(x)), r = static_cast<int>(std::floor(y));
    double wx[4], wy[4];
    Weights(x - c, wx);
    Weights(y - r, wy);
    // Sums as trees, not chains: this is the alignment's inner loop, and it is bound by the
    // latency of dependent additions.
    double rows[4];
    if (is_float_) {
      for (int j = 0; j < 4; ++j) {
        const float* row = m_.ptr<float>(r - 1 + j) + (c - 1);
        rows[j] = (wx[0] * row[0] + wx[1] * row[1]) + (wx[2] * row[2] + wx[3] * row[3]);
      }
    } else {
      for (int j = 0; j < 4; ++j) {
        const uint8_t* row = m_.ptr<uint8_t>(r - 1 + j) + (c - 1);
        rows[j] = (wx[0] * row[0] + wx[1] * row[1]) + (wx[2] * row[2] + wx[3] * row[3]);
      }
    }
    return (wy[0] * rows[0] + wy[1] * rows[1]) + (wy[2] * rows[2] + wy[3] * rows[3]);
  }

 private:
  double At(int r, int c) const {
    return is_float_ ? static_cast<double>(m_.ptr<float>(r)[c]) : static_cast<double>(m_.ptr<uint8_t>(r)[c]);
  }
  const cv::Mat& m_;
  bool is_float_;
};

}  // namespace

PatchAlignment AlignPatch(const cv::Mat& template_image, const Eigen::Vector2d& template_point,
                          const cv::Mat& target_image, const Eigen::Vector2d& target_start,
                          const Eigen::Matrix2d& target_from_template, const PatchAlignOptions& options) {
  PatchAlignment out;
  out.position = target_start;
  const Sampler tmpl(template_image), target(target_image);
  const int h = options.half_width;
  if (!tmpl.Valid() || !target.Valid() || h < 1 || !template_point.allFinite() || !target_start.allFinite() ||
      !target_from_template.allFinite())
    return out;
  // The template, and the target offsets of its samples.
  const int side = 2 * h + 1, n = side * side;
  if (!(std::abs(target_from_template.determinant()) > 1e-12)) return out;
  // The Jacobian of a residual in the target position is the target's gradient there, which at
  // the solution is gain * A^-T times the template's. The template's is used: the target's,
  // interpolated between its pixels, is correlated with the target's own interpolated noise in
  // the same residual (their product has a mean that depends on the sub-pixel phase), which pulls
  // the estimate towards the pixel grid (measured: a third more spread than the noise explains),
  // whereas at the template's pixel centres the gradient (a central difference) and the value
  // share no pixel.
  const Eigen::Matrix2d a_inv_t = target_from_template.inverse().transpose();
  std::vector<double> t(n);
  std::vector<Eigen::Vector2d> offset(n), t_grad(n);
  double t_mean = 0.0;
  // At pixel centres (the pipeline's anchors) the interpolant is the pixel itself and its
  // derivative the central difference (Keys' kernel: weights 0, 1, 0, 0 and slopes -1/2, 0, 1/2, 0):
  // read directly, the same numbers without the taps.
  const bool at_centres = template_point.x() - 0.5 == std::floor(template_point.x() - 0.5) &&
                          template_point.y() - 0.5 == std::floor(template_point.y() - 0.5);
  for (int i = 0, k = 0; i < side; ++i) {
    for (int j = 0; j < side; ++j, ++k) {
      const Eigen::Vector2d d(j - h, i - h);
      const Eigen::Vector2d p = template_point + d;
      if (!tmpl.Inside(p.x(), p.y())) return out;
      double gu = 0.0, gv = 0.0;
      t[k] = at_centres ? tmpl.AtCentre(p.x(), p.y(), &gu, &gv) : tmpl.ValueAndGradient(p.x(), p.y(), &gu, &gv);
      t_grad[k] = a_inv_t * Eigen::Vector2d(gu, gv);
      t_mean += t[k] / n;
      offset[k] = target_from_template * d;
    }
  }
  // Gain and bias are estimated against the centred template, which keeps the 4x4 system well
  // scaled (bias then means the target's mean minus gain times 0).
  for (double& v : t) v -= t_mean;

  Eigen::Vector2d p = target_start;
  double gain = 1.0, bias = t_mean;
  // A residual's Jacobian row is (gain g_x, gain g_y, -t, -1) with g and t the template's: the
  // same in every iteration but for the gain, so J^T J = D M D with M summed once here and
  // D = diag(gain, gain, 1, 1); each iteration only samples the target.
  Eigen::Matrix4d m = Eigen::Matrix4d::Zero();
  for (int k = 0; k < n; ++k)
    m.selfadjointView<Eigen::Lower>().rankUpdate(Eigen::Vector4d(t_grad[k].x(), t_grad[k].y(), -t[k], -1.0));
  m = m.selfadjointView<Eigen::Lower>();
  // Every sample of the patch must stay inside the target: its corners bound the offsets.
  Eigen::Vector2d offset_min = offset[0], offset_max = offset[0];
  for (const Eigen::Vector2d& o : offset) offset_min = offset_min.cwiseMin(o), offset_max = offset_max.cwiseMax(o);
  Eigen::Matrix4d info = Eigen::Matrix4d::Zero();
  double cost = 0.0;
  bool converged = false;
  int it = 0;
  for (; it < options.max_iterations; ++it) {
    const Eigen::Vector2d lo = p + offset_min, hi = p + offset_max;
    if (!target.Inside(lo.x(), lo.y()) || !target.Inside(hi.x(), hi.y())) return out;
    double sum_gx = 0.0, sum_gy = 0.0, sum_t = 0.0, sum_r = 0.0;
    cost = 0.0;
    for (int k = 0; k < n; ++k) {
      const Eigen::Vector2d q = p + offset[k];
      const double r = target.Value(q.x(), q.y()) - gain * t[k] - bias;
      sum_gx += t_grad[k].x() * r;
      sum_gy += t_grad[k].y() * r;
      sum_t += t[k] * r;
      sum_r += r;
      cost += r * r;
    }
    const Eigen::Vector4d grad(gain * sum_gx, gain * sum_gy, -sum_t, -sum_r);
    const Eigen::Vector4d d(gain, gain, 1.0, 1.0);
    info = d.asDiagonal() * m * d.asDiagonal();
    Eigen::LDLT<Eigen::Matrix4d> ldlt(info);
    if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() > 1e-12 * info.diagonal().maxCoeff())) return out;
    const Eigen::Vector4d step = -ldlt.solve(grad);
    if (!step.allFinite()) return out;
    p += step.head<2>();
    gain += step(2);
    bias += step(3);
    if ((p - target_start).norm() > options.max_shift_px + 1.0) return out;  // sliding away
    if (step.head<2>().norm() < options.step_tolerance_px) {
      converged = true;
      ++it;
      break;
    }
  }
  out.iterations = it;
  out.position = p;
  out.gain = gain;
  out.bias = bias - gain * t_mean;
  if (!converged || (p - target_start).norm() > options.max_shift_px) return out;
  if (!options.compute_covariance) {
    out.rms = std::sqrt(cost / n);
    out.ok = gain > 0.0;
    return out;
  }
  // The covariance at the solution, from one more pass. Every pixel of both images carries
  // independent noise of one variance sigma^2 (one sensor); a residual is an interpolation of
  // target pixels minus gain times one of template pixels, so neighbouring residuals share
  // pixels: Cov(r) = sigma^2 (W W^T + gain^2 V V^T), W and V the interpolation weights. Then
  // Cov(theta) = H^-1 J^T Cov(r) J H^-1 with H = J^T J, and sigma^2 from the residuals with the
  // same weights (treating the residuals as independent with the plain variance would understate
  // the position's spread by half: measured in the unit test).
  struct Footprint {
    int r0 = 0, c0 = 0, rows = 0, cols = 0;
    std::vector<Eigen::Vector4d> u;  // per pixel: sum over samples of weight * Jacobian row
    void Init(const std::vector<Eigen::Vector2d>& points) {
      double umin = 1e300, umax = -1e300, vmin = 1e300, vmax = -1e300;
      for (const Eigen::Vector2d& q : points) {
        umin = std::min(umin, q.x()), umax = std::max(umax, q.x());
        vmin = std::min(vmin, q.y()), vmax = std::max(vmax, q.y());
      }
      c0 = static_cast<int>(std::floor(umin - 0.5)) - 1;
      r0 = static_cast<int>(std::floor(vmin - 0.5)) - 1;
      cols = static_cast<int>(std::floor(umax - 0.5)) + 3 - c0;
      rows = static_cast<int>(std::floor(vmax - 0.5)) + 3 - r0;
      u.assign(static_cast<size_t>(rows) * cols, Eigen::Vector4d::Zero());
    }
    // Adds the sample's Jacobian row times its taps' weights; returns the sum of squared weights.
    double Add(const Sampler& s, const Eigen::Vector2d& q, const Eigen::Vector4d& j) {
      int r = 0, c = 0;
      double wx[4], wy[4], w2 = 0.0;
      s.TapWeights(q.x(), q.y(), &r, &c, wx, wy);
      for (int b = 0; b < 4; ++b) {
        for (int a = 0; a < 4; ++a) {
          const double w = wy[b] * wx[a];
          u[static_cast<size_t>(r + b - r0) * cols + (c + a - c0)] += w * j;
          w2 += w * w;
        }
      }
      return w2;
    }
    Eigen::Matrix4d Outer() const {
      Eigen::Matrix4d m = Eigen::Matrix4d::Zero();
      for (const Eigen::Vector4d& v : u) m.selfadjointView<Eigen::Lower>().rankUpdate(v);
      return m.selfadjointView<Eigen::Lower>();
    }
  };
  std::vector<Eigen::Vector2d> target_points(n), template_points(n);
  for (int k = 0; k < n; ++k) {
    target_points[k] = p + offset[k];
    template_points[k] = template_point + Eigen::Vector2d(k % side - h, k / side - h);
  }
  Footprint wt, vt;
  wt.Init(target_points);
  vt.Init(template_points);
  Eigen::Matrix4d h_final = Eigen::Matrix4d::Zero();
  double weighted = 0.0;
  cost = 0.0;
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector2d& q = target_points[k];
    if (!target.Inside(q.x(), q.y())) return out;
    const double r = target.Value(q.x(), q.y()) - gain * t[k] - bias;
    const Eigen::Vector4d jrow(gain * t_grad[k].x(), gain * t_grad[k].y(), -t[k], -1.0);
    h_final.selfadjointView<Eigen::Lower>().rankUpdate(jrow);
    cost += r * r;
    const double w2 = wt.Add(target, q, jrow);
    const double v2 = vt.Add(tmpl, template_points[k], jrow);
    weighted += w2 + gain * gain * v2;
  }
  h_final = h_final.selfadjointView<Eigen::Lower>();
  const double sigma2 = cost / weighted * n / (n - 4);
  const Eigen::Matrix4d meat = wt.Outer() + gain * gain * vt.Outer();
  const Eigen::Matrix4d h_inv = h_final.inverse();
  out.rms = std::sqrt(cost / n);
  out.covariance = (sigma2 * h_inv * meat * h_inv).topLeftCorner<2, 2>();
  out.ok = out.covariance.allFinite() && gain > 0.0;
  return out;
}

}  // namespace ptzcal::calib::vision
