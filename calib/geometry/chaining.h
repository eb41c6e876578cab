// Transforms from a reference image to every image of a set that is not all mutually overlapping
// (Hartley, "Self-calibration of stationary cameras", Section 5.2).
//
// Hartley's ordering rule: the reference J_0 is the image with the most matches; then J_{i+1} is
// the image with the most matches with the already placed images J_0..J_i. The transform of a
// newly placed image j is estimated from ALL its matches with placed images k: a match
// u^k <-> u^j is carried back to the reference as P_k^-1 u^k <-> u^j, and P_j (x_j ~ P_j x_0) is
// the DLT of those pairs. ChainHomographies() applies the same ordering when only pairwise
// homographies are known: P_j = H_{j<-k} P_k through the placed neighbour k with the most matches.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "calib/core/error.h"

namespace ptzcal::calib {

// Point matches between images a and b, rows (u_a, v_a, u_b, v_b). Either order of a and b.
struct ImagePairMatches {
  int image_a = 0;
  int image_b = 0;
  std::vector<Eigen::Vector4d> points;
};

// A known homography between two images: x_to ~ to_from_from x_from. num_matches is the weight
// Hartley's ordering rule uses (the number of matches it was estimated from).
struct PairwiseHomography {
  int from = 0;
  int to = 0;
  Eigen::Matrix3d to_from_from = Eigen::Matrix3d::Identity();
  int num_matches = 0;
  // Optional first-order covariance of vec(det-normalised to_from_from), column-major
  // (HomographyCovariance in homography.h). Chaining ignores it; CalibrateRotatingWeighted
  // (hartley_rotating.h) weights its equations by it.
  std::optional<Eigen::Matrix<double, 9, 9>> covariance;
};

struct ChainOptions {
  int reference = -1;  // image index of J_0; -1 = Hartley's choice (the image with most matches)
  int min_matches = 4;  // an image needs at least this many matches with placed images
};

struct ChainedTransform {
  Eigen::Matrix3d h_from_ref = Eigen::Matrix3d::Identity();  // x_image ~ H x_ref, det(H) = 1
  // Placed images whose matches (or homographies) were used, in placement order.
  std::vector<int> linked_images;
  // reference, ..., image: the chain through the strongest link at each step (the path a
  // composition of pairwise homographies follows; with point matches, one of the links used).
  std::vector<int> path;
  int num_matches = 0;  // matches used for this transform (0 for the reference)
  double rms_transfer_px = 0.0;  // RMS one-way transfer error over those matches (points only)
};

struct ChainResult {
  int reference = 0;
  std::vector<int> order;  // Hartley order of the placed images; order[0] == reference
  // Indexed by image; nullopt for images that could not be reached (see `unreachable`).
  std::vector<std::optional<ChainedTransform>> transforms;
  std::vector<int> unreachable;
  std::vector<std::string> unreachable_reasons;  // parallel to `unreachable`
};

// Errors: kInvalidArgument (num_images < 1, an image index out of range, a pair of an image with
// itself, a reference out of range), kNonFinite (NaN/inf in a match). Images that cannot be
// reached (too few matches, a degenerate DLT) are listed in `unreachable`, not an error.
Result<ChainResult> ChainTransforms(int num_images, std::span<const ImagePairMatches> matches,
                                    const ChainOptions& options = {});

// The same ordering over a graph of pairwise homographies. Errors as ChainTransforms, plus
// kDegenerateInput for a singular homography.
Result<ChainResult> ChainHomographies(int num_images, std::span<const PairwiseHomography> edges,
                                      const ChainOptions& options = {});

}  // namespace ptzcal::calib
