// The 9-frame 640x480 pan-tilt set end to end (detect, match, homography, solve;
// wall and process CPU time), its accuracy against ground truth, and OpenCV's stitching
// estimators (cv::detail::HomographyBasedEstimator, then BundleAdjusterRay) on the same matches,
// side by side. Prints a table; medians over --reps runs (default 5).
#include <opencv2/stitching/detail/matchers.hpp>
#include <opencv2/stitching/detail/motion_estimators.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <time.h>
#include <vector>

#include "calib/imagecal/image_selfcal.h"
#include "calib/imagecal/synthetic_sets.h"

namespace {

using namespace ptzcal::calib;

double Cpu() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}
double Wall() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }
double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

struct CvRun {
  bool ok = false;
  double focal = 0.0, wall_s = 0.0, cpu_s = 0.0, max_angle_err_deg = 0.0;
};

// The frames' rotations relative to frame 0 against the truth (the angle of R_est^T R_true).
double AngleErrorDeg(const Eigen::Matrix3d& est_rel, const Eigen::Matrix3d& true_rel) {
  const Eigen::AngleAxisd aa(est_rel.transpose() * true_rel);
  return aa.angle() * 180.0 / M_PI;
}

CvRun RunOpenCv(const ImageSelfCalResult& r, const SyntheticSet& set) {
  const int n = static_cast<int>(set.frames.size());
  std::vector<cv::detail::ImageFeatures> features(n);
  for (int i = 0; i < n; ++i) {
    features[i].img_idx = i;
    features[i].img_size = set.frames[i].grey.size();
    features[i].keypoints = r.features[i].keypoints;
    r.features[i].descriptors.copyTo(features[i].descriptors);
  }
  std::vector<cv::detail::MatchesInfo> pairwise(static_cast<size_t>(n) * n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      pairwise[i * n + j].src_img_idx = -1;
      pairwise[i * n + j].dst_img_idx = -1;
    }
  for (const ImagePairReport& p : r.pairs) {
    if (p.status != vision::PairStatus::kOk) continue;
    for (int dir = 0; dir < 2; ++dir) {
      cv::detail::MatchesInfo& mi = pairwise[dir == 0 ? p.from * n + p.to : p.to * n + p.from];
      mi.src_img_idx = dir == 0 ? p.from : p.to;
      mi.dst_img_idx = dir == 0 ? p.to : p.from;
      for (const vision::Match& m : p.inlier_matches)
        mi.matches.emplace_back(dir == 0 ? m.index0 : m.index1, dir == 0 ? m.index1 : m.index0, static_cast<float>(m.distance));
      mi.inliers_mask.assign(mi.matches.size(), 1);
      mi.num_inliers = static_cast<int>(mi.matches.size());
      // OpenCV's keypoints are ours minus 0.5: H_cv = T^-1 H T with T a shift by 0.5.
      Eigen::Matrix3d t = Eigen::Matrix3d::Identity();
      t(0, 2) = t(1, 2) = 0.5;
      Eigen::Matrix3d h = t.inverse() * p.h_to_from_from * t;
      if (dir == 1) h = h.inverse().eval();
      mi.H = cv::Mat(3, 3, CV_64F);
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) mi.H.at<double>(a, b) = h(a, b);
      mi.confidence = mi.num_inliers / (8 + 0.3 * mi.matches.size());
    }
  }
  CvRun out;
  const double w0 = Wall(), c0 = Cpu();
  std::vector<cv::detail::CameraParams> cameras;
  cv::detail::HomographyBasedEstimator estimator;
  if (!estimator(features, pairwise, cameras)) return out;
  for (auto& c : cameras) c.R.convertTo(c.R, CV_32F);
  cv::Ptr<cv::detail::BundleAdjusterBase> adjuster = cv::makePtr<cv::detail::BundleAdjusterRay>();
  adjuster->setConfThresh(0.5);
  if (!(*adjuster)(features, pairwise, cameras)) return out;
  out.wall_s = Wall() - w0;
  out.cpu_s = Cpu() - c0;
  out.ok = true;
  double fsum = 0.0;
  for (const auto& c : cameras) fsum += c.focal;
  out.focal = fsum / n;
  // OpenCV's R maps camera to world; relative to camera 0.
  auto eig = [](const cv::Mat& m) {
    Eigen::Matrix3d e;
    cv::Mat d;
    m.convertTo(d, CV_64F);
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) e(a, b) = d.at<double>(a, b);
    return e;
  };
  const Eigen::Matrix3d r0 = eig(cameras[0].R);
  for (int i = 1; i < n; ++i)
    out.max_angle_err_deg = std::max(out.max_angle_err_deg, AngleErrorDeg(r0.transpose() * eig(cameras[i].R), set.truth[i].ref_from_cam));
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  int reps = 5;
  for (int i = 1; i + 1 < argc; ++i)
    if (std::strcmp(argv[i], "--reps") == 0) reps = std::max(1, std::atoi(argv[i + 1]));
  SyntheticSetOptions so;
  SyntheticZoomSetting s;
  s.intrinsics = Intrinsics::SquarePixels(1000.0, 328.0, 235.0);
  s.distortion = Distortion::Identity(DistortionModel::kPoly);
  s.distortion.coeffs[0] = -0.05;
  s.offsets_fov = GridOffsets(0.45, 0.45);
  so.settings = {s};
  so.noise_sigma = 2.0;
  so.seed = 5;
  auto set = RenderSyntheticSet(so);
  if (!set) {
    std::fprintf(stderr, "render: %s\n", set.error().message.c_str());
    return 1;
  }
  std::vector<double> det, det_c, mat, mat_c, hom, hom_c, sol, sol_c, tot, tot_c, cv_w, cv_c;
  double our_focal = 0.0, our_angle = 0.0, cv_focal = 0.0, cv_angle = 0.0;
  int pairs_tried = 0, pairs_ok = 0, tracks = 0, observations = 0, iterations = 0;
  bool cv_ok = true;
  for (int rep = 0; rep < reps; ++rep) {
    const double w0 = Wall(), c0 = Cpu();
    auto r = SelfCalibrateFromImages(set->frames, ImageSelfCalOptions{});
    const double w1 = Wall(), c1 = Cpu();
    if (!r) {
      std::fprintf(stderr, "selfcal: %s\n", r.error().message.c_str());
      return 1;
    }
    det.push_back(r->timing.detect_s), det_c.push_back(r->timing.detect_cpu_s);
    mat.push_back(r->timing.match_s), mat_c.push_back(r->timing.match_cpu_s);
    hom.push_back(r->timing.homography_s), hom_c.push_back(r->timing.homography_cpu_s);
    sol.push_back(r->timing.solve_s), sol_c.push_back(r->timing.solve_cpu_s);
    tot.push_back(w1 - w0), tot_c.push_back(c1 - c0);
    if (!r->bundle) {
      std::fprintf(stderr, "selfcal: %s\n", r->result.error.c_str());
      return 1;
    }
    our_focal = r->bundle->intrinsics[0].fx;
    pairs_tried = static_cast<int>(r->pairs.size());
    pairs_ok = static_cast<int>(std::count_if(r->pairs.begin(), r->pairs.end(),
                                              [](const ImagePairReport& p) { return p.status == vision::PairStatus::kOk; }));
    tracks = r->num_tracks;
    observations = r->num_observations;
    iterations = r->bundle->iterations;
    our_angle = 0.0;
    for (size_t b = 0; b < r->bundle_frames.size(); ++b)
      our_angle = std::max(our_angle, AngleErrorDeg(r->bundle->frames[b].ref_from_cam, set->truth[r->bundle_frames[b]].ref_from_cam));
    const CvRun c = RunOpenCv(*r, *set);
    cv_ok = cv_ok && c.ok;
    cv_w.push_back(c.wall_s), cv_c.push_back(c.cpu_s);
    cv_focal = c.focal, cv_angle = c.max_angle_err_deg;
  }
  const double f_true = s.intrinsics.fx;
  std::printf("9-frame 640x480 pan-tilt set, f = %.0f px, k1 = %.2f, noise sigma 2; medians of %d runs\n\n", f_true,
              s.distortion.coeffs[0], reps);
  std::printf("pairs matched %d (%d registered), %d tracks, %d observations, %d bundle iterations\n\n",
              pairs_tried, pairs_ok, tracks, observations, iterations);
  std::printf("%-34s %10s %10s\n", "stage (ours)", "wall s", "cpu s");
  std::printf("%-34s %10.4f %10.4f\n", "detect (SIFT)", Median(det), Median(det_c));
  std::printf("%-34s %10.4f %10.4f\n", "match", Median(mat), Median(mat_c));
  std::printf("%-34s %10.4f %10.4f\n", "homography (LMedS)", Median(hom), Median(hom_c));
  std::printf("%-34s %10.4f %10.4f\n", "solve (closed form + bundle)", Median(sol), Median(sol_c));
  std::printf("%-34s %10.4f %10.4f   (target < 1.5 s)\n\n", "end to end", Median(tot), Median(tot_c));
  std::printf("%-34s %10s %10s %12s %14s\n", "on the same matches", "wall s", "cpu s", "focal err %", "max rot err deg");
  std::printf("%-34s %10.4f %10.4f %12.4f %14.4f\n", "ours: solve stage", Median(sol), Median(sol_c),
              100.0 * std::abs(our_focal / f_true - 1.0), our_angle);
  if (cv_ok)
    std::printf("%-34s %10.4f %10.4f %12.4f %14.4f\n", "OpenCV HomographyBased+BARay", Median(cv_w), Median(cv_c),
                100.0 * std::abs(cv_focal / f_true - 1.0), cv_angle);
  else
    std::printf("OpenCV's estimators failed on these matches\n");
  return 0;
}
