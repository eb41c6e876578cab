#include "calib/vision/features.h"

#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include <algorithm>
#include <cmath>

namespace ptzcal::calib::vision {
namespace {

constexpr float kOrbScaleFactor = 1.2f;  // OpenCV's default, spelled out: the correction needs it

Result<cv::Mat> AsGrey(const cv::Mat& image, const char* what) {
  if (image.empty()) return MakeError(Errc::kInvalidArgument, std::string(what) + " is empty");
  if (image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3))
    return MakeError(Errc::kInvalidArgument, std::string(what) + " must be CV_8UC1 or CV_8UC3");
  if (image.channels() == 1) return image;
  cv::Mat grey;
  cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  return grey;
}

// Where a keypoint really is, in OpenCV's centre convention. OpenCV 4.6 reports keypoints of
// resampled pyramid levels as level coordinate times nominal scale, but cv::resize maps pixel
// centres, not corners (level x <-> (x + 0.5) * W / W_level - 0.5 of the input):
// - SIFT doubles the image first (INTER_LINEAR) and then halves by taking every other pixel, so
//   every keypoint sits 0.25 px right of and below the true extremum whatever its octave;
// - ORB level l is cvRound(W / 1.2^l) wide, so its keypoints are off by a level-dependent amount.
// A constant offset of every point is exactly a shift of the principal point (0.25 px here,
// several of the bundle's standard deviations), so it is removed, not averaged away.
cv::Point2d UnbiasedKeypoint(const cv::KeyPoint& kp, DetectorType detector, cv::Size image,
                             double orb_scale_factor) {
  switch (detector) {
    case DetectorType::kSift:
      return {kp.pt.x - 0.25, kp.pt.y - 0.25};
    case DetectorType::kOrb: {
      if (kp.octave <= 0) return kp.pt;
      const double scale = std::pow(orb_scale_factor, kp.octave);
      const double level_w = cvRound(image.width / scale);
      const double level_h = cvRound(image.height / scale);
      return {(kp.pt.x / scale + 0.5) * (image.width / level_w) - 0.5,
              (kp.pt.y / scale + 0.5) * (image.height / level_h) - 0.5};
    }
    case DetectorType::kAkaze:
      break;  // AKAZE's nonlinear scale space keeps the input resolution at every level
  }
  return kp.pt;
}

}  // namespace

std::optional<DetectorType> ParseDetectorType(std::string_view name) {
  if (name == "sift") return DetectorType::kSift;
  if (name == "orb") return DetectorType::kOrb;
  if (name == "akaze") return DetectorType::kAkaze;
  return std::nullopt;
}

Result<Features> DetectFeatures(const cv::Mat& image, const FeatureOptions& options) {
  auto grey = AsGrey(image, "image");
  if (!grey) return std::unexpected(grey.error());
  if (options.max_features < 1) return MakeError(Errc::kInvalidArgument, "max_features must be >= 1");
  Features f;
  f.detector = options.detector;
  switch (options.detector) {
    case DetectorType::kSift: {
      auto sift = cv::SIFT::create(options.max_features);
      sift->detectAndCompute(*grey, cv::noArray(), f.keypoints, f.descriptors);
      break;
    }
    case DetectorType::kOrb: {
      auto orb = cv::ORB::create(options.max_features, kOrbScaleFactor);
      orb->detectAndCompute(*grey, cv::noArray(), f.keypoints, f.descriptors);
      break;
    }
    case DetectorType::kAkaze: {
      auto akaze = cv::AKAZE::create();
      akaze->setThreshold(options.akaze_threshold);
      akaze->detect(*grey, f.keypoints);
      cv::KeyPointsFilter::retainBest(f.keypoints, options.max_features);
      if (!f.keypoints.empty()) akaze->compute(*grey, f.keypoints, f.descriptors);
      break;
    }
  }
  f.points.reserve(f.keypoints.size());
  for (const cv::KeyPoint& kp : f.keypoints) {
    const cv::Point2d p = UnbiasedKeypoint(kp, options.detector, grey->size(), kOrbScaleFactor);
    f.points.emplace_back(p.x + 0.5, p.y + 0.5);
  }
  return f;
}

