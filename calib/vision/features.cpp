#include "calib/vision/features.h"

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <opencv2/core/hal/hal.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "calib/core/camera_model.h"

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
  if (!(options.max_detection_pixels >= 0.0)) return MakeError(Errc::kInvalidArgument, "max_detection_pixels must be >= 0");
  // The detection image: halved by exact 2x2 means while too large (odd last rows/columns are
  // dropped, which keeps the map between the two exact).
  cv::Mat detect_on = *grey;
  int scale = 1;
  while (options.max_detection_pixels > 0.0 && static_cast<double>(detect_on.total()) > options.max_detection_pixels &&
         detect_on.cols >= 64 && detect_on.rows >= 64) {
    cv::Mat half;
    cv::resize(detect_on(cv::Rect(0, 0, detect_on.cols / 2 * 2, detect_on.rows / 2 * 2)), half,
               cv::Size(detect_on.cols / 2, detect_on.rows / 2), 0, 0, cv::INTER_AREA);
    detect_on = half;
    scale *= 2;
  }
  Features f;
  f.detector = options.detector;
  switch (options.detector) {
    case DetectorType::kSift: {
      auto sift = cv::SIFT::create(options.max_features);
      if (!options.sift_descriptors_one_octave_up) {
        sift->detectAndCompute(detect_on, cv::noArray(), f.keypoints, f.descriptors);
        break;
      }
      sift->detect(detect_on, f.keypoints);
      if (f.keypoints.empty()) break;
      // The keypoint relabelled one octave up, layer 0 (OpenCV's packing: octave in the low
      // byte, layer in the next): cv::SIFT samples the descriptor there, over a window of the
      // keypoint's own size (kp.size), at a quarter of the pixels.
      std::vector<cv::KeyPoint> coarse = f.keypoints;
      for (cv::KeyPoint& kp : coarse) {
        int octave = kp.octave & 255;
        octave = octave < 128 ? octave : (-128 | octave);
        kp.octave = (octave + 1) & 255;
      }
      sift->compute(detect_on, coarse, f.descriptors);
      if (coarse.size() != f.keypoints.size()) {  // cv::SIFT keeps provided keypoints; be sure
        f.keypoints = std::move(coarse);
        for (cv::KeyPoint& kp : f.keypoints) kp.octave = (((kp.octave & 255) - 1) & 255);
      }
      break;
    }
    case DetectorType::kOrb: {
      auto orb = cv::ORB::create(options.max_features, kOrbScaleFactor);
      orb->detectAndCompute(detect_on, cv::noArray(), f.keypoints, f.descriptors);
      break;
    }
    case DetectorType::kAkaze: {
      auto akaze = cv::AKAZE::create();
      akaze->setThreshold(options.akaze_threshold);
      akaze->detect(detect_on, f.keypoints);
      cv::KeyPointsFilter::retainBest(f.keypoints, options.max_features);
      if (!f.keypoints.empty()) akaze->compute(detect_on, f.keypoints, f.descriptors);
      break;
    }
  }
  f.points.reserve(f.keypoints.size());
  for (cv::KeyPoint& kp : f.keypoints) {
    const cv::Point2d p = UnbiasedKeypoint(kp, options.detector, detect_on.size(), kOrbScaleFactor);
    // Pixel k of the detection image is the mean of input pixels scale*k .. scale*k + scale - 1:
    // in the project's convention (corners at integers) a plain scaling.
    f.points.push_back(scale * FromOpenCvPixel({p.x, p.y}));
    if (scale > 1) {
      const Eigen::Vector2d raw = ToOpenCvPixel(scale * FromOpenCvPixel({kp.pt.x, kp.pt.y}));
      kp.pt = cv::Point2f(static_cast<float>(raw.x()), static_cast<float>(raw.y()));
      kp.size *= static_cast<float>(scale);
    }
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

Result<std::vector<Match>> MatchFeaturesGuided(const Features& f0, const Features& f1,
                                               const Eigen::Matrix3d& h_1_from_0, double radius_px,
                                               const MatchOptions& options) {
  if (f0.detector != f1.detector)
    return MakeError(Errc::kInvalidArgument, "features from different detectors cannot be matched");
  if (!(options.ratio > 0.0 && options.ratio <= 1.0))
    return MakeError(Errc::kInvalidArgument, "ratio must be in (0, 1]");
  if (!h_1_from_0.allFinite())
    return MakeError(Errc::kInvalidArgument, "the guiding homography is not finite");
  if (!(radius_px > 0.0 && std::isfinite(radius_px)))
    return MakeError(Errc::kInvalidArgument, "the guided-matching radius must be positive");
  std::vector<Match> out;
  const int n0 = static_cast<int>(f0.points.size());
  const int n1 = static_cast<int>(f1.points.size());
  if (n0 < 1 || n1 < 1 || f0.descriptors.rows != n0 || f1.descriptors.rows != n1 ||
      f0.descriptors.cols != f1.descriptors.cols || f0.descriptors.type() != f1.descriptors.type())
    return out;
  const bool l2 = f0.detector == DetectorType::kSift;
  if (l2 && f0.descriptors.type() != CV_32F)
    return MakeError(Errc::kInvalidArgument, "SIFT descriptors must be CV_32F");
  if (!l2 && f0.descriptors.type() != CV_8U)
    return MakeError(Errc::kInvalidArgument, "binary descriptors must be CV_8U");
  const int dim = f0.descriptors.cols;
  auto distance = [&](int i, int j) -> double {
    if (l2) return std::sqrt(cv::hal::normL2Sqr_(f0.descriptors.ptr<float>(i), f1.descriptors.ptr<float>(j), dim));
    return cv::hal::normHamming(f0.descriptors.ptr<uchar>(i), f1.descriptors.ptr<uchar>(j), dim);
  };

  // A grid of cells one radius wide over f1's points: the candidates of a prediction are in the
  // 3 x 3 cells around it.
  double min_u = f1.points[0].x(), min_v = f1.points[0].y(), max_u = min_u, max_v = min_v;
  for (const Eigen::Vector2d& p : f1.points) {
    min_u = std::min(min_u, p.x()), max_u = std::max(max_u, p.x());
    min_v = std::min(min_v, p.y()), max_v = std::max(max_v, p.y());
  }
  const int cols = std::max(1, static_cast<int>((max_u - min_u) / radius_px) + 1);
  const int rows = std::max(1, static_cast<int>((max_v - min_v) / radius_px) + 1);
  std::vector<int> cell_start(static_cast<size_t>(cols) * rows + 1, 0), cell_of(static_cast<size_t>(n1));
  for (int j = 0; j < n1; ++j) {
    const int cu = static_cast<int>((f1.points[j].x() - min_u) / radius_px);
    const int cv_ = static_cast<int>((f1.points[j].y() - min_v) / radius_px);
    cell_of[j] = cv_ * cols + cu;
    ++cell_start[static_cast<size_t>(cell_of[j]) + 1];
  }
  for (size_t c = 1; c < cell_start.size(); ++c) cell_start[c] += cell_start[c - 1];
  std::vector<int> cell_items(static_cast<size_t>(n1));
  {
    std::vector<int> fill(cell_start.begin(), cell_start.end() - 1);
    for (int j = 0; j < n1; ++j) cell_items[static_cast<size_t>(fill[cell_of[j]]++)] = j;
  }

  struct Best {
    int index = -1;
    double distance = std::numeric_limits<double>::infinity();
  };
  std::vector<Best> forward(static_cast<size_t>(n0)), second(static_cast<size_t>(n0)), backward(static_cast<size_t>(n1));
  const double r2 = radius_px * radius_px;
  for (int i = 0; i < n0; ++i) {
    const Eigen::Vector3d q = h_1_from_0 * f0.points[i].homogeneous();
    if (!(q.z() > 0.0)) continue;
    const Eigen::Vector2d p = q.hnormalized();
    if (!p.allFinite()) continue;
    const double fu = std::floor((p.x() - min_u) / radius_px), fv = std::floor((p.y() - min_v) / radius_px);
    if (fu < -1.0 || fv < -1.0 || fu > cols || fv > rows) continue;
    const int cu = static_cast<int>(fu), cv_ = static_cast<int>(fv);
    for (int y = std::max(0, cv_ - 1); y <= std::min(rows - 1, cv_ + 1); ++y) {
      for (int x = std::max(0, cu - 1); x <= std::min(cols - 1, cu + 1); ++x) {
        const int c = y * cols + x;
        for (int k = cell_start[c]; k < cell_start[c + 1]; ++k) {
          const int j = cell_items[static_cast<size_t>(k)];
          if ((f1.points[j] - p).squaredNorm() > r2) continue;
          const double d = distance(i, j);
          if (d < forward[i].distance) {
            second[i] = forward[i];
            forward[i] = {j, d};
          } else if (d < second[i].distance) {
            second[i] = {j, d};
          }
          if (d < backward[j].distance) backward[j] = {i, d};
        }
      }
    }
  }
  for (int i = 0; i < n0; ++i) {
    const Best& b = forward[i];
    if (b.index < 0) continue;
    if (second[i].index >= 0 && !(b.distance < options.ratio * second[i].distance)) continue;
    if (options.mutual && backward[b.index].index != i) continue;
    out.push_back({i, b.index, b.distance});
  }
  return out;
}

Features StrongestFeatures(const Features& f, int n, std::vector<int>* index) {
  std::vector<int> order(f.keypoints.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return f.keypoints[a].response > f.keypoints[b].response; });
  if (n >= 0 && static_cast<size_t>(n) < order.size()) {
    // Spread over an 8 x 8 grid on the features' bounding box: at most n / 64 (rounded up) per
    // cell in a first pass, the rest by response. Pure response order crowds the subset into
    // the most contrasted region, which may be one object (a moving one, say).
    float min_x = f.keypoints[0].pt.x, max_x = min_x, min_y = f.keypoints[0].pt.y, max_y = min_y;
    for (const cv::KeyPoint& k : f.keypoints) {
      min_x = std::min(min_x, k.pt.x), max_x = std::max(max_x, k.pt.x);
      min_y = std::min(min_y, k.pt.y), max_y = std::max(max_y, k.pt.y);
    }
    constexpr int kGrid = 8;
    const float cw = std::max(1e-3f, (max_x - min_x) / kGrid), ch = std::max(1e-3f, (max_y - min_y) / kGrid);
    const int quota = (n + kGrid * kGrid - 1) / (kGrid * kGrid);
    std::vector<int> per_cell(kGrid * kGrid, 0), picked, rest;
    for (int i : order) {
      const cv::Point2f& p = f.keypoints[i].pt;
      const int cx = std::min(kGrid - 1, static_cast<int>((p.x - min_x) / cw));
      const int cy = std::min(kGrid - 1, static_cast<int>((p.y - min_y) / ch));
      if (static_cast<int>(picked.size()) < n && per_cell[cy * kGrid + cx] < quota) {
        ++per_cell[cy * kGrid + cx];
        picked.push_back(i);
      } else {
        rest.push_back(i);
      }
    }
    for (size_t k = 0; k < rest.size() && static_cast<int>(picked.size()) < n; ++k) picked.push_back(rest[k]);
    std::stable_sort(picked.begin(), picked.end(),
                     [&](int a, int b) { return f.keypoints[a].response > f.keypoints[b].response; });
    order = std::move(picked);
  }
  Features s;
  s.detector = f.detector;
  s.keypoints.reserve(order.size());
  s.points.reserve(order.size());
  if (!f.descriptors.empty()) s.descriptors.create(static_cast<int>(order.size()), f.descriptors.cols, f.descriptors.type());
  for (size_t k = 0; k < order.size(); ++k) {
    const int i = order[k];
    s.keypoints.push_back(f.keypoints[i]);
    if (static_cast<size_t>(i) < f.points.size()) s.points.push_back(f.points[i]);
    if (!f.descriptors.empty()) f.descriptors.row(i).copyTo(s.descriptors.row(static_cast<int>(k)));
  }
  if (index != nullptr) *index = std::move(order);
  return s;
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
    const Eigen::Vector2d a = FromOpenCvPixel({corners[i].x, corners[i].y});
    const Eigen::Vector2d b = FromOpenCvPixel({p.x, p.y});
    rows.emplace_back(a.x(), a.y(), b.x(), b.y());
  }
  return rows;
}

}  // namespace ptzcal::calib::vision
