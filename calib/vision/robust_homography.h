// Robust homographies between two frames: OpenCV's USAC with the MAGSAC++
// score, and the least-median-of-squares procedure of Hartley, "Self-calibration of stationary
// cameras", Section 9: random minimal sets of four matches with one match from each of the four
// equal-sized sets NW, NE, SW, SE of the reference image (split at the median v, then each half at
// its median u), the set with the least median transfer distance d(P u_i, u'_i) is kept, matches
// whose distance exceeds three times that median are discarded, and the homography is refitted
// on the rest by the normalised DLT (homography_fit.h).
//
// Every pair gets a verdict: usable, or flagged with the reason (no features, too few matches,
// too few inliers, no consensus, near-identity motion, degenerate configuration). Nothing is
// dropped silently; the caller decides what to do with a flagged pair.
#pragma once

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "calib/core/camera_model.h"
#include "calib/core/error.h"
#include "calib/vision/features.h"

namespace ptzcal::calib::vision {

enum class RobustMethod { kMagsac, kLmeds };

constexpr std::string_view ToString(RobustMethod m) {
  return m == RobustMethod::kMagsac ? "magsac" : "lmeds";
}
std::optional<RobustMethod> ParseRobustMethod(std::string_view name);  // magsac, lmeds

enum class PairStatus {
  kOk,
  kNoFeatures,     // a frame has fewer features than a homography needs (textureless?)
  kTooFewMatches,  // fewer than 4 matches, or fewer than min_inliers
  kTooFewInliers,  // the consensus set is smaller than min_inliers
  kNoConsensus,    // LMedS: the least median exceeds max_median_px (no overlap, > 50% outliers)
  kNearIdentity,   // the frames hardly differ: no motion to calibrate from
  kDegenerate,     // every sample or the final fit was degenerate (collinear matches)
};
std::string_view ToString(PairStatus s);

struct RobustHomographyOptions {
  RobustMethod method = RobustMethod::kLmeds;
  uint64_t seed = 1;  // both methods are deterministic for a seed

  // MAGSAC++ (cv::findHomography with cv::UsacParams, score MAGSAC, sigma-consensus LO).
  // The maximum noise scale; inliers are within it. 3 px (OpenCV's RANSAC default) keeps 99.9%
  // of the inliers at a transfer-error sigma of 0.75 px; 2 px would cut 2.5% of them.
  double magsac_threshold_px = 3.0;
  int magsac_max_iterations = 5000;
  double magsac_confidence = 0.999;
  // Refit the final homography by the double-precision DLT over MAGSAC++'s inliers (OpenCV's
  // USAC computes in float32). Off: OpenCV's own final model.
  bool magsac_refit_dlt = true;

  // LMedS (Hartley Section 9).
  int lmeds_trials = 500;  // the most minimal sets drawn
  // Stop drawing once an all-inlier minimal set has been drawn with this probability, estimated
  // from the best model's inliers per quadrant (but never before lmeds_min_trials); 0 draws all
  // lmeds_trials. With few outliers (guided matches) this is a few dozen sets instead of 500.
  double lmeds_confidence = 0.9999;
  int lmeds_min_trials = 50;
  double lmeds_percentile = 0.5;      // 0.5: the median; Hartley allows e.g. 0.75
  double lmeds_reject_factor = 3.0;   // discard matches over factor * least median
  // Floor of the rejection threshold, px: for noise-free data, where the least median is
  // round-off and three times it would discard exact inliers.
  double lmeds_min_threshold_px = 1e-6;
  double max_median_px = 3.0;         // above: kNoConsensus

  // Verdicts.
  int min_inliers = 12;
  double near_identity_px = 0.5;  // kNearIdentity when no image corner moves more than this
  // Used for the near-identity test and the coverage score; when zero, the bounding box of the
  // matches in image 0 stands in.
  ImageSize image_size{0, 0};
};

struct RobustHomography {
  Eigen::Matrix3d h_1_from_0 = Eigen::Matrix3d::Identity();  // x1 ~ H x0, det 1
  std::vector<uint8_t> inlier_mask;  // one per match, 1 = inlier
  int num_matches = 0;
  int num_inliers = 0;
  double median_error_px = 0.0;  // LMedS: the least median; MAGSAC: median over all matches
  double inlier_rms_px = 0.0;    // RMS transfer error of the final H over its inliers
  double inlier_ratio = 0.0;     // num_inliers / num_matches
  double coverage = 0.0;         // fraction of a 4x4 grid over image 0 holding an inlier
  double quality = 0.0;          // inlier_ratio * coverage, in [0, 1]
  double max_corner_motion_px = 0.0;  // largest displacement of an image-0 corner under H
  int trials = 0;                     // LMedS: minimal sets drawn
  PairStatus status = PairStatus::kOk;
  std::string reason;  // empty when usable
  bool IsUsable() const { return status == PairStatus::kOk; }
};

// Errors (a broken contract, not a bad pair): kNonFinite for a NaN/inf match, kInvalidArgument
// for options out of range. A bad pair is a RobustHomography with status and reason.
Result<RobustHomography> EstimateRobustHomography(std::span<const Eigen::Vector4d> pairs,
                                                  const RobustHomographyOptions& options);

// Hartley's four equal-sized sets NW, NE, SW, SE (in that order) of the matches' image-0 points:
// split at the median v (north = smaller v), then each half at its own median u (west = smaller
// u). Sizes differ by at most one. Indices into pairs.
std::array<std::vector<int>, 4> QuadrantPartition(std::span<const Eigen::Vector4d> pairs);

// Two-stage matching of a pair: the coarse subsets (StrongestFeatures of f0 and f1, coarse_features
// each) by brute force, a robust homography from them, then every feature guided by it within
// max(guided_radius_px, 2 x lmeds_reject_factor x its least median error) (never narrower than
// what the final robust fit accepts as an inlier). The full brute-force match of f0 and f1 when
// either frame has at most coarse_features / 2 features or the coarse stage gives no usable
// homography, so that a bad pair gets its verdict from all the evidence. Errors as MatchFeatures,
// MatchFeaturesGuided and EstimateRobustHomography.
Result<std::vector<Match>> MatchTwoStage(const Features& f0, const Features& f1, const Features& coarse0,
                                         const Features& coarse1, int coarse_features, double guided_radius_px,
                                         const MatchOptions& match_options, const RobustHomographyOptions& options);

// Features, matches and the robust homography of one pair of frames, with the verdict.
struct PairRegistration {
  int num_features0 = 0;
  int num_features1 = 0;
  std::vector<Eigen::Vector4d> matches;  // rows (u0, v0, u1, v1), all of them
  RobustHomography homography;
};

// Matches f0 with f1 and estimates the homography. kNoFeatures when a side has fewer than 4
// features. Errors as MatchFeatures and EstimateRobustHomography.
Result<PairRegistration> RegisterPair(const Features& f0, const Features& f1,
                                      const MatchOptions& match_options,
                                      const RobustHomographyOptions& options);

// The same with MatchTwoStage's matches (the coarse subsets made here): the same verdict at a
// fraction of the brute-force cost for frames of thousands of features.
Result<PairRegistration> RegisterPairTwoStage(const Features& f0, const Features& f1, int coarse_features,
                                              double guided_radius_px, const MatchOptions& match_options,
                                              const RobustHomographyOptions& options);

}  // namespace ptzcal::calib::vision