Result<std::vector<Match>> MatchFeatures(const Features& f0, const Features& f1,
                                         const MatchOptions& options) {
  if (f0.detector != f1.detector)
    return MakeError(Errc::kInvalidArgument, "features from different detectors cannot be matched");
  if (!(options.ratio > 0.0 && options.ratio <= 1.0))
    return MakeError(Errc::kInvalidArgument, "ratio must be in (0, 1]");
  std::vector<Match> out;
  if (f0.keypoints.size() < 2 || f1.keypoints.size() < 2 || f0.descriptors.empty() ||
      f1.descriptors.empty())
    return out;
  const int norm = f0.detector == DetectorType::kSift ? cv::NORM_L2 : cv::NORM_HAMMING;
  cv::BFMatcher matcher(norm, false);
  std::vector<std::vector<cv::DMatch>> forward;
  matcher.knnMatch(f0.descriptors, f1.descriptors, forward, 2);
  std::vector<int> backward_best;
  if (options.mutual) {
    std::vector<std::vector<cv::DMatch>> backward;
    matcher.knnMatch(f1.descriptors, f0.descriptors, backward, 1);
    backward_best.assign(f1.keypoints.size(), -1);
    for (const auto& b : backward)
      if (!b.empty()) backward_best[static_cast<size_t>(b[0].queryIdx)] = b[0].trainIdx;
  }
  for (const auto& m : forward) {
    if (m.size() < 2) continue;
    if (!(m[0].distance < options.ratio * m[1].distance)) continue;
    if (options.mutual && backward_best[static_cast<size_t>(m[0].trainIdx)] != m[0].queryIdx) continue;
    out.push_back({m[0].queryIdx, m[0].trainIdx, m[0].distance});
  }
  return out;
}

std::vector<Eigen::Vector4d> MatchRows(const Features& f0, const Features& f1,
                                       const std::vector<Match>& matches) {
  std::vector<Eigen::Vector4d> rows;
  rows.reserve(matches.size());
  for (const Match& m : matches) {
    const Eigen::Vector2d& a = f0.points[static_cast<size_t>(m.index0)];
    const Eigen::Vector2d& b = f1.points[static_cast<size_t>(m.index1)];
    rows.emplace_back(a.x(), a.y(), b.x(), b.y());
  }
  return rows;
}

Result<std::vector<Eigen::Vector4d>> TrackKlt(const cv::Mat& image0, const cv::Mat& image1,
                                              const KltOptions& options) {
  auto g0 = AsGrey(image0, "image 0");
  if (!g0) return std::unexpected(g0.error());
  auto g1 = AsGrey(image1, "image 1");
  if (!g1) return std::unexpected(g1.error());
  if (g0->size() != g1->size()) return MakeError(Errc::kInvalidArgument, "KLT needs two images of one size");
  if (options.max_corners < 1 || options.window_px < 3 || options.pyramid_levels < 0 ||
      !(options.quality_level > 0.0) || !(options.max_forward_backward_px > 0.0))
    return MakeError(Errc::kInvalidArgument, "KLT options out of range");
  std::vector<Eigen::Vector4d> rows;
  std::vector<cv::Point2f> corners;
  cv::goodFeaturesToTrack(*g0, corners, options.max_corners, options.quality_level,
                          options.min_distance_px);
  if (corners.empty()) return rows;
  cv::cornerSubPix(*g0, corners, cv::Size(5, 5), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 40, 0.001));
  const cv::Size window(options.window_px, options.window_px);
  const cv::TermCriteria criteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 50, 0.001);
  std::vector<cv::Point2f> tracked, back;
  std::vector<uint8_t> status, status_back;
  std::vector<float> err;
  cv::calcOpticalFlowPyrLK(*g0, *g1, corners, tracked, status, err, window, options.pyramid_levels,
                           criteria);
  cv::calcOpticalFlowPyrLK(*g1, *g0, tracked, back, status_back, err, window,
                           options.pyramid_levels, criteria);
  const float w = static_cast<float>(g0->cols);
  const float h = static_cast<float>(g0->rows);
  for (size_t i = 0; i < corners.size(); ++i) {
    if (!status[i] || !status_back[i]) continue;
    const cv::Point2f& p = tracked[i];
    if (!(p.x >= 0.0f && p.y >= 0.0f && p.x <= w - 1.0f && p.y <= h - 1.0f)) continue;
    const double fb = std::hypot(back[i].x - corners[i].x, back[i].y - corners[i].y);
    if (!(fb <= options.max_forward_backward_px)) continue;
    rows.emplace_back(corners[i].x + 0.5, corners[i].y + 0.5, p.x + 0.5, p.y + 0.5);
  }
  return rows;
}

}  // namespace ptzcal::calib::vision
