#include "calib/imagecal/image_selfcal.h"

#include <opencv2/imgproc.hpp>

#include <Eigen/SVD>
#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <map>
#include <mutex>
#include <numeric>
#include <thread>
#include <malloc.h>
#include <time.h>

#include "calib/core/distortion_inverse.h"
#include "calib/core/rotation.h"

namespace ptzcal::calib {
namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

// Process CPU time (all threads) by default; CLOCK_THREAD_CPUTIME_ID for the calling thread's.
double CpuSeconds(clockid_t clock = CLOCK_PROCESS_CPUTIME_ID) {
  timespec ts{};
  clock_gettime(clock, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// The rotation nearest to m (SVD), with det +1.
Eigen::Matrix3d NearestRotation(const Eigen::Matrix3d& m) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d r = svd.matrixU() * svd.matrixV().transpose();
  if (r.determinant() < 0) {
    Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
    d(2, 2) = -1;
    r = svd.matrixU() * d * svd.matrixV().transpose();
  }
  return r;
}

// cam_b_from_cam_a for x_b ~ H x_a of a rotating camera: R_b^T R_a = K_b^-1 H K_a (up to scale).
Eigen::Matrix3d RelativeRotation(const Eigen::Matrix3d& h_b_from_a, const Eigen::Matrix3d& k_a,
                                 const Eigen::Matrix3d& k_b) {
  Eigen::Matrix3d m = k_b.inverse() * h_b_from_a * k_a;
  const double det = m.determinant();
  m /= std::cbrt(det);
  return NearestRotation(m);
}

// Fraction of a grid over image b that lands inside image a under the predicted homography.
double PredictedOverlap(const Eigen::Matrix3d& h_a_from_b, const ImageSize& size) {
  int inside = 0, total = 0;
  for (int i = 0; i < 8; ++i) {
    for (int j = 0; j < 8; ++j) {
      const Eigen::Vector3d p(size.width * (i + 0.5) / 8, size.height * (j + 0.5) / 8, 1.0);
      const Eigen::Vector3d q = h_a_from_b * p;
      ++total;
      if (q.z() <= 0) continue;
      const double u = q.x() / q.z(), v = q.y() / q.z();
      if (u >= 0 && u < size.width && v >= 0 && v < size.height) ++inside;
    }
  }
  return static_cast<double>(inside) / total;
}


struct Registered {
  int a = 0, b = 0;
  vision::RobustHomography h;               // x_b ~ H x_a
  std::vector<vision::Match> inlier_matches;  // index0 into a, index1 into b
};


// Runs body(0 .. n-1) on up to `threads` threads (the caller's among them). body must not throw.
template <class Body>
void ParallelFor(int n, int threads, Body&& body) {
  std::atomic<int> next{0};
  auto work = [&] {
    for (int i = next++; i < n; i = next++) body(i);
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < std::min(threads, n); ++t) pool.emplace_back(work);
  work();
  for (std::thread& t : pool) t.join();
}

struct PairTask {
  int a = 0, b = 0;
  std::optional<Eigen::Matrix3d> predicted;  // x_b ~ P x_a from the orientations placed so far
};

struct PairOutcome {
  ImagePairReport report;
  std::optional<Registered> registered;
  double match_cpu_s = 0.0, homography_cpu_s = 0.0;  // this thread's CPU time
};

struct PairContext {
  const std::vector<vision::Features>& features;
  const std::vector<vision::Features>& coarse;  // per frame; empty when two-stage matching is off
  const ImageSelfCalOptions& options;
  const vision::RobustHomographyOptions& robust;
};

// Matches: with two-stage matching, the strongest features first (brute force), a homography
// from them, then every feature guided by it; the full brute-force match when the coarse stage
// finds no usable homography, so that a bad pair gets its verdict from all the evidence.
Result<std::vector<vision::Match>> MatchPair(const PairContext& c, int a, int b) {
  const ImageSelfCalOptions& o = c.options;
  if (c.coarse.empty()) return vision::MatchFeatures(c.features[a], c.features[b], o.match);
  return vision::MatchTwoStage(c.features[a], c.features[b], c.coarse[a], c.coarse[b], o.coarse_features,
                               o.guided_radius_px, o.match, c.robust);
}

// A moving object seen in both frames is a second, coherent homography: a registration whose
// inliers the predicted homography misses by more than max_chain_disagreement_px (median) is
// flagged instead of used.
Result<PairOutcome> RegisterOnePair(const PairContext& c, const PairTask& task) {
  const int a = task.a, b = task.b;
  const auto& fa = c.features[a];
  const auto& fb = c.features[b];
  PairOutcome out;
  ImagePairReport& rep = out.report;
  rep.from = a;
  rep.to = b;
  const double t0 = CpuSeconds(CLOCK_THREAD_CPUTIME_ID);
  auto m = MatchPair(c, a, b);
  if (!m) return std::unexpected(m.error());
  const auto rows = vision::MatchRows(fa, fb, *m);
  const double t1 = CpuSeconds(CLOCK_THREAD_CPUTIME_ID);
  out.match_cpu_s = t1 - t0;
  rep.matches = static_cast<int>(rows.size());
  if (fa.points.size() < 4 || fb.points.size() < 4) {
    rep.status = vision::PairStatus::kNoFeatures;
    rep.reason = "a frame has fewer than 4 features (textureless?)";
  } else if (rows.size() < 4) {
    rep.status = vision::PairStatus::kTooFewMatches;
    rep.reason = "only " + std::to_string(rows.size()) + " matches";
  } else {
    auto h = vision::EstimateRobustHomography(rows, c.robust);
    if (!h) return std::unexpected(h.error());
    rep.status = h->status;
    rep.reason = h->reason;
    rep.inliers = h->num_inliers;
    rep.quality = h->quality;
    if (h->IsUsable() && task.predicted) {
      std::vector<double> miss;
      for (size_t k = 0; k < rows.size(); ++k) {
        if (!h->inlier_mask[k]) continue;
        const Eigen::Vector3d q = *task.predicted * Eigen::Vector3d(rows[k](0), rows[k](1), 1.0);
        miss.push_back(q.z() > 0 ? std::hypot(q.x() / q.z() - rows[k](2), q.y() / q.z() - rows[k](3)) : 1e9);
      }
      const double med = miss.empty() ? 0.0 : Median(miss);
      if (med > c.options.max_chain_disagreement_px) {
        rep.status = vision::PairStatus::kNoConsensus;
        rep.reason = "the homography disagrees with the orientations chained through the reference by " +
                     std::to_string(med) + " px (median over its inliers): a moving object?";
      }
    }
    if (h->IsUsable() && rep.status == vision::PairStatus::kOk) {
      Registered r{a, b, *h, {}};
      for (size_t k = 0; k < m->size(); ++k)
        if (h->inlier_mask[k]) r.inlier_matches.push_back((*m)[k]);
      rep.h_to_from_from = h->h_1_from_0;
      rep.inlier_matches = r.inlier_matches;
      out.registered = std::move(r);
    }
  }
  out.homography_cpu_s = CpuSeconds(CLOCK_THREAD_CPUTIME_ID) - t1;
  return out;
}

int FrameIndexById(std::span<const ImageFrame> frames, const std::string& id) {
  for (size_t i = 0; i < frames.size(); ++i)
    if (frames[i].id == id) return static_cast<int>(i);
  return -1;
}

// The matches structure of a matches file (calib/io/matches_file.h) from the registrations: one
// pair per registration, its inlier matches as pixel rows; the hardware angles and the zoom group
// of every frame.
io::MatchProblem MatchesOf(std::span<const ImageFrame> frames, const std::vector<vision::Features>& features,
                           const std::vector<Registered>& registered, const ImageSize& size) {
  io::MatchProblem p;
  p.id = "images";
  p.image_size = size;
  for (const ImageFrame& f : frames) p.frames.push_back({f.id, f.pan_deg, f.tilt_deg, static_cast<double>(f.zoom_group)});
  for (const Registered& r : registered) {
    io::MatchPair pair{frames[r.a].id, frames[r.b].id, {}};
    pair.points.reserve(r.inlier_matches.size());
    for (const vision::Match& m : r.inlier_matches) {
      const Eigen::Vector2d& xa = features[r.a].points[m.index0];
      const Eigen::Vector2d& xb = features[r.b].points[m.index1];
      pair.points.emplace_back(xa.x(), xa.y(), xb.x(), xb.y());
    }
    p.pairs.push_back(std::move(pair));
  }
  return p;
}

// A frame's pixels as one grey channel (the frame's own when they already are).
cv::Mat GreyOf(const cv::Mat& image) {
  if (image.type() != CV_8UC3) return image;
  cv::Mat grey;
  cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  return grey;
}

// One frame of a solved model: where a pixel of another frame's scene point appears in it.
struct SolvedView {
  Intrinsics intrinsics;
  Distortion distortion;
  Eigen::Matrix3d ref_from_cam = Eigen::Matrix3d::Identity();
};

// The ray, in the reference frame, of a pixel of a view; nullopt where the distortion cannot be
// inverted.
std::optional<Eigen::Vector3d> RayOf(const SolvedView& view, const Eigen::Vector2d& pixel) {
  auto undistorted = UndistortPixel(view.intrinsics, view.distortion, pixel);
  if (!undistorted) return std::nullopt;
  return Eigen::Vector3d(view.ref_from_cam * view.intrinsics.K().inverse() * undistorted->point.homogeneous());
}

// The pixel of a view that sees a ray of the reference frame (a rotating camera), or nullopt
// behind the camera.
std::optional<Eigen::Vector2d> PixelOf(const SolvedView& view, const Eigen::Vector3d& ray_ref) {
  const Eigen::Vector3d x = view.intrinsics.K() * (view.ref_from_cam.transpose() * ray_ref);
  if (!(x.z() > 0.0)) return std::nullopt;
  const Eigen::Vector2d p = DistortPixel(view.intrinsics, view.distortion, x.hnormalized());
  if (!p.allFinite()) return std::nullopt;
  return p;
}

// The largest scale ratio between two views at which a match is refined (see RefineMatches).
constexpr double kMaxRefinementScale = 1.25;

struct RefinedMatches {
  io::MatchProblem problem;
  int refined = 0;
  int unrefined = 0;
  int across_scale = 0;
};

// Every observation of the solved tracks re-measured against its track's first observation by
// patch alignment under the solved model (ImageSelfCalOptions::refine_matches), written back into
// the pairs' rows: a track's observations keep one pixel per frame, so the solver builds the same
// tracks from the refined rows.
RefinedMatches RefineMatches(std::span<const ImageFrame> frames, const io::MatchProblem& problem,
                             const selfcal::Solution& solution, const vision::PatchAlignOptions& align, int threads,
                             const std::function<bool()>& cancelled) {
  RefinedMatches out;
  out.problem = problem;
  const io::ProblemResult& result = solution.result;
  const int num_views = static_cast<int>(result.frames.size());
  std::vector<SolvedView> views(num_views);
  std::vector<int> input_of(num_views);
  for (int j = 0; j < num_views; ++j) {
    const io::FrameResult& f = result.frames[j];
    views[j].intrinsics = f.intrinsics;
    views[j].distortion = f.distortion.value_or(result.distortion.value_or(Distortion{}));
    views[j].ref_from_cam = solution.bundle->frames[j].ref_from_cam;
    input_of[j] = FrameIndexById(frames, f.id);
    if (input_of[j] < 0) return out;
  }
  std::vector<cv::Mat> grey(frames.size());
  for (size_t i = 0; i < frames.size(); ++i) grey[i] = GreyOf(frames[i].grey);
  // Observations per track, in frame order; the first is the anchor.
  const std::vector<BundleObservation>& obs = solution.observations;
  int num_points = 0;
  for (const BundleObservation& o : obs) num_points = std::max(num_points, o.point + 1);
  std::vector<std::vector<int>> of_track(num_points);
  for (size_t i = 0; i < obs.size(); ++i) of_track[obs[i].point].push_back(static_cast<int>(i));
  for (auto& t : of_track)
    std::sort(t.begin(), t.end(), [&](int a, int b) { return obs[a].frame < obs[b].frame; });
  std::vector<std::optional<Eigen::Vector2d>> refined(obs.size());
  std::vector<char> aligned(obs.size(), 0);  // 1: aligned, 2: kept as detected (across scales)
  ParallelFor(num_points, threads, [&](int track) {
    const std::vector<int>& t = of_track[track];
    if (t.size() < 2 || (cancelled && cancelled())) return;
    // The template is the anchor's own pixels: centred on the pixel centre nearest the detection
    // (the anchor's position is arbitrary, only the other observations must see the same point),
    // so only the targets are interpolated.
    BundleObservation anchor = obs[t[0]];
    const Eigen::Vector2d detected_anchor = anchor.pixel;
    anchor.pixel = (detected_anchor.array().floor() + 0.5).matrix();
    const SolvedView& va = views[anchor.frame];
    const cv::Mat& image_a = grey[input_of[anchor.frame]];
    // The rays of the anchor's neighbours 1 px away (+x, -x, +y, -y), once per track: the local
    // affine map of the transfer into each other view is then four projections.
    std::array<std::optional<Eigen::Vector3d>, 4> near_rays;
    for (int i = 0; i < 4; ++i)
      near_rays[i] = RayOf(va, anchor.pixel + (i % 2 == 0 ? 1.0 : -1.0) * Eigen::Vector2d::Unit(i / 2));
    bool any = false;
    for (size_t k = 1; k < t.size(); ++k) {
      const BundleObservation& o = obs[t[k]];
      const SolvedView& vk = views[o.frame];
      // The local affine map of the transfer at the anchor (central differences over 1 px).
      std::array<std::optional<Eigen::Vector2d>, 4> near;
      for (int i = 0; i < 4; ++i)
        if (near_rays[i]) near[i] = PixelOf(vk, *near_rays[i]);
      if (!near[0] || !near[1] || !near[2] || !near[3]) continue;
      Eigen::Matrix2d a;
      a.col(0) = 0.5 * (*near[0] - *near[1]);
      a.col(1) = 0.5 * (*near[2] - *near[3]);
      const Eigen::Vector2d start = o.pixel + a * (anchor.pixel - detected_anchor);
      // Across a change of scale the two patches do not show the same detail (the finer view
      // resolves what the coarser one blurs), and the alignment is pulled by the difference
      // (measured: with a 2x zoom between them it shrank the reported sd threefold without
      // moving the focal length's error). Such an observation keeps its detection, carried with
      // the anchor.
      const double scale = std::sqrt(std::abs(a.determinant()));
      if (!(scale > 1.0 / kMaxRefinementScale && scale < kMaxRefinementScale)) {
        refined[t[k]] = start;
        aligned[t[k]] = 2;
        continue;
      }
      const vision::PatchAlignment r = vision::AlignPatch(image_a, anchor.pixel, grey[input_of[o.frame]], start, a, align);
      if (!r.ok) continue;
      refined[t[k]] = r.position;
      aligned[t[k]] = 1;
      any = true;
    }
    if (!any) {
      // Nothing aligned: a track seen only across scales stays as detected; one whose every
      // alignment was refused is left out, as refused observations are.
      bool across = false;
      for (size_t k = 1; k < t.size(); ++k) across = across || aligned[t[k]] == 2;
      for (int i : t) refined[i] = across ? std::optional<Eigen::Vector2d>(obs[i].pixel) : std::nullopt;
      return;
    }
    refined[t[0]] = anchor.pixel;
  });
  // (input frame, detected pixel) -> refined pixel.
  std::map<std::tuple<int, double, double>, Eigen::Vector2d> moved;
  for (size_t i = 0; i < obs.size(); ++i) {
    if (static_cast<int>(i) != of_track[obs[i].point][0]) {
      if (aligned[i] == 1) ++out.refined;
      else if (aligned[i] == 2) ++out.across_scale;
      else ++out.unrefined;
    }
    if (!refined[i]) continue;
    moved[{input_of[obs[i].frame], obs[i].pixel.x(), obs[i].pixel.y()}] = *refined[i];
  }
  // Only matches between re-measured observations are kept: one left at its detection carries
  // the detector's error, several times the aligned ones' (measured: a third of a solve's focal
  // error came from the 4% of observations whose alignment was refused), and the robust loss and
  // the track rejection do not remove it.
  for (io::MatchPair& pair : out.problem.pairs) {
    const int a = problem.FrameIndex(pair.from), b = problem.FrameIndex(pair.to);
    std::vector<Eigen::Vector4d> kept;
    for (const Eigen::Vector4d& row : pair.points) {
      const auto ia = moved.find({a, row(0), row(1)}), ib = moved.find({b, row(2), row(3)});
      if (ia == moved.end() || ib == moved.end()) continue;
      kept.emplace_back(ia->second.x(), ia->second.y(), ib->second.x(), ib->second.y());
    }
    pair.points = std::move(kept);
  }
  // A pair left with fewer rows than a homography needs is dropped (its frame may still be
  // linked through another pair; if not, the solver leaves it out and says so).
  std::erase_if(out.problem.pairs, [](const io::MatchPair& p) { return p.points.size() < 4; });
  return out;
}

}  // namespace

selfcal::Options ImageSolveOptions() {
  selfcal::Options o;
  o.method = selfcal::Method::kAuto;
  o.distortion = DistortionModel::kPoly;
  o.square_pixels = true;
  o.loss = selfcal::Loss::kHuber;
  o.loss_scale_px = 2.0;
  o.head_rotation_model = true;
  o.reject_outlier_tracks = true;
  // Real frames have parallax (a lens off the rotation axes, a scene at a few metres): the bundle
  // tests for it on its first solution and models it when the data show it (docs/bundle.md).
  o.parallax = BundleParallax::kAuto;
  // Image measurements carry noise of a fraction of a pixel, so iterating until the cost changes
  // by less than 1e-10 of itself moves no parameter by a measurable amount; Ceres' own default
  // (1e-14) is for exact synthetic data.
  o.function_tolerance = 1e-10;
  o.parameter_tolerance = 1e-10;
  // The sandwich covariance: a detector's and an alignment's residual errors are not independent
  // from observation to observation as the Gauss-Newton covariance assumes (they vary smoothly
  // over the image and its scale), and the consistency bench measured Gauss-Newton sds of the
  // focal length 1.45-1.65 times too small; the sandwich's are within the 0.75-1.33 target for
  // fx, cx and cy (docs/imagecal.md, "Consistency of the reported standard deviations").
  o.robust_covariance = true;
  o.num_threads = 0;
  return o;
}

Result<ImageSelfCalResult> SelfCalibrateFromImages(std::span<const ImageFrame> frames,
                                                   const ImageSelfCalOptions& options) {
  const int n = static_cast<int>(frames.size());
  if (n < 2) return MakeError(Errc::kInvalidArgument, "self-calibration needs at least two frames");
  int groups = 0;
  for (int i = 0; i < n; ++i) {
    const cv::Mat& g = frames[i].grey;
    if (g.empty() || (g.type() != CV_8UC1 && g.type() != CV_8UC3))
      return MakeError(Errc::kInvalidArgument, "frame '" + frames[i].id + "': expected an 8-bit image");
    if (g.size() != frames[0].grey.size())
      return MakeError(Errc::kInvalidArgument, "frame '" + frames[i].id + "': size differs from the reference's");
    if (frames[i].zoom_group < 0) return MakeError(Errc::kInvalidArgument, "negative zoom group");
    groups = std::max(groups, frames[i].zoom_group + 1);
  }
  std::vector<int> group_count(groups, 0);
  for (const ImageFrame& f : frames) ++group_count[f.zoom_group];
  for (int g = 0; g < groups; ++g)
    if (group_count[g] == 0) return MakeError(Errc::kInvalidArgument, "zoom group " + std::to_string(g) + " has no frame");

  const ImageSize size{frames[0].grey.cols, frames[0].grey.rows};
  auto cancelled = [&] { return options.cancelled && options.cancelled(); };
  auto progress = [&](const char* stage, int step, int total) {
    if (options.progress) options.progress(stage, step, total);
  };
  ImageSelfCalResult out;
  const int threads = options.num_threads > 0 ? options.num_threads
                                              : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));

  // 1. Features, as many frames at once as the detection memory budget allows.
  int detect_threads = threads;
  if (options.detection_memory_mb > 0.0) {
    double pixels = static_cast<double>(size.width) * size.height;
    while (options.features.max_detection_pixels > 0.0 && pixels > options.features.max_detection_pixels) pixels /= 4.0;
    const double bytes_per_pixel = options.features.detector == vision::DetectorType::kSift ? 235.0 : 60.0;
    const double per_frame_mb = pixels * bytes_per_pixel / (1024.0 * 1024.0);
    detect_threads = std::clamp(static_cast<int>(options.detection_memory_mb / per_frame_mb), 1, threads);
  }
  auto t0 = Clock::now();
  const double c0 = CpuSeconds();
  std::vector<vision::Features> features(n);
  std::vector<std::optional<Error>> detect_errors(n);
  std::mutex progress_mutex;
  int detected = 0;
  ParallelFor(n, detect_threads, [&](int i) {
    if (cancelled()) return;
    if (frames[i].features) {
      features[i] = *frames[i].features;
      std::lock_guard lock(progress_mutex);
      progress("features", ++detected, n);
      return;
    }
    const cv::Mat grey = GreyOf(frames[i].grey);
    Result<vision::Features> f = MakeError(Errc::kSolverFailure, "feature detection did not run");
    try {
      f = vision::DetectFeatures(grey, options.features);
    } catch (const std::exception& e) {  // OpenCV reports a broken contract by throwing
      f = MakeError(Errc::kSolverFailure, std::string("feature detection: ") + e.what());
    }
    if (!f) {
      detect_errors[i] = f.error();
      return;
    }
    features[i] = std::move(*f);
    std::lock_guard lock(progress_mutex);
    progress("features", ++detected, n);
  });
  if (cancelled()) return MakeError(Errc::kSolverFailure, "cancelled");
  for (const auto& e : detect_errors)
    if (e) return std::unexpected(*e);
  // The detectors' pyramids are freed but glibc keeps such blocks for reuse: give them back, so
  // that the rest of the run (and a daemon between runs) does not sit on them.
  malloc_trim(0);
  out.timing.detect_s = Seconds(t0, Clock::now());
  out.timing.detect_cpu_s = CpuSeconds() - c0;

  vision::RobustHomographyOptions robust = options.robust;
  robust.image_size = size;
  std::vector<Registered> registered;
  // Coarse subsets for two-stage matching, one per frame. With moving objects expected (the vote
  // on) every feature is matched by brute force: the coarse subset can be dominated by a textured
  // mover, and the guided stage then keeps only the mover's matches (measured: focal errors of
  // 1.1-1.6% instead of under 0.11% on the moving-object sets).
  std::vector<vision::Features> coarse;
  if (options.coarse_features > 0 && !(options.vote_tolerance_deg > 0))
    for (int i = 0; i < n; ++i) coarse.push_back(vision::StrongestFeatures(features[i], options.coarse_features, nullptr));
  const PairContext context{features, coarse, options, robust};
  // Registers a batch of pairs on the worker threads and merges the outcomes in batch order, so
  // the result does not depend on the scheduling.
  auto register_batch = [&](const std::vector<PairTask>& tasks, const char* stage) -> Result<void> {
    std::vector<Result<PairOutcome>> outcomes(tasks.size(), Result<PairOutcome>(MakeError(Errc::kSolverFailure, "cancelled")));
    std::mutex progress_mutex;
    int done = 0;
    const auto tb = Clock::now();
    const double cb = CpuSeconds();
    ParallelFor(static_cast<int>(tasks.size()), threads, [&](int t) {
      if (cancelled()) return;
      try {
        outcomes[t] = RegisterOnePair(context, tasks[t]);
      } catch (const std::exception& e) {  // OpenCV reports a broken contract by throwing
        outcomes[t] = MakeError(Errc::kSolverFailure, std::string("registering a pair: ") + e.what());
      }
      std::lock_guard lock(progress_mutex);
      progress(stage, ++done, static_cast<int>(tasks.size()));
    });
    // Wall and process CPU time of the batch, split between matching and homography in the
    // proportion of the per-pair thread CPU times.
    const double wall = Seconds(tb, Clock::now()), cpu = CpuSeconds() - cb;
    double match_cpu = 0.0, homography_cpu = 0.0;
    for (auto& o : outcomes) {
      if (!o) return std::unexpected(o.error());
      match_cpu += o->match_cpu_s;
      homography_cpu += o->homography_cpu_s;
      out.pairs.push_back(o->report);
      if (o->registered) registered.push_back(std::move(*o->registered));
    }
    const double share = match_cpu + homography_cpu > 0 ? match_cpu / (match_cpu + homography_cpu) : 1.0;
    out.timing.match_s += share * wall;
    out.timing.homography_s += (1.0 - share) * wall;
    out.timing.match_cpu_s += share * cpu;
    out.timing.homography_cpu_s += (1.0 - share) * cpu;
    return {};
  };

  // 2. Every frame against the reference.
  {
    std::vector<PairTask> tasks;
    for (int k = 1; k < n; ++k) tasks.push_back({0, k, std::nullopt});
    if (auto r = register_batch(tasks, "match"); !r) return std::unexpected(r.error());
  }

  // 3. The closed-form start, from the registrations with the reference, by the solver pipeline
  // itself (every closed form the data allows, the best on the data): a focal length and an
  // orientation per frame, to predict which other pairs overlap and to vote against movers. The
  // "solve" stage is timed from here minus the registrations of step 5.
  auto ts = Clock::now();
  double cs = CpuSeconds();
  if (registered.empty()) {
    std::string why = "no frame could be registered with the reference";
    for (const ImagePairReport& p : out.pairs)
      if (p.status != vision::PairStatus::kOk) why += "; " + frames[p.from].id + "-" + frames[p.to].id + ": " + p.reason;
    return MakeError(Errc::kDegenerateMotion, why);
  }
  // Kim-Hong's closed form, whose reference focal length is the median over the frames, so that a
  // registration locked onto a moving object cannot drag the start the vote below relies on.
  selfcal::Options start_options = options.solve;
  start_options.method = selfcal::Method::kPanTiltClosedForm;
  const io::ProblemResult start = selfcal::SolveProblem(MatchesOf(frames, features, registered, size), start_options);
  if (!start.ok) {
    std::string why = "no closed form applies to the registrations with the reference: " + start.error;
    for (const ImagePairReport& p : out.pairs)
      if (p.status != vision::PairStatus::kOk) why += "; " + frames[p.from].id + "-" + frames[p.to].id + ": " + p.reason;
    return MakeError(Errc::kDegenerateMotion, why);
  }
  std::vector<std::optional<Eigen::Matrix3d>> k_of(n);
  std::vector<std::optional<Eigen::Matrix3d>> rel(n);  // ref_from_cam relative to frame 0
  for (const io::FrameResult& f : start.frames) {
    const int i = FrameIndexById(frames, f.id);
    if (i < 0) continue;
    k_of[i] = f.intrinsics.K();
  }
  // One camera matrix per zoom group, the median of its frames' focal lengths (frames of a group
  // the reference did not register take the reference's).
  for (int g = 0; g < groups; ++g) {
    std::vector<double> focals;
    for (int i = 0; i < n; ++i)
      if (k_of[i] && frames[i].zoom_group == g) focals.push_back((*k_of[i])(0, 0));
    const Eigen::Matrix3d k_ref = *k_of[0];
    for (int i = 0; i < n; ++i) {
      if (frames[i].zoom_group != g) continue;
      Eigen::Matrix3d k = k_ref;
      if (!focals.empty()) k(0, 0) = k(1, 1) = Median(focals);
      k_of[i] = k;
    }
  }
  auto K = [&](int frame) { return *k_of[frame]; };
  // Orientations from the registrations with the reference under those camera matrices.
  rel[0] = Eigen::Matrix3d::Identity();
  for (const Registered& r : registered)
    if (r.a == 0) rel[r.b] = RelativeRotation(r.h.h_1_from_0, K(0), K(r.b)).transpose();

  // 5. Other pairs predicted to overlap (or, for frames not yet placed, every pair with them).
  std::vector<std::pair<int, int>> candidates;
  auto absolute_hint = [&](int i) -> std::optional<Eigen::Matrix3d> {
    if (rel[i]) return rel[i];
    if (frames[i].pan_deg && frames[i].tilt_deg && frames[0].pan_deg && frames[0].tilt_deg) {
      const Eigen::Matrix3d r0 = OrientationFromPanTiltRoll(DegToRad(*frames[0].pan_deg), DegToRad(*frames[0].tilt_deg), 0.0);
      const Eigen::Matrix3d ri = OrientationFromPanTiltRoll(DegToRad(*frames[i].pan_deg), DegToRad(*frames[i].tilt_deg), 0.0);
      return Eigen::Matrix3d(r0.transpose() * ri);
    }
    return std::nullopt;
  };
  for (int i = 1; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      auto ri = absolute_hint(i), rj = absolute_hint(j);
      // With the vote on, every pair: a frame misplaced by a registration locked onto a moving
      // object is predicted to overlap the wrong frames, and would never meet the ones that
      // outvote the wrong registration.
      bool try_it = options.vote_tolerance_deg > 0 || !ri || !rj;
      if (!try_it) {
        const Eigen::Matrix3d h_i_from_j = K(i) * ri->transpose() * (*rj) * K(j).inverse();
        try_it = PredictedOverlap(h_i_from_j, size) >= options.min_predicted_overlap;
      }
      if (try_it) candidates.emplace_back(i, j);
    }
  }
  const auto t5 = Clock::now();
  const double c5 = CpuSeconds();
  {
    std::vector<PairTask> tasks;
    for (const auto& [i, j] : candidates) {
      std::optional<Eigen::Matrix3d> predicted;
      if (options.max_chain_disagreement_px > 0 && rel[i] && rel[j])
        predicted = Eigen::Matrix3d(K(j) * rel[j]->transpose() * (*rel[i]) * K(i).inverse());
      tasks.push_back({i, j, predicted});
    }
    if (auto r = register_batch(tasks, "overlaps"); !r) return std::unexpected(r.error());
  }
  // Exclude the step-5 registrations from the solve stage's time.
  ts += Clock::now() - t5;
  cs += CpuSeconds() - c5;
  // Orientation vote: a moving object seen by two frames is a second, coherent homography, which
  // LMedS locks onto when it fills most of their overlap (even with the reference). Each frame's
  // orientation is proposed by every registration with a frame placed through the reference; the
  // proposal most others agree with (within options.vote_tolerance_deg) wins, and registrations
  // that contradict the winners are flagged and left out of the tracks.
  if (options.vote_tolerance_deg > 0) {
    auto angle_deg = [](const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
      return RadToDeg(Eigen::AngleAxisd(a.transpose() * b).angle());
    };
    const std::vector<std::optional<Eigen::Matrix3d>> rel0 = rel;
    for (int k = 1; k < n; ++k) {
      std::vector<Eigen::Matrix3d> cands;
      for (const Registered& r : registered) {
        if (r.b == k && rel0[r.a]) cands.push_back(*rel0[r.a] * RelativeRotation(r.h.h_1_from_0, K(r.a), K(r.b)).transpose());
        if (r.a == k && rel0[r.b]) cands.push_back(*rel0[r.b] * RelativeRotation(r.h.h_1_from_0, K(r.a), K(r.b)));
      }
      int best = -1, best_support = 0;
      for (size_t c = 0; c < cands.size(); ++c) {
        int support = 0;
        for (size_t d = 0; d < cands.size(); ++d) support += angle_deg(cands[c], cands[d]) <= options.vote_tolerance_deg;
        if (support > best_support) best = static_cast<int>(c), best_support = support;
      }
      if (best >= 0) rel[k] = cands[best];
    }
    std::vector<Registered> kept;
    for (Registered& r : registered) {
      if (rel[r.a] && rel[r.b]) {
        const Eigen::Matrix3d want = rel[r.b]->transpose() * (*rel[r.a]);
        const double miss = angle_deg(want, RelativeRotation(r.h.h_1_from_0, K(r.a), K(r.b)));
        if (miss > options.vote_tolerance_deg) {
          for (ImagePairReport& rep : out.pairs) {
            if (rep.from == r.a && rep.to == r.b) {
              rep.status = vision::PairStatus::kNoConsensus;
              rep.reason = "its rotation contradicts the orientations most registrations agree on by " +
                           std::to_string(miss) + " deg: a moving object?";
              rep.inlier_matches.clear();
            }
          }
          continue;
        }
      }
      kept.push_back(std::move(r));
    }
    registered = std::move(kept);
  }

  // 6-7. The matches of every kept registration, solved by the one pipeline (chaining, closed
  // forms, tracks, bundle).
  if (cancelled()) return MakeError(Errc::kSolverFailure, "cancelled");
  progress("solve", 1, 1);
  out.problem = MatchesOf(frames, features, registered, size);
  selfcal::Options solve_options = options.solve;
  if (solve_options.num_threads <= 0) solve_options.num_threads = threads;
  // With the refinement, the first solve only gives the warps between the frames: a preliminary
  // solve (one bundle pass, no covariance), to a 1e-6 relative tolerance, which moves the model
  // by far less than the alignment can measure.
  selfcal::Solution solution;
  if (!options.refine_matches) {
    solution = selfcal::Solve(out.problem, solve_options);
  } else {
    selfcal::Options first_options = solve_options;
    first_options.preliminary = true;
    first_options.function_tolerance = std::max(first_options.function_tolerance, 1e-6);
    first_options.parameter_tolerance = std::max(first_options.parameter_tolerance, 1e-6);
    solution = selfcal::Solve(out.problem, first_options);
    if (solution.result.ok && solution.bundle && !solution.observations.empty()) {
      RefinedMatches refined =
          RefineMatches(frames, out.problem, solution, options.refinement, threads, options.cancelled);
      if (cancelled()) return MakeError(Errc::kSolverFailure, "cancelled");
      if (refined.refined > 0) out.problem = std::move(refined.problem);
      out.refined_observations = refined.refined;
      out.unrefined_observations = refined.unrefined;
      out.detected_observations = refined.across_scale;
    }
    // The reported solve always has the solver's own tolerances (also when nothing was refined),
    // and is a full one; it starts where the first ended, which the refined matches move by a
    // fraction of a pixel.
    selfcal::Options final_options = solve_options;
    final_options.bundle_start = selfcal::BundleStartOf(solution);
    solution = selfcal::Solve(out.problem, final_options);
  }
  out.result = std::move(solution.result);
  out.bundle = std::move(solution.bundle);
  out.num_tracks = solution.num_tracks;
  out.num_observations = solution.num_observations;
  for (const io::FrameResult& f : out.result.frames) out.bundle_frames.push_back(FrameIndexById(frames, f.id));
  out.observations = std::move(solution.observations);
  for (BundleObservation& o : out.observations) o.frame = out.bundle_frames[o.frame];
  // A frame left out is named with what its pairs reported.
  for (io::LeftOutFrame& l : out.result.left_out) {
    const int i = FrameIndexById(frames, l.id);
    for (const ImagePairReport& p : out.pairs)
      if ((p.from == i || p.to == i) && p.status != vision::PairStatus::kOk)
        l.reason += "; " + frames[p.from].id + "-" + frames[p.to].id + ": " + p.reason;
  }
  for (const ImagePairReport& p : out.pairs)
    if (p.status != vision::PairStatus::kOk)
      out.result.warnings.push_back("pair " + frames[p.from].id + "-" + frames[p.to].id + ": " + p.reason);
  out.timing.solve_s = Seconds(ts, Clock::now());
  out.timing.solve_cpu_s = CpuSeconds() - cs;
  out.features = std::move(features);
  return out;
}

}  // namespace ptzcal::calib
