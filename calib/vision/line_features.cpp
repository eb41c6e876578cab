#include "calib/vision/line_features.h"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>

#include "calib/core/camera_model.h"
#include "calib/vision/homography_fit.h"

namespace ptzcal::calib::vision {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Eq 20 with the point-to-line normalisation (see the header).
double SegmentToLine(const LineSegment& s, const Eigen::Vector3d& l) {
  const double n = std::hypot(l.x(), l.y());
  if (!(n > 0.0)) return kInf;
  const double a = l.dot(s.p0.homogeneous());
  const double b = l.dot(s.p1.homogeneous());
  const double d = std::sqrt(a * a + b * b) / n;
  return std::isfinite(d) ? d : kInf;
}

double PairError(const Eigen::Matrix3d& h, const Eigen::Matrix3d& h_inv_t, const LineSegment& s0,
                 const LineSegment& s1) {
  const double d1 = SegmentToLine(s1, h_inv_t * s0.Line());
  const double d0 = SegmentToLine(s0, h.transpose() * s1.Line());
  return 0.5 * (d1 + d0);
}

bool MapPoint(const Eigen::Matrix3d& h, const Eigen::Vector2d& p, Eigen::Vector2d* out) {
  const Eigen::Vector3d x = h * p.homogeneous();
  if (!(x.z() > 1e-12)) return false;
  *out = x.hnormalized();
  return out->allFinite();
}

struct Box {
  double u0, v0, u1, v1;
};

}  // namespace

Eigen::Vector3d LineSegment::Line() const {
  Eigen::Vector3d l = p0.homogeneous().cross(p1.homogeneous());
  const double n = std::hypot(l.x(), l.y());
  return n > 0.0 ? Eigen::Vector3d(l / n) : l;
}

Result<std::vector<LineSegment>> DetectLineSegments(const cv::Mat& image, const LineDetectOptions& options) {
  if (image.empty() || image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3))
    return MakeError(Errc::kInvalidArgument, "line detection needs a non-empty CV_8UC1 or CV_8UC3 image");
  if (!(options.min_length_px >= 0.0) || options.max_segments < 1 || !(options.blur_sigma_px >= 0.0))
    return MakeError(Errc::kInvalidArgument, "line detection options out of range");
  cv::Mat grey = image;
  if (image.channels() == 3) cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  if (options.blur_sigma_px > 0.0) {
    cv::Mat blurred;
    cv::GaussianBlur(grey, blurred, cv::Size(0, 0), options.blur_sigma_px, options.blur_sigma_px,
                     cv::BORDER_REFLECT);
    grey = blurred;
  }
  auto lsd = cv::createLineSegmentDetector(cv::LSD_REFINE_STD);
  std::vector<cv::Vec4f> raw;
  lsd->detect(grey, raw);
  std::vector<LineSegment> out;
  for (const cv::Vec4f& l : raw) {
    LineSegment s{FromOpenCvPixel({l[0], l[1]}), FromOpenCvPixel({l[2], l[3]})};
    if (s.Length() >= options.min_length_px) out.push_back(s);
  }
  std::stable_sort(out.begin(), out.end(),
                   [](const LineSegment& a, const LineSegment& b) { return a.Length() > b.Length(); });
  if (static_cast<int>(out.size()) > options.max_segments) out.resize(static_cast<size_t>(options.max_segments));
  return out;
}

double LineMatchError(const Eigen::Matrix3d& h, const LineSegment& s0, const LineSegment& s1) {
  const double det = h.determinant();
  if (!std::isfinite(det) || std::abs(det) < 1e-14 * std::pow(h.norm(), 3)) return kInf;
  const Eigen::Matrix3d h_inv = h.inverse();
  return PairError(h, h_inv.transpose(), s0, s1);
}

