// Speed of the image front end on 640x480 frames: rendering a frame,
// detection and matching per detector, the robust homography per method, line detection and
// matching. Run: build/bench/calib_vision/calib_vision_bench [--benchmark_repetitions=5].
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>

#include "calib/vision/features.h"
#include "calib/vision/frame_renderer.h"
#include "calib/vision/line_features.h"
#include "calib/vision/robust_homography.h"

namespace ptzcal::calib::vision {
namespace {

const FrameRenderer& Renderer() {
  static const FrameRenderer* r = [] {
    SceneOptions so;
    so.seed = 3;
    auto made = FrameRenderer::Create(so);
    if (!made) {
      std::fprintf(stderr, "renderer: %s\n", made.error().ToString().c_str());
      std::abort();
    }
    return new FrameRenderer(std::move(*made));
  }();
  return *r;
}

FrameSpec Spec(double pan_deg, double tilt_deg, int index) {
  FrameSpec s;
  s.intrinsics = Intrinsics::SquarePixels(800.0, 327.0, 233.0);
  s.angles = {pan_deg, tilt_deg, 0.0};
  s.frame_index = index;
  s.noise_sigma = 2.0;
  return s;
}

struct Pair {
  RenderedFrame a, b;
};

const Pair& FramePair() {
  static const Pair* p = [] {
    auto a = Renderer().Render(Spec(0.0, 0.0, 0));
    auto b = Renderer().Render(Spec(8.0, 3.0, 1));
    if (!a || !b) std::abort();
    return new Pair{std::move(*a), std::move(*b)};
  }();
  return *p;
}

// The render benchmarks run on one thread (FrameSpec::threads = 1): Google Benchmark's CPU time is
// that of the benchmark's own thread, so bands on other threads would not be counted, and the
// target is the CPU of one core.
void BM_RenderFrame640x480(benchmark::State& state) {
  FrameSpec s = Spec(10.0, 5.0, 0);
  s.threads = 1;
  s.supersample = static_cast<int>(state.range(0));
  if (state.range(1) != 0) {
    s.distortion.model = DistortionModel::kPoly;
    s.distortion.coeffs = {-0.2, 0.0, 0.0};
  }
  for (auto _ : state) {
    auto f = Renderer().Render(s);
    benchmark::DoNotOptimize(f);
  }
  state.SetLabel(std::string("supersample ") + std::to_string(s.supersample) +
                 (state.range(1) ? ", poly k1 -0.2" : ", no distortion"));
}
BENCHMARK(BM_RenderFrame640x480)->Args({1, 0})->Args({2, 0})->Args({2, 1})->Unit(benchmark::kMillisecond);

// A view not seen before, as the mock camera renders at each new pose: the frame above plus
// making the procedural sky's tiles it needs (BM_RenderFrame640x480 repeats one view, whose tiles
// are cached after the first iteration). Pan steps of 50 deg (more than the widest field here),
// alternating tilt, at the mock's default wide (700 px) and tele (2100 px) focal lengths.
void BM_RenderNewView640x480(benchmark::State& state) {
  SceneOptions so;
  so.seed = 3;
  auto made = FrameRenderer::Create(so);
  if (!made) std::abort();
  FrameSpec s = Spec(0.0, 0.0, 0);
  s.threads = 1;
  s.intrinsics = Intrinsics::SquarePixels(static_cast<double>(state.range(0)), 327.0, 233.0);
  int k = 0;
  for (auto _ : state) {
    s.angles = {50.0 * k, k % 2 == 0 ? 10.0 : -10.0, 0.0};
    ++k;
    auto f = made->Render(s);
    benchmark::DoNotOptimize(f);
  }
  state.SetLabel("f " + std::to_string(state.range(0)) + " px, supersample 2");
}
BENCHMARK(BM_RenderNewView640x480)->Arg(700)->Arg(2100)->Unit(benchmark::kMillisecond);

void BM_DetectAndMatch(benchmark::State& state) {
  FeatureOptions fo;
  fo.detector = static_cast<DetectorType>(state.range(0));
  fo.max_features = 2000;
  size_t matches = 0;
  for (auto _ : state) {
    auto f0 = DetectFeatures(FramePair().a.grey, fo);
    auto f1 = DetectFeatures(FramePair().b.grey, fo);
    auto m = MatchFeatures(*f0, *f1, {});
    matches = m->size();
    benchmark::DoNotOptimize(m);
  }
  state.SetLabel(std::string(ToString(fo.detector)) + ", " + std::to_string(matches) + " matches");
}
BENCHMARK(BM_DetectAndMatch)
    ->Arg(static_cast<int>(DetectorType::kSift))
    ->Arg(static_cast<int>(DetectorType::kOrb))
    ->Arg(static_cast<int>(DetectorType::kAkaze))
    ->Unit(benchmark::kMillisecond);

void BM_KltTrack(benchmark::State& state) {
  auto near = Renderer().Render(Spec(0.6, 0.3, 1));
  if (!near) std::abort();
  for (auto _ : state) {
    auto rows = TrackKlt(FramePair().a.grey, near->grey, {});
    benchmark::DoNotOptimize(rows);
  }
}
BENCHMARK(BM_KltTrack)->Unit(benchmark::kMillisecond);

const std::vector<Eigen::Vector4d>& SiftMatches() {
  static const std::vector<Eigen::Vector4d>* rows = [] {
    FeatureOptions fo;
    fo.max_features = 2000;
    auto f0 = DetectFeatures(FramePair().a.grey, fo);
    auto f1 = DetectFeatures(FramePair().b.grey, fo);
    auto m = MatchFeatures(*f0, *f1, {});
    return new std::vector<Eigen::Vector4d>(MatchRows(*f0, *f1, *m));
  }();
  return *rows;
}

void BM_RobustHomography(benchmark::State& state) {
  RobustHomographyOptions o;
  o.method = static_cast<RobustMethod>(state.range(0));
  o.image_size = {640, 480};
  int inliers = 0;
  for (auto _ : state) {
    auto r = EstimateRobustHomography(SiftMatches(), o);
    inliers = r->num_inliers;
    benchmark::DoNotOptimize(r);
  }
  state.SetLabel(std::string(ToString(o.method)) + ", " + std::to_string(SiftMatches().size()) +
                 " matches, " + std::to_string(inliers) + " inliers");
}
BENCHMARK(BM_RobustHomography)
    ->Arg(static_cast<int>(RobustMethod::kLmeds))
    ->Arg(static_cast<int>(RobustMethod::kMagsac))
    ->Unit(benchmark::kMillisecond);

void BM_LinesDetectMatchLmeds(benchmark::State& state) {
  RobustHomographyOptions o;
  o.image_size = {640, 480};
  auto h = EstimateRobustHomography(SiftMatches(), o);
  for (auto _ : state) {
    auto s0 = DetectLineSegments(FramePair().a.grey, {});
    auto s1 = DetectLineSegments(FramePair().b.grey, {});
    auto m = MatchLinesByProximity(*s0, *s1, h->h_1_from_0, {});
    auto r = EstimateLineHomographyLmeds(*s0, *s1, *m, o);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_LinesDetectMatchLmeds)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace ptzcal::calib::vision

BENCHMARK_MAIN();
