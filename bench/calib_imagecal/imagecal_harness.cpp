// Self-calibration from images end to end beside OpenCV's stitching pipeline (cv::detail: SIFT
// features, BestOf2NearestMatcher, HomographyBasedEstimator, BundleAdjusterRay) on the very same
// frames in the same process: per-stage wall and CPU time, the ratio of the two, and the accuracy
// of both against ground truth (focal length, principal point, largest rotation error). Then the
// peak RSS of each pipeline alone, each case in a fresh child process (VmHWM from after the frames
// are rendered to the end, frames and libraries included), against the targets.
//
//   calib_imagecal_harness [--reps N] [--large-reps N] [--no-memory] [--opencv-large-memory]
// Cases: 9 frames at 640x480 (medians of --reps runs, default 5) and 8 frames at 1620x1080
// (--large-reps, default 0: its timing skipped). OpenCV's peak at 1620x1080 only with
// --opencv-large-memory (it takes minutes on a loaded machine).
#include <malloc.h>
#include <spawn.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/stitching/detail/matchers.hpp>
#include <opencv2/stitching/detail/motion_estimators.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "calib/core/camera_model.h"
#include "calib/imagecal/image_selfcal.h"
#include "calib/imagecal/synthetic_sets.h"

extern char** environ;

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

// /proc/self/status field in kB (VmHWM, VmRSS), -1 when missing.
long StatusKb(const char* field) {
  std::ifstream in("/proc/self/status");
  std::string line;
  const size_t n = std::strlen(field);
  while (std::getline(in, line))
    if (line.compare(0, n, field) == 0 && line.size() > n && line[n] == ':') return std::atol(line.c_str() + n + 1);
  return -1;
}

// Resets VmHWM to the current RSS (Linux 4.0+), so that the peak measured after it is the
// pipeline's, not the renderer's.
bool ResetPeakRss() {
  malloc_trim(0);
  std::ofstream out("/proc/self/clear_refs");
  out << "5";
  out.flush();
  return static_cast<bool>(out);
}

struct Case {
  const char* name;
  int width, height, frames;
  double focal_px;
};
constexpr Case kSmall{"9 frames 640x480", 640, 480, 9, 1000.0};
constexpr Case kLarge{"8 frames 1620x1080", 1620, 1080, 8, 1500.0};

struct SetWithTruth {
  SyntheticSet set;
  Intrinsics k;
  double k1 = 0.0;
};

Result<SetWithTruth> Render(const Case& c) {
  SyntheticSetOptions so;
  so.image_size = {c.width, c.height};
  SyntheticZoomSetting s;
  // The principal point a few pixels off the centre, as on a real lens.
  s.intrinsics = Intrinsics::SquarePixels(c.focal_px, 0.5 * c.width + 8.0, 0.5 * c.height - 5.0);
  s.distortion = Distortion::Identity(DistortionModel::kPoly);
  s.distortion.coeffs[0] = -0.05;
  s.offsets_fov = GridOffsets(0.45, 0.45);
  s.offsets_fov.resize(static_cast<size_t>(c.frames));
  so.settings = {s};
  so.noise_sigma = 2.0;
  so.seed = 5;
  so.panorama_width = c.width > 1000 ? 8192 : 4096;
  auto set = RenderSyntheticSet(so);
  if (!set) return std::unexpected(set.error());
  return SetWithTruth{std::move(*set), s.intrinsics, s.distortion.coeffs[0]};
}

double AngleErrorDeg(const Eigen::Matrix3d& est_rel, const Eigen::Matrix3d& true_rel) {
  return Eigen::AngleAxisd(est_rel.transpose() * true_rel).angle() * 180.0 / M_PI;
}

struct Outcome {
  bool ok = false;
  std::string error;
  double wall_s = 0.0, cpu_s = 0.0;
  double stage_s[4] = {0, 0, 0, 0};  // ours: detect, match, homography, solve; OpenCV: features, match, estimate, bundle
  double focal = 0.0, cx = 0.0, cy = 0.0, k1 = 0.0, max_rot_deg = 0.0;
  bool has_k1 = false;
  int frames_placed = 0;
};