Result<std::vector<LineMatch>> MatchLinesByProximity(const std::vector<LineSegment>& segments0,
                                                     const std::vector<LineSegment>& segments1,
                                                     const Eigen::Matrix3d& h,
                                                     const LineMatchOptions& options) {
  if (!h.allFinite()) return MakeError(Errc::kNonFinite, "line matching: non-finite homography");
  const double det = h.determinant();
  if (std::abs(det) < 1e-14 * std::pow(h.norm(), 3))
    return MakeError(Errc::kInvalidArgument, "line matching: singular homography");
  const Eigen::Matrix3d h_inv = h.inverse();
  const Eigen::Matrix3d h_inv_t = h_inv.transpose();
  const double cos_max = std::cos(options.max_angle_deg * std::numbers::pi / 180.0);

  struct Mapped {
    bool ok = false;
    LineSegment s;
  };
  std::vector<Mapped> mapped(segments0.size());
  for (size_t i = 0; i < segments0.size(); ++i) {
    Mapped& m = mapped[i];
    m.ok = MapPoint(h, segments0[i].p0, &m.s.p0) && MapPoint(h, segments0[i].p1, &m.s.p1) && m.s.Length() > 0.0;
  }
  // Error of each admissible candidate pair, kInf otherwise.
  auto candidate = [&](size_t i, size_t j) {
    if (!mapped[i].ok) return kInf;
    const LineSegment& a = mapped[i].s;
    const LineSegment& b = segments1[j];
    const double la = a.Length();
    const double lb = b.Length();
    if (!(lb > 0.0)) return kInf;
    const Eigen::Vector2d ta = (a.p1 - a.p0) / la;
    const Eigen::Vector2d tb = (b.p1 - b.p0) / lb;
    if (std::abs(ta.dot(tb)) < cos_max) return kInf;
    const double s0 = (a.p0 - b.p0).dot(tb);
    const double s1 = (a.p1 - b.p0).dot(tb);
    const double overlap = std::min(std::max(s0, s1), lb) - std::max(std::min(s0, s1), 0.0);
    if (overlap < options.min_overlap * std::min(la, lb)) return kInf;
    const double e = PairError(h, h_inv_t, segments0[i], b);
    return e <= options.max_distance_px ? e : kInf;
  };
  std::vector<int> best1(segments0.size(), -1), best0(segments1.size(), -1);
  std::vector<double> err1(segments0.size(), kInf), err0(segments1.size(), kInf);
  for (size_t i = 0; i < segments0.size(); ++i)
    for (size_t j = 0; j < segments1.size(); ++j) {
      const double e = candidate(i, j);
      if (e < err1[i]) {
        err1[i] = e;
        best1[i] = static_cast<int>(j);
      }
      if (e < err0[j]) {
        err0[j] = e;
        best0[j] = static_cast<int>(i);
      }
    }
  std::vector<LineMatch> out;
  for (size_t i = 0; i < segments0.size(); ++i) {
    const int j = best1[i];
    if (j >= 0 && best0[static_cast<size_t>(j)] == static_cast<int>(i))
      out.push_back({static_cast<int>(i), j, err1[i]});
  }
  return out;
}

