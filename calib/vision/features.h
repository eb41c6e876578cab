// Point features and matching for the image front end: OpenCV's SIFT, ORB or
// AKAZE, nearest-neighbour matching with Lowe's ratio test and a mutual (two-way) check -- the
// role of the two-way correlation matching of Hartley, "Self-calibration of stationary cameras",
// Section 9 -- and pyramidal Lucas-Kanade tracking with a forward-backward check for the small
// motions between consecutive frames of a sequence.
//
// Every point this module returns is in the project's pixel convention (origin at the top-left
// pixel corner, pixel centres at half-integers): OpenCV's keypoint coordinates (pixel centres at
// integers) plus 0.5, after removing the offset OpenCV's SIFT (+0.25 px) and ORB (per level) put
// on keypoints found on resampled pyramid levels. Match rows are (u0, v0, u1, v1), the
// convention of calib/geometry.
#pragma once

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>
#include <opencv2/core/types.hpp>

#include <optional>
#include <string_view>
#include <vector>

#include "calib/core/error.h"

namespace ptzcal::calib::vision {

enum class DetectorType { kSift, kOrb, kAkaze };

constexpr std::string_view ToString(DetectorType t) {
  switch (t) {
    case DetectorType::kSift: return "sift";
    case DetectorType::kOrb: return "orb";
    case DetectorType::kAkaze: return "akaze";
  }
  return "sift";
}
std::optional<DetectorType> ParseDetectorType(std::string_view name);  // sift, orb, akaze

struct FeatureOptions {
  DetectorType detector = DetectorType::kSift;
  int max_features = 4000;  // strongest kept (SIFT, ORB; AKAZE by its response)
  double akaze_threshold = 0.0005;
  // Detection runs on the image halved (cv::INTER_AREA, exact 2x2 means) until it has at most
  // this many pixels; points are mapped back to the input exactly. SIFT doubles its input, so a
  // 1620x1080 frame would otherwise build a float pyramid of 3240x2160 levels (about 400 MB).
  // 0: always the full image.
  double max_detection_pixels = 0.6e6;
  // SIFT: descriptors sampled one octave above the keypoint's (the keypoint's scale, blurred at
  // most 2^(2/3) more): a quarter of the pixels per descriptor (0.25 s -> 0.165 s per 640x480
  // frame), positions unchanged. Off by default: the blurred descriptors lost most registrations
  // of a set with +-1 EV exposure steps, vignetting and movers.
  bool sift_descriptors_one_octave_up = false;
};

struct Features {
  std::vector<cv::KeyPoint> keypoints;  // OpenCV convention, as detected, in input pixels
  std::vector<Eigen::Vector2d> points;  // project convention: unbiased keypoint + (0.5, 0.5)
  cv::Mat descriptors;                  // one row per keypoint (float for SIFT, binary otherwise)
  DetectorType detector = DetectorType::kSift;
};

// Errors: kInvalidArgument for an empty image or one that is not CV_8UC1/CV_8UC3, or
// max_features < 1. A textureless image is not an error here: it gives zero features, and the
// pair that uses it reports why (robust_homography.h).
Result<Features> DetectFeatures(const cv::Mat& image, const FeatureOptions& options);

struct MatchOptions {
  double ratio = 0.8;  // Lowe's ratio test: best distance < ratio * second best
  bool mutual = true;  // keep a match only if each feature is the other's best
};

struct Match {
  int index0 = 0;  // into the first Features
  int index1 = 0;  // into the second
  double distance = 0.0;
};

// Brute-force matching (L2 for SIFT, Hamming for ORB and AKAZE). Errors: kInvalidArgument when
// the two feature sets come from different detectors or ratio is not in (0, 1]. Fewer than two
// features on a side gives no matches, not an error.
Result<std::vector<Match>> MatchFeatures(const Features& f0, const Features& f1,
                                         const MatchOptions& options);

// Guided matching (Hartley & Zisserman, guided search after a first estimate): a feature of f1 is
// a candidate for a feature of f0 only when it lies within radius_px of where h_1_from_0 puts it.
// The ratio test is taken among the candidates (a lone candidate passes: the homography is the
// evidence), the mutual check over the same neighbourhoods. Costs O(n * candidates) instead of
// the O(n0 * n1) of MatchFeatures, which is what makes matching every pair of a 9-frame set fast.
// Errors: those of MatchFeatures, and kInvalidArgument for a non-finite homography or a radius
// that is not positive and finite.
Result<std::vector<Match>> MatchFeaturesGuided(const Features& f0, const Features& f1,
                                               const Eigen::Matrix3d& h_1_from_0, double radius_px,
                                               const MatchOptions& options);

// n of the strongest features of f (all of them when n >= their number), spread over the image:
// the strongest of each cell of an 8 x 8 grid first (up to n / 64 each), then the strongest of
// the rest; in decreasing response. index[k] is the position in f of the k-th one.
Features StrongestFeatures(const Features& f, int n, std::vector<int>* index);

// Rows (u0, v0, u1, v1) of the matches.
std::vector<Eigen::Vector4d> MatchRows(const Features& f0, const Features& f1,
                                       const std::vector<Match>& matches);

struct KltOptions {
  int max_corners = 2000;
  double quality_level = 0.005;
  double min_distance_px = 6.0;
  int window_px = 21;
  int pyramid_levels = 3;
  double max_forward_backward_px = 0.5;  // a track is kept when it returns within this distance
};

// Corners of frame 0 (Shi-Tomasi) tracked into frame 1 and back. Rows (u0, v0, u1, v1).
// Errors: kInvalidArgument for empty images, different sizes or types other than 8-bit.
Result<std::vector<Eigen::Vector4d>> TrackKlt(const cv::Mat& image0, const cv::Mat& image1,
                                              const KltOptions& options);

}  // namespace ptzcal::calib::vision