Outcome RunOurs(const SetWithTruth& s) {
  Outcome o;
  const double w0 = Wall(), c0 = Cpu();
  auto r = SelfCalibrateFromImages(s.set.frames, ImageSelfCalOptions{});
  o.wall_s = Wall() - w0;
  o.cpu_s = Cpu() - c0;
  if (!r) {
    o.error = r.error().message;
    return o;
  }
  o.stage_s[0] = r->timing.detect_s, o.stage_s[1] = r->timing.match_s;
  o.stage_s[2] = r->timing.homography_s, o.stage_s[3] = r->timing.solve_s;
  if (!r->bundle || !r->result.ok) {
    o.error = r->result.error.empty() ? "no bundle" : r->result.error;
    return o;
  }
  o.ok = r->result.Status() == "ok";
  if (!o.ok) o.error = "status " + std::string(r->result.Status());
  const Intrinsics& k = r->bundle->intrinsics[0];
  o.focal = k.fx, o.cx = k.cx, o.cy = k.cy;
  if (!r->bundle->distortion.empty()) o.k1 = r->bundle->distortion[0].coeffs[0], o.has_k1 = true;
  o.frames_placed = static_cast<int>(r->bundle_frames.size());
  for (size_t b = 0; b < r->bundle_frames.size(); ++b)
    o.max_rot_deg = std::max(o.max_rot_deg, AngleErrorDeg(r->bundle->frames[b].ref_from_cam,
                                                          s.set.truth[static_cast<size_t>(r->bundle_frames[b])].ref_from_cam));
  return o;
}

// OpenCV's stitching_detailed sample, registration part, at full resolution (no work_megapix
// resize, so both pipelines see the same pixels): SIFT, BestOf2NearestMatcher (its default
// match_conf 0.3), the biggest component at the sample's confidence threshold 1,
// HomographyBasedEstimator, BundleAdjusterRay.
Outcome RunOpenCv(const SetWithTruth& s) {
  Outcome o;
  const int n = static_cast<int>(s.set.frames.size());
  std::vector<cv::Mat> images;
  for (const ImageFrame& f : s.set.frames) images.push_back(f.grey);
  const double w0 = Wall(), c0 = Cpu();
  std::vector<cv::detail::ImageFeatures> features;
  cv::detail::computeImageFeatures(cv::SIFT::create(), images, features);
  for (int i = 0; i < n; ++i) features[i].img_idx = i;
  const double w1 = Wall();
  std::vector<cv::detail::MatchesInfo> pairwise;
  cv::detail::BestOf2NearestMatcher matcher(false, 0.3f);
  matcher(features, pairwise);
  matcher.collectGarbage();
  const std::vector<int> kept = cv::detail::leaveBiggestComponent(features, pairwise, 1.0f);
  const double w2 = Wall();
  std::vector<cv::detail::CameraParams> cameras;
  cv::detail::HomographyBasedEstimator estimator;
  if (!estimator(features, pairwise, cameras)) {
    o.error = "HomographyBasedEstimator failed";
    return o;
  }
  for (auto& c : cameras) c.R.convertTo(c.R, CV_32F);
  const double w3 = Wall();
  cv::Ptr<cv::detail::BundleAdjusterBase> adjuster = cv::makePtr<cv::detail::BundleAdjusterRay>();
  adjuster->setConfThresh(1.0);
  const bool ba_ok = (*adjuster)(features, pairwise, cameras);
  o.wall_s = Wall() - w0;
  o.cpu_s = Cpu() - c0;
  o.stage_s[0] = w1 - w0, o.stage_s[1] = w2 - w1, o.stage_s[2] = w3 - w2, o.stage_s[3] = Wall() - w3;
  if (!ba_ok) {
    o.error = "BundleAdjusterRay failed";
    return o;
  }
  o.ok = true;
  o.frames_placed = static_cast<int>(kept.size());
  double fsum = 0.0;
  for (const auto& c : cameras) fsum += c.focal;
  o.focal = fsum / static_cast<double>(cameras.size());
  // BundleAdjusterRay does not refine the principal point: it stays where the estimator put it.
  const Eigen::Vector2d pp = FromOpenCvPixel({cameras[0].ppx, cameras[0].ppy});
  o.cx = pp.x(), o.cy = pp.y();
  auto eig = [](const cv::Mat& m) {
    Eigen::Matrix3d e;
    cv::Mat d;
    m.convertTo(d, CV_64F);
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) e(a, b) = d.at<double>(a, b);
    return e;
  };
  // OpenCV's R maps camera to world; relative to the first kept camera (frame 0 if kept).
  const Eigen::Matrix3d r0 = eig(cameras[0].R);
  const Eigen::Matrix3d t0 = s.set.truth[static_cast<size_t>(kept[0])].ref_from_cam;
  for (size_t i = 1; i < cameras.size(); ++i)
    o.max_rot_deg = std::max(o.max_rot_deg, AngleErrorDeg(r0.transpose() * eig(cameras[i].R),
                                                          t0.transpose() * s.set.truth[static_cast<size_t>(kept[i])].ref_from_cam));
  return o;
}