Result<RobustHomography> EstimateLineHomographyLmeds(const std::vector<LineSegment>& segments0,
                                                     const std::vector<LineSegment>& segments1,
                                                     const std::vector<LineMatch>& matches,
                                                     const RobustHomographyOptions& o) {
  for (const LineMatch& m : matches) {
    if (m.index0 < 0 || m.index1 < 0 || m.index0 >= static_cast<int>(segments0.size()) ||
        m.index1 >= static_cast<int>(segments1.size()))
      return MakeError(Errc::kInvalidArgument, "line LMedS: match index out of range");
    const auto& a = segments0[static_cast<size_t>(m.index0)];
    const auto& b = segments1[static_cast<size_t>(m.index1)];
    if (!a.p0.allFinite() || !a.p1.allFinite() || !b.p0.allFinite() || !b.p1.allFinite())
      return MakeError(Errc::kNonFinite, "line LMedS: non-finite segment");
  }
  if (o.min_inliers < 4 || o.lmeds_trials < 1 || !(o.lmeds_percentile > 0.0 && o.lmeds_percentile < 1.0) ||
      !(o.lmeds_reject_factor > 0.0) || !(o.max_median_px > 0.0))
    return MakeError(Errc::kInvalidArgument, "line LMedS: options out of range");

  RobustHomography r;
  r.num_matches = static_cast<int>(matches.size());
  r.inlier_mask.assign(matches.size(), 0);
  if (static_cast<int>(matches.size()) < std::max(4, o.min_inliers)) {
    r.status = PairStatus::kTooFewMatches;
    r.reason = std::to_string(matches.size()) + " line matches, fewer than min_inliers = " +
               std::to_string(std::max(4, o.min_inliers));
    return r;
  }
  std::vector<Eigen::Vector4d> mids;
  std::vector<LineCorrespondence> corr;
  for (const LineMatch& m : matches) {
    const auto& a = segments0[static_cast<size_t>(m.index0)];
    const auto& b = segments1[static_cast<size_t>(m.index1)];
    mids.emplace_back(a.Midpoint().x(), a.Midpoint().y(), b.Midpoint().x(), b.Midpoint().y());
    corr.push_back({a.Line(), b.Line()});
  }
  auto errors_of = [&](const Eigen::Matrix3d& h, std::vector<double>* e) {
    const Eigen::Matrix3d h_inv = h.inverse();
    const Eigen::Matrix3d h_inv_t = h_inv.transpose();
    for (size_t i = 0; i < matches.size(); ++i)
      (*e)[i] = PairError(h, h_inv_t, segments0[static_cast<size_t>(matches[i].index0)],
                          segments1[static_cast<size_t>(matches[i].index1)]);
  };
  const auto sets = QuadrantPartition(mids);
  std::mt19937_64 rng(o.seed);
  std::vector<double> errors(matches.size()), best_errors;
  double best = kInf;
  for (int trial = 0; trial < o.lmeds_trials; ++trial) {
    std::array<LineCorrespondence, 4> sample;
    for (size_t q = 0; q < 4; ++q) {
      std::uniform_int_distribution<size_t> pick(0, sets[q].size() - 1);
      sample[q] = corr[static_cast<size_t>(sets[q][pick(rng)])];
    }
    auto h = FitHomographyFromLines(sample);
    if (!h) continue;
    errors_of(*h, &errors);
    std::vector<double> sorted = errors;
    const size_t k = std::min(sorted.size() - 1,
                              static_cast<size_t>(std::floor(o.lmeds_percentile * (sorted.size() - 1) + 0.5)));
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(k), sorted.end());
    if (sorted[k] < best) {
      best = sorted[k];
      best_errors = errors;
    }
  }
  if (best_errors.empty()) {
    r.status = PairStatus::kDegenerate;
    r.reason = "every minimal set of four lines was degenerate (concurrent or repeated lines)";
    return r;
  }
  r.median_error_px = best;
  const double threshold = std::max(o.lmeds_reject_factor * best, o.lmeds_min_threshold_px);
  std::vector<LineCorrespondence> inliers;
  for (size_t i = 0; i < matches.size(); ++i)
    if (best_errors[i] <= threshold) {
      r.inlier_mask[i] = 1;
      inliers.push_back(corr[i]);
    }
  r.num_inliers = static_cast<int>(inliers.size());
  auto h = FitHomographyFromLines(inliers);
  if (!h) {
    r.status = PairStatus::kDegenerate;
    r.reason = "final fit over the inlier lines failed: " + h.error().ToString();
    return r;
  }
  r.h_1_from_0 = *h;
  errors_of(r.h_1_from_0, &errors);
  double sum_sq = 0.0;
  for (size_t i = 0; i < matches.size(); ++i)
    if (r.inlier_mask[i]) sum_sq += errors[i] * errors[i];
  r.inlier_rms_px = r.num_inliers > 0 ? std::sqrt(sum_sq / r.num_inliers) : 0.0;
  r.inlier_ratio = static_cast<double>(r.num_inliers) / r.num_matches;

  Box box{0.0, 0.0, double(o.image_size.width), double(o.image_size.height)};
  if (o.image_size.width <= 0 || o.image_size.height <= 0) {
    box = {kInf, kInf, -kInf, -kInf};
    for (const auto& m : mids) {
      box.u0 = std::min(box.u0, m(0));
      box.v0 = std::min(box.v0, m(1));
      box.u1 = std::max(box.u1, m(0));
      box.v1 = std::max(box.v1, m(1));
    }
  }
  constexpr int kGrid = 4;
  std::array<bool, kGrid * kGrid> hit{};
  for (size_t i = 0; i < mids.size(); ++i) {
    if (!r.inlier_mask[i]) continue;
    const int cx = std::clamp(static_cast<int>((mids[i](0) - box.u0) / std::max(box.u1 - box.u0, 1e-9) * kGrid), 0, kGrid - 1);
    const int cy = std::clamp(static_cast<int>((mids[i](1) - box.v0) / std::max(box.v1 - box.v0, 1e-9) * kGrid), 0, kGrid - 1);
    hit[static_cast<size_t>(cy * kGrid + cx)] = true;
  }
  r.coverage = static_cast<double>(std::count(hit.begin(), hit.end(), true)) / (kGrid * kGrid);
  r.quality = r.inlier_ratio * r.coverage;
  for (double u : {box.u0, box.u1})
    for (double v : {box.v0, box.v1})
      r.max_corner_motion_px = std::max(r.max_corner_motion_px, TransferError(r.h_1_from_0, Eigen::Vector4d(u, v, u, v)));

  if (best > o.max_median_px) {
    r.status = PairStatus::kNoConsensus;
    r.reason = "least median line error " + std::to_string(best) + " px exceeds max_median_px = " +
               std::to_string(o.max_median_px);
  } else if (r.num_inliers < o.min_inliers) {
    r.status = PairStatus::kTooFewInliers;
    r.reason = std::to_string(r.num_inliers) + " of " + std::to_string(r.num_matches) +
               " line matches are inliers, fewer than min_inliers = " + std::to_string(o.min_inliers);
  } else if (r.max_corner_motion_px < o.near_identity_px) {
    r.status = PairStatus::kNearIdentity;
    r.reason = "near-identity homography: no image corner moves more than " +
               std::to_string(r.max_corner_motion_px) + " px";
  }
  return r;
}

}  // namespace ptzcal::calib::vision
