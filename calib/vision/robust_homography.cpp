#include "calib/vision/robust_homography.h"

#include <Eigen/LU>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>

#include "calib/vision/homography_fit.h"

namespace ptzcal::calib::vision {
namespace {

struct Box {
  double u0, v0, u1, v1;
};

Box ReferenceBox(std::span<const Eigen::Vector4d> pairs, const ImageSize& size) {
  if (size.width > 0 && size.height > 0) return {0.0, 0.0, double(size.width), double(size.height)};
  Box b{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
        -std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
  for (const auto& p : pairs) {
    b.u0 = std::min(b.u0, p(0));
    b.v0 = std::min(b.v0, p(1));
    b.u1 = std::max(b.u1, p(0));
    b.v1 = std::max(b.v1, p(1));
  }
  return b;
}

double MaxCornerMotion(const Eigen::Matrix3d& h, const Box& b) {
  double worst = 0.0;
  for (double u : {b.u0, b.u1})
    for (double v : {b.v0, b.v1})
      worst = std::max(worst, TransferError(h, Eigen::Vector4d(u, v, u, v)));
  return worst;
}

double Coverage(std::span<const Eigen::Vector4d> pairs, const std::vector<uint8_t>& mask, const Box& b) {
  constexpr int kGrid = 4;
  std::array<bool, kGrid * kGrid> hit{};
  const double w = std::max(b.u1 - b.u0, 1e-9);
  const double h = std::max(b.v1 - b.v0, 1e-9);
  for (size_t i = 0; i < pairs.size(); ++i) {
    if (!mask[i]) continue;
    const int cx = std::clamp(static_cast<int>((pairs[i](0) - b.u0) / w * kGrid), 0, kGrid - 1);
    const int cy = std::clamp(static_cast<int>((pairs[i](1) - b.v0) / h * kGrid), 0, kGrid - 1);
    hit[static_cast<size_t>(cy * kGrid + cx)] = true;
  }
  return static_cast<double>(std::count(hit.begin(), hit.end(), true)) / (kGrid * kGrid);
}

double Percentile(std::vector<double> values, double q) {
  const size_t k = std::min(values.size() - 1, static_cast<size_t>(std::floor(q * (values.size() - 1) + 0.5)));
  std::nth_element(values.begin(), values.begin() + static_cast<long>(k), values.end());
  return values[k];
}

void SetVerdict(RobustHomography* r, PairStatus s, std::string reason) {
  r->status = s;
  r->reason = std::move(reason);
}

// Fills the statistics of a final homography and its inlier mask, then the verdict.
void Finish(std::span<const Eigen::Vector4d> pairs, const RobustHomographyOptions& o, RobustHomography* r) {
  r->num_matches = static_cast<int>(pairs.size());
  r->num_inliers = static_cast<int>(std::count(r->inlier_mask.begin(), r->inlier_mask.end(), 1));
  double sum_sq = 0.0;
  for (size_t i = 0; i < pairs.size(); ++i)
    if (r->inlier_mask[i]) sum_sq += std::pow(TransferError(r->h_1_from_0, pairs[i]), 2);
  r->inlier_rms_px = r->num_inliers > 0 ? std::sqrt(sum_sq / r->num_inliers) : 0.0;
  r->inlier_ratio = r->num_matches > 0 ? static_cast<double>(r->num_inliers) / r->num_matches : 0.0;
  const Box box = ReferenceBox(pairs, o.image_size);
  r->coverage = Coverage(pairs, r->inlier_mask, box);
  r->quality = r->inlier_ratio * r->coverage;
  r->max_corner_motion_px = MaxCornerMotion(r->h_1_from_0, box);
  if (r->status != PairStatus::kOk) return;
  if (r->num_inliers < o.min_inliers) {
    SetVerdict(r, PairStatus::kTooFewInliers,
               std::to_string(r->num_inliers) + " of " + std::to_string(r->num_matches) +
                   " matches are inliers, fewer than min_inliers = " + std::to_string(o.min_inliers) +
                   " (little overlap, repetitive texture or wrong matches)");
    return;
  }
  if (r->max_corner_motion_px < o.near_identity_px) {
    SetVerdict(r, PairStatus::kNearIdentity,
               "near-identity homography: no image corner moves more than " +
                   std::to_string(r->max_corner_motion_px) + " px (no motion to calibrate from)");
  }
}

Result<RobustHomography> Lmeds(std::span<const Eigen::Vector4d> pairs, const RobustHomographyOptions& o) {
  RobustHomography r;
  const auto sets = QuadrantPartition(pairs);
  std::mt19937_64 rng(o.seed);
  std::vector<double> errors(pairs.size());
  double best = std::numeric_limits<double>::infinity();
  std::vector<double> best_errors;
  int degenerate = 0;
  // Adaptive stop: with one sample from each quadrant, a minimal set is all inliers with
  // probability prod_q w_q (w_q: inlier fraction of quadrant q, estimated from the best model so
  // far with the final rejection threshold), so after m trials with (1 - prod w_q)^m below
  // 1 - lmeds_confidence the least median is, with that confidence, an all-inlier model's.
  int trials_needed = o.lmeds_trials;
  auto update_trials_needed = [&](int done) {
    if (!(o.lmeds_confidence > 0.0)) return;
    const double threshold = std::max(o.lmeds_reject_factor * best, o.lmeds_min_threshold_px);
    double p_good = 1.0;
    for (size_t q = 0; q < 4; ++q) {
      int inside = 0;
      for (int i : sets[q]) inside += best_errors[static_cast<size_t>(i)] <= threshold;
      p_good *= sets[q].empty() ? 0.0 : static_cast<double>(inside) / static_cast<double>(sets[q].size());
    }
    if (!(p_good > 0.0)) return;
    const int needed = p_good >= 1.0 ? 1 : static_cast<int>(std::ceil(std::log(1.0 - o.lmeds_confidence) / std::log1p(-p_good)));
    trials_needed = std::clamp(std::max(needed, done), std::min(o.lmeds_min_trials, o.lmeds_trials), o.lmeds_trials);
  };
  for (int trial = 0; trial < trials_needed; ++trial) {
    r.trials = trial + 1;
    std::array<Eigen::Vector4d, 4> sample;
    for (size_t q = 0; q < 4; ++q) {
      std::uniform_int_distribution<size_t> pick(0, sets[q].size() - 1);
      sample[q] = pairs[static_cast<size_t>(sets[q][pick(rng)])];
    }
    auto h = FitHomography(sample);
    if (!h) {
      ++degenerate;
      continue;
    }
    for (size_t i = 0; i < pairs.size(); ++i) errors[i] = TransferError(*h, pairs[i]);
    const double med = Percentile(errors, o.lmeds_percentile);
    if (med < best) {
      best = med;
      best_errors = errors;
      update_trials_needed(trial + 1);
    }
  }
  r.inlier_mask.assign(pairs.size(), 0);
  if (best_errors.empty()) {
    SetVerdict(&r, PairStatus::kDegenerate,
               "all " + std::to_string(degenerate) + " minimal samples were degenerate (collinear matches)");
    Finish(pairs, o, &r);
    return r;
  }
  r.median_error_px = best;
  const double threshold = std::max(o.lmeds_reject_factor * best, o.lmeds_min_threshold_px);
  std::vector<Eigen::Vector4d> inliers;
  for (size_t i = 0; i < pairs.size(); ++i)
    if (best_errors[i] <= threshold) {
      r.inlier_mask[i] = 1;
      inliers.push_back(pairs[i]);
    }
  auto h = FitHomography(inliers);
  if (!h) {
    SetVerdict(&r, PairStatus::kDegenerate, "final fit over the inliers failed: " + h.error().ToString());
    Finish(pairs, o, &r);
    return r;
  }
  r.h_1_from_0 = *h;
  if (best > o.max_median_px)
    SetVerdict(&r, PairStatus::kNoConsensus,
               "least median transfer error " + std::to_string(best) + " px exceeds max_median_px = " +
                   std::to_string(o.max_median_px) +
                   " (the frames do not overlap, or more than half of the matches are wrong)");
  Finish(pairs, o, &r);
  return r;
}

Result<RobustHomography> Magsac(std::span<const Eigen::Vector4d> pairs, const RobustHomographyOptions& o) {
  RobustHomography r;
  std::vector<cv::Point2d> src, dst;
  for (const auto& p : pairs) {
    src.emplace_back(p(0), p(1));
    dst.emplace_back(p(2), p(3));
  }
  cv::UsacParams params;
  params.confidence = o.magsac_confidence;
  params.isParallel = false;
  params.loIterations = 10;
  params.loMethod = cv::LOCAL_OPTIM_SIGMA;
  params.loSampleSize = 50;
  params.maxIterations = o.magsac_max_iterations;
  params.neighborsSearch = cv::NEIGH_GRID;
  params.randomGeneratorState = static_cast<int>(o.seed & 0x7FFFFFFF);
  params.sampler = cv::SAMPLING_UNIFORM;
  params.score = cv::SCORE_METHOD_MAGSAC;
  params.threshold = o.magsac_threshold_px;
  std::vector<uint8_t> mask;
  cv::Mat h;
  try {
    h = cv::findHomography(src, dst, mask, params);
  } catch (const cv::Exception& e) {
    r.inlier_mask.assign(pairs.size(), 0);
    SetVerdict(&r, PairStatus::kDegenerate, std::string("OpenCV USAC failed: ") + e.what());
    Finish(pairs, o, &r);
    return r;
  }
  r.inlier_mask.assign(pairs.size(), 0);
  if (h.empty() || mask.size() != pairs.size()) {
    SetVerdict(&r, PairStatus::kTooFewInliers, "MAGSAC++ found no homography supported by the matches");
    Finish(pairs, o, &r);
    return r;
  }
  Eigen::Matrix3d he;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) he(i, j) = h.at<double>(i, j);
  const double det = he.determinant();
  if (!std::isfinite(det) || std::abs(det) < 1e-14 * std::pow(he.norm(), 3)) {
    SetVerdict(&r, PairStatus::kDegenerate, "MAGSAC++ returned a singular homography");
    Finish(pairs, o, &r);
    return r;
  }
  r.h_1_from_0 = he / std::cbrt(det);
  for (size_t i = 0; i < pairs.size(); ++i) r.inlier_mask[i] = mask[i] ? 1 : 0;
  if (o.magsac_refit_dlt) {
    // OpenCV's USAC works on float32 points (about 1e-5 px at these coordinates); a double
    // DLT over its inliers gives the final fit the precision the rest of the pipeline has.
    std::vector<Eigen::Vector4d> inliers;
    for (size_t i = 0; i < pairs.size(); ++i)
      if (r.inlier_mask[i]) inliers.push_back(pairs[i]);
    if (inliers.size() >= 4)
      if (auto refit = FitHomography(inliers)) r.h_1_from_0 = *refit;
  }
  std::vector<double> errors(pairs.size());
  for (size_t i = 0; i < pairs.size(); ++i) errors[i] = TransferError(r.h_1_from_0, pairs[i]);
  r.median_error_px = Percentile(errors, 0.5);
  Finish(pairs, o, &r);
  return r;
}

}  // namespace

std::optional<RobustMethod> ParseRobustMethod(std::string_view name) {
  if (name == "magsac") return RobustMethod::kMagsac;
  if (name == "lmeds") return RobustMethod::kLmeds;
  return std::nullopt;
}

std::string_view ToString(PairStatus s) {
  switch (s) {
    case PairStatus::kOk: return "ok";
    case PairStatus::kNoFeatures: return "no features";
    case PairStatus::kTooFewMatches: return "too few matches";
    case PairStatus::kTooFewInliers: return "too few inliers";
    case PairStatus::kNoConsensus: return "no consensus";
    case PairStatus::kNearIdentity: return "near identity";
    case PairStatus::kDegenerate: return "degenerate";
  }
  return "unknown";
}

std::array<std::vector<int>, 4> QuadrantPartition(std::span<const Eigen::Vector4d> pairs) {
  std::vector<int> idx(pairs.size());
  std::iota(idx.begin(), idx.end(), 0);
  // Ties broken by index so the partition does not depend on the sort implementation.
  auto by_v = [&](int a, int b) {
    const double va = pairs[static_cast<size_t>(a)](1), vb = pairs[static_cast<size_t>(b)](1);
    return va < vb || (va == vb && a < b);
  };
  auto by_u = [&](int a, int b) {
    const double ua = pairs[static_cast<size_t>(a)](0), ub = pairs[static_cast<size_t>(b)](0);
    return ua < ub || (ua == ub && a < b);
  };
  std::sort(idx.begin(), idx.end(), by_v);
  const size_t half = idx.size() / 2;
  std::vector<int> north(idx.begin(), idx.begin() + static_cast<long>(half));
  std::vector<int> south(idx.begin() + static_cast<long>(half), idx.end());
  std::sort(north.begin(), north.end(), by_u);
  std::sort(south.begin(), south.end(), by_u);
  std::array<std::vector<int>, 4> out;
  const size_t nh = north.size() / 2;
  const size_t sh = south.size() / 2;
  out[0].assign(north.begin(), north.begin() + static_cast<long>(nh));   // NW
  out[1].assign(north.begin() + static_cast<long>(nh), north.end());     // NE
  out[2].assign(south.begin(), south.begin() + static_cast<long>(sh));   // SW
  out[3].assign(south.begin() + static_cast<long>(sh), south.end());     // SE
  return out;
}

Result<RobustHomography> EstimateRobustHomography(std::span<const Eigen::Vector4d> pairs,
                                                  const RobustHomographyOptions& o) {
  for (const auto& p : pairs)
    if (!p.allFinite()) return MakeError(Errc::kNonFinite, "robust homography: non-finite match");
  if (o.min_inliers < 4) return MakeError(Errc::kInvalidArgument, "min_inliers must be >= 4");
  if (!(o.near_identity_px >= 0.0)) return MakeError(Errc::kInvalidArgument, "near_identity_px must be >= 0");
  if (o.method == RobustMethod::kLmeds) {
    if (o.lmeds_trials < 1) return MakeError(Errc::kInvalidArgument, "lmeds_trials must be >= 1");
    if (!(o.lmeds_confidence >= 0.0 && o.lmeds_confidence < 1.0) || o.lmeds_min_trials < 1)
      return MakeError(Errc::kInvalidArgument, "lmeds_confidence must be in [0, 1) and lmeds_min_trials >= 1");
    if (!(o.lmeds_percentile > 0.0 && o.lmeds_percentile < 1.0))
      return MakeError(Errc::kInvalidArgument, "lmeds_percentile must be in (0, 1)");
    if (!(o.lmeds_reject_factor > 0.0) || !(o.lmeds_min_threshold_px >= 0.0) || !(o.max_median_px > 0.0))
      return MakeError(Errc::kInvalidArgument, "LMedS thresholds must be positive");
  } else {
    if (!(o.magsac_threshold_px > 0.0) || o.magsac_max_iterations < 1 ||
        !(o.magsac_confidence > 0.0 && o.magsac_confidence < 1.0))
      return MakeError(Errc::kInvalidArgument, "MAGSAC++ options out of range");
  }
  if (pairs.size() < 4 || static_cast<int>(pairs.size()) < o.min_inliers) {
    RobustHomography r;
    r.inlier_mask.assign(pairs.size(), 0);
    r.num_matches = static_cast<int>(pairs.size());
    SetVerdict(&r, PairStatus::kTooFewMatches,
               std::to_string(pairs.size()) + " matches, fewer than min_inliers = " +
                   std::to_string(std::max(4, o.min_inliers)));
    return r;
  }
  return o.method == RobustMethod::kLmeds ? Lmeds(pairs, o) : Magsac(pairs, o);
}

Result<std::vector<Match>> MatchTwoStage(const Features& f0, const Features& f1, const Features& coarse0,
                                         const Features& coarse1, int coarse_features, double guided_radius_px,
                                         const MatchOptions& match_options, const RobustHomographyOptions& options) {
  if (coarse_features > 0 && f0.points.size() > static_cast<size_t>(coarse_features) / 2 &&
      f1.points.size() > static_cast<size_t>(coarse_features) / 2) {
    auto m = MatchFeatures(coarse0, coarse1, match_options);
    if (!m) return std::unexpected(m.error());
    const auto rows = MatchRows(coarse0, coarse1, *m);
    if (rows.size() >= 4) {
      auto h = EstimateRobustHomography(rows, options);
      if (!h) return std::unexpected(h.error());
      if (h->IsUsable()) {
        const double radius = std::max(guided_radius_px, 2.0 * options.lmeds_reject_factor * h->median_error_px);
        return MatchFeaturesGuided(f0, f1, h->h_1_from_0, radius, match_options);
      }
    }
  }
  return MatchFeatures(f0, f1, match_options);
}

namespace {

// The pair's verdict from its matches (matcher: f0, f1 -> matches).
template <typename Matcher>
Result<PairRegistration> RegisterWith(const Features& f0, const Features& f1, const RobustHomographyOptions& options,
                                      Matcher&& match) {
  PairRegistration reg;
  reg.num_features0 = static_cast<int>(f0.keypoints.size());
  reg.num_features1 = static_cast<int>(f1.keypoints.size());
  if (reg.num_features0 < 4 || reg.num_features1 < 4) {
    reg.homography.status = PairStatus::kNoFeatures;
    reg.homography.reason = "frame " + std::string(reg.num_features0 < 4 ? "0" : "1") + " has " +
                            std::to_string(std::min(reg.num_features0, reg.num_features1)) +
                            " features, a homography needs 4 (textureless or blank frame?)";
    return reg;
  }
  auto matches = match();
  if (!matches) return std::unexpected(matches.error());
  reg.matches = MatchRows(f0, f1, *matches);
  auto h = EstimateRobustHomography(reg.matches, options);
  if (!h) return std::unexpected(h.error());
  reg.homography = std::move(*h);
  return reg;
}

}  // namespace

Result<PairRegistration> RegisterPair(const Features& f0, const Features& f1, const MatchOptions& match_options,
                                      const RobustHomographyOptions& options) {
  return RegisterWith(f0, f1, options, [&] { return MatchFeatures(f0, f1, match_options); });
}

Result<PairRegistration> RegisterPairTwoStage(const Features& f0, const Features& f1, int coarse_features,
                                              double guided_radius_px, const MatchOptions& match_options,
                                              const RobustHomographyOptions& options) {
  return RegisterWith(f0, f1, options, [&] {
    return MatchTwoStage(f0, f1, StrongestFeatures(f0, coarse_features, nullptr),
                         StrongestFeatures(f1, coarse_features, nullptr), coarse_features, guided_radius_px,
                         match_options, options);
  });
}

}  // namespace ptzcal::calib::vision