const Case& CaseByName(const std::string& name) { return name == "large" ? kLarge : kSmall; }

// Child: render, reset the peak, run one pipeline, print "peak_kb frames_kb wall_s ok".
int ChildMain(const std::string& pipeline, const std::string& case_name) {
  auto s = Render(CaseByName(case_name));
  if (!s) {
    std::fprintf(stderr, "render: %s\n", s.error().message.c_str());
    return 1;
  }
  const bool reset = ResetPeakRss();
  const long before_kb = StatusKb("VmRSS");
  const Outcome o = pipeline == "opencv" ? RunOpenCv(*s) : RunOurs(*s);
  std::printf("%ld %ld %.4f %d %d\n", StatusKb("VmHWM"), before_kb, o.wall_s, o.ok ? 1 : 0, reset ? 1 : 0);
  return 0;
}

struct ChildPeak {
  bool ok = false;
  long peak_kb = 0, start_kb = 0;
  double wall_s = 0.0;
  bool solved = false, reset = false;
};

ChildPeak SpawnChild(const std::string& pipeline, const std::string& case_name) {
  ChildPeak out;
  int fd[2];
  if (pipe(fd) != 0) return out;
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, fd[1], STDOUT_FILENO);
  posix_spawn_file_actions_addclose(&actions, fd[0]);
  std::string exe = "/proc/self/exe";
  std::vector<std::string> args = {"calib_imagecal_harness", "--child", pipeline, case_name};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, exe.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  close(fd[1]);
  if (rc != 0) {
    close(fd[0]);
    return out;
  }
  std::string text;
  char buf[256];
  for (ssize_t k; (k = read(fd[0], buf, sizeof buf)) > 0;) text.append(buf, static_cast<size_t>(k));
  close(fd[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  int solved = 0, reset = 0;
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0 &&
      std::sscanf(text.c_str(), "%ld %ld %lf %d %d", &out.peak_kb, &out.start_kb, &out.wall_s, &solved, &reset) == 5) {
    out.ok = true;
    out.solved = solved != 0;
    out.reset = reset != 0;
  }
  return out;
}

void PrintAccuracy(const char* who, const Outcome& o, const SetWithTruth& s) {
  if (!o.ok) {
    std::printf("  %-8s failed: %s\n", who, o.error.c_str());
    return;
  }
  std::printf("  %-8s focal err %7.3f%%   pp err (%+6.2f, %+6.2f) px   k1 %s   max rot err %.4f deg   frames %d\n", who,
              100.0 * (o.focal / s.k.fx - 1.0), o.cx - s.k.cx, o.cy - s.k.cy,
              o.has_k1 ? (std::to_string(o.k1).substr(0, 7) + " (true " + std::to_string(s.k1).substr(0, 5) + ")").c_str()
                       : "not estimated",
              o.max_rot_deg, o.frames_placed);
}

