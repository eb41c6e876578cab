#include "calib/zoom/zoom_model.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace ptzcal::calib {

Result<MonotoneCubic> MonotoneCubic::Fit(std::vector<double> x, std::vector<double> y) {
  if (x.empty() || x.size() != y.size()) return MakeError(Errc::kInvalidArgument, "need equal, non-empty x and y");
  for (size_t i = 0; i < x.size(); ++i)
    if (!std::isfinite(x[i]) || !std::isfinite(y[i])) return MakeError(Errc::kNonFinite, "non-finite knot");
  for (size_t i = 1; i < x.size(); ++i)
    if (!(x[i] > x[i - 1])) return MakeError(Errc::kInvalidArgument, "knots must be strictly increasing");
  MonotoneCubic c;
  const size_t n = x.size();
  c.m_.assign(n, 0.0);
  if (n >= 2) {
    std::vector<double> d(n - 1);
    for (size_t i = 0; i + 1 < n; ++i) d[i] = (y[i + 1] - y[i]) / (x[i + 1] - x[i]);
    c.m_[0] = d[0];
    c.m_[n - 1] = d[n - 2];
    for (size_t i = 1; i + 1 < n; ++i) {
      if (d[i - 1] * d[i] <= 0.0) {
        c.m_[i] = 0.0;
      } else {
        // Weighted harmonic mean (Fritsch-Butland), which keeps the interpolant monotone.
        const double h0 = x[i] - x[i - 1], h1 = x[i + 1] - x[i];
        const double w1 = 2.0 * h1 + h0, w2 = h1 + 2.0 * h0;
        c.m_[i] = (w1 + w2) / (w1 / d[i - 1] + w2 / d[i]);
      }
    }
    // End slopes: keep them from overshooting (Fritsch-Carlson condition alpha, beta <= 3).
    for (size_t i = 0; i + 1 < n; ++i) {
      if (d[i] == 0.0) {
        c.m_[i] = c.m_[i + 1] = 0.0;
        continue;
      }
      const double a = c.m_[i] / d[i], b = c.m_[i + 1] / d[i];
      const double s = a * a + b * b;
      if (s > 9.0) {
        const double t = 3.0 / std::sqrt(s);
        c.m_[i] = t * a * d[i];
        c.m_[i + 1] = t * b * d[i];
      }
    }
  }
  c.x_ = std::move(x);
  c.y_ = std::move(y);
  return c;
}

double MonotoneCubic::operator()(double x) const {
  if (x_.size() == 1 || x <= x_.front()) return y_.front();
  if (x >= x_.back()) return y_.back();
  const size_t i = static_cast<size_t>(std::upper_bound(x_.begin(), x_.end(), x) - x_.begin()) - 1;
  const double h = x_[i + 1] - x_[i];
  const double t = (x - x_[i]) / h;
  const double t2 = t * t, t3 = t2 * t;
  const double h00 = 2 * t3 - 3 * t2 + 1, h10 = t3 - 2 * t2 + t, h01 = -2 * t3 + 3 * t2, h11 = t3 - t2;
  return h00 * y_[i] + h10 * h * m_[i] + h01 * y_[i + 1] + h11 * h * m_[i + 1];
}

Result<ZoomModel> ZoomModel::Fit(std::vector<ZoomSetting> settings) {
  if (settings.empty()) return MakeError(Errc::kInvalidArgument, "a zoom model needs at least one calibrated setting");
  std::sort(settings.begin(), settings.end(),
            [](const ZoomSetting& a, const ZoomSetting& b) { return a.zoom_raw < b.zoom_raw; });
  const DistortionModel model = settings.front().distortion.model;
  for (const ZoomSetting& s : settings) {
    if (s.distortion.model != model)
      return MakeError(Errc::kInvalidArgument, "all zoom settings must use the same distortion model");
    if (!s.intrinsics.IsFinite() || !(s.intrinsics.fx > 0.0) || !(s.intrinsics.fy > 0.0))
      return MakeError(Errc::kInvalidArgument, "a zoom setting has no valid focal length");
  }
  const int nc = NumDistortionCoeffs(model);
  auto values_of = [&](const ZoomSetting& s) {
    std::vector<double> v{std::log(s.intrinsics.fx), std::log(s.intrinsics.fy), s.intrinsics.skew,
                          s.intrinsics.cx, s.intrinsics.cy};
    for (int k = 0; k < nc; ++k) v.push_back(s.distortion.coeffs[k]);
    v.push_back(s.distortion.r2);
    return v;
  };
  auto stddevs_of = [](const ZoomSetting& s) {
    return std::vector<double>{s.stddev.fx, s.stddev.fy, s.stddev.skew, s.stddev.cx, s.stddev.cy};
  };
  ZoomModel m;
  std::vector<double> x;
  for (const ZoomSetting& s : settings) x.push_back(s.zoom_raw);
  const size_t nv = values_of(settings.front()).size();
  for (size_t p = 0; p < nv; ++p) {
    std::vector<double> y;
    for (const ZoomSetting& s : settings) y.push_back(values_of(s)[p]);
    auto c = MonotoneCubic::Fit(x, y);
    if (!c) return std::unexpected(c.error());
    m.value_curves_.push_back(std::move(*c));
  }
  for (size_t p = 0; p < 5; ++p) {
    std::vector<double> y;
    for (const ZoomSetting& s : settings) y.push_back(stddevs_of(s)[p]);
    auto c = MonotoneCubic::Fit(x, y);
    if (!c) return std::unexpected(c.error());
    m.stddev_curves_.push_back(std::move(*c));
  }
  m.settings_ = std::move(settings);
  return m;
}

ZoomModelQuery ZoomModel::At(double zoom_raw) const {
  ZoomModelQuery q;
  std::vector<double> v;
  for (const MonotoneCubic& c : value_curves_) v.push_back(c(zoom_raw));
  q.intrinsics = {std::exp(v[0]), std::exp(v[1]), v[2], v[3], v[4]};
  const DistortionModel model = settings_.front().distortion.model;
  q.distortion.model = model;
  const int nc = NumDistortionCoeffs(model);
  for (int k = 0; k < nc; ++k) q.distortion.coeffs[k] = v[5 + k];
  q.distortion.r2 = v[5 + nc];
  std::vector<double> s;
  for (const MonotoneCubic& c : stddev_curves_) s.push_back(c(zoom_raw));
  q.stddev = {s[0], s[1], s[2], s[3], s[4]};
  q.extrapolated = zoom_raw < value_curves_.front().min_x() || zoom_raw > value_curves_.front().max_x();
  return q;
}

}  // namespace ptzcal::calib