void TimeCase(const Case& c, int reps) {
  auto s = Render(c);
  if (!s) {
    std::fprintf(stderr, "render: %s\n", s.error().message.c_str());
    return;
  }
  std::vector<double> ours_w, ours_c, cv_w, cv_c, ratio;
  std::vector<double> ours_st[4], cv_st[4];
  Outcome ours, cv;
  for (int rep = 0; rep < reps; ++rep) {
    // Alternated, so that a change of machine load hits both.
    ours = RunOurs(*s);
    cv = RunOpenCv(*s);
    ours_w.push_back(ours.wall_s), ours_c.push_back(ours.cpu_s);
    cv_w.push_back(cv.wall_s), cv_c.push_back(cv.cpu_s);
    ratio.push_back(ours.wall_s / cv.wall_s);
    for (int k = 0; k < 4; ++k) ours_st[k].push_back(ours.stage_s[k]), cv_st[k].push_back(cv.stage_s[k]);
  }
  std::printf("%s (f = %.0f px, pp (%.1f, %.1f), k1 = %.2f, noise sigma 2), medians of %d run%s\n", c.name, s->k.fx,
              s->k.cx, s->k.cy, s->k1, reps, reps == 1 ? "" : "s");
  std::printf("  %-40s %8s %8s\n", "ptzcal", "wall s", "");
  const char* ours_names[4] = {"detect (SIFT)", "match", "homography", "solve (closed form + bundle)"};
  const char* cv_names[4] = {"computeImageFeatures (SIFT)", "BestOf2NearestMatcher + component", "HomographyBasedEstimator",
                             "BundleAdjusterRay"};
  for (int k = 0; k < 4; ++k) std::printf("    %-38s %8.3f\n", ours_names[k], Median(ours_st[k]));
  std::printf("    %-38s %8.3f   (cpu %.3f s)\n", "end to end", Median(ours_w), Median(ours_c));
  std::printf("  %-40s\n", "OpenCV detail");
  for (int k = 0; k < 4; ++k) std::printf("    %-38s %8.3f\n", cv_names[k], Median(cv_st[k]));
  std::printf("    %-38s %8.3f   (cpu %.3f s)\n", "end to end", Median(cv_w), Median(cv_c));
  const double r = Median(ratio);
  std::printf("  ratio ptzcal / OpenCV wall time: %.3f (median of per-run ratios; target <= 0.35: %s)\n", r,
              r <= 0.35 ? "met" : "NOT MET");
  PrintAccuracy("ptzcal", ours, *s);
  PrintAccuracy("OpenCV", cv, *s);
  std::printf("\n");
}

void MemoryTable(bool opencv_large) {
  std::printf("peak RSS, each pipeline alone in a fresh process (VmHWM after the frames are rendered)\n");
  std::printf("  %-22s %-8s %10s %12s %8s %s\n", "case", "pipeline", "peak MB", "frames+libs", "wall s", "target");
  for (const Case* c : {&kSmall, &kLarge}) {
    const double target_mb = c == &kSmall ? 150.0 : 400.0;
    for (const char* p : {"ptzcal", "opencv"}) {
      if (c == &kLarge && !opencv_large && std::strcmp(p, "opencv") == 0) continue;
      const ChildPeak k = SpawnChild(std::strcmp(p, "ptzcal") == 0 ? "ours" : "opencv", c == &kSmall ? "small" : "large");
      if (!k.ok) {
        std::printf("  %-22s %-8s child failed\n", c->name, p);
        continue;
      }
      const double mb = k.peak_kb / 1024.0;
      std::printf("  %-22s %-8s %10.1f %12.1f %8.2f %s%s%s\n", c->name, p, mb, k.start_kb / 1024.0, k.wall_s,
                  std::strcmp(p, "ptzcal") == 0 ? (mb <= target_mb ? "met (<= " : "NOT MET (<= ") : "(",
                  std::to_string(static_cast<int>(target_mb)).c_str(), " MB)");
      if (!k.solved) std::printf("    (that run did not solve)\n");
      if (!k.reset) std::printf("    (the peak could not be reset: it includes rendering)\n");
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc == 4 && std::strcmp(argv[1], "--child") == 0) return ChildMain(argv[2], argv[3]);
  std::setvbuf(stdout, nullptr, _IOLBF, 0);
  int reps = 5, large_reps = 0;
  bool memory = true, opencv_large = false;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--reps") == 0 && i + 1 < argc) reps = std::max(1, std::atoi(argv[++i]));
    else if (std::strcmp(argv[i], "--large-reps") == 0 && i + 1 < argc) large_reps = std::max(0, std::atoi(argv[++i]));
    else if (std::strcmp(argv[i], "--no-memory") == 0) memory = false;
    else if (std::strcmp(argv[i], "--opencv-large-memory") == 0) opencv_large = true;
    else {
      std::fprintf(stderr, "usage: %s [--reps N] [--large-reps N] [--no-memory] [--opencv-large-memory]\n", argv[0]);
      return 2;
    }
  }
  double load[3] = {0, 0, 0};
  if (getloadavg(load, 3) == 3) std::printf("machine load average at start: %.2f %.2f %.2f (%ld cores)\n\n", load[0], load[1], load[2], sysconf(_SC_NPROCESSORS_ONLN));
  TimeCase(kSmall, reps);
  if (large_reps > 0) TimeCase(kLarge, large_reps);
  if (memory) MemoryTable(opencv_large);
  if (getloadavg(load, 3) == 3) std::printf("\nmachine load average at end: %.2f %.2f %.2f\n", load[0], load[1], load[2]);
  return 0;
}
