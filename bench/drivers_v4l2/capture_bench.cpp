// Pixel conversion of one 1920x1080 frame (YUYV to grey, to grey + BGR; NV12 and MJPEG for
// comparison), and the per-frame CPU cost of V4l2Capture's loop (DQBUF, convert, QBUF) against
// FakeV4l2Io. Run with --benchmark_repetitions (default 9 here) and read the median rows.
#include <benchmark/benchmark.h>
#include <linux/videodev2.h>

#include <opencv2/imgcodecs.hpp>

#include <vector>

#include "drivers/common/image_cv.h"
#include "drivers/v4l2/pixel_format.h"
#include "drivers/v4l2/v4l2_capture.h"
#include "tests/support/v4l2/fake_v4l2_io.h"

namespace ptzcal::drivers {
namespace {

constexpr int kW = 1920;
constexpr int kH = 1080;

std::vector<uint8_t> YuyvFrame() {
  std::vector<uint8_t> f(2 * kW * kH);
  for (size_t i = 0; i < f.size(); ++i) f[i] = static_cast<uint8_t>((i * 7 + i / 3840) & 0xFF);
  return f;
}

void BM_YuyvToGrey1080p(benchmark::State& state) {
  const auto data = YuyvFrame();
  const PixelLayout layout{V4L2_PIX_FMT_YUYV, kW, kH, 2 * kW};
  Image grey;
  for (auto _ : state) {
    auto r = ConvertFrame(layout, data, &grey, nullptr);
    benchmark::DoNotOptimize(r);
    benchmark::DoNotOptimize(grey.pixels.data());
  }
}
BENCHMARK(BM_YuyvToGrey1080p)->Unit(benchmark::kMillisecond)->Repetitions(9)->ReportAggregatesOnly(true);

void BM_YuyvToGreyAndBgr1080p(benchmark::State& state) {
  const auto data = YuyvFrame();
  const PixelLayout layout{V4L2_PIX_FMT_YUYV, kW, kH, 2 * kW};
  Image grey, bgr;
  for (auto _ : state) {
    auto r = ConvertFrame(layout, data, &grey, &bgr);
    benchmark::DoNotOptimize(r);
    benchmark::DoNotOptimize(bgr.pixels.data());
  }
}
BENCHMARK(BM_YuyvToGreyAndBgr1080p)->Unit(benchmark::kMillisecond)->Repetitions(9)->ReportAggregatesOnly(true);

void BM_Nv12ToGreyAndBgr1080p(benchmark::State& state) {
  std::vector<uint8_t> data(kW * kH * 3 / 2, 128);
  const PixelLayout layout{V4L2_PIX_FMT_NV12, kW, kH, kW};
  Image grey, bgr;
  for (auto _ : state) {
    auto r = ConvertFrame(layout, data, &grey, &bgr);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_Nv12ToGreyAndBgr1080p)->Unit(benchmark::kMillisecond)->Repetitions(9)->ReportAggregatesOnly(true);

void BM_MjpegToGrey1080p(benchmark::State& state) {
  const Image pattern = testing::FakeTestPattern(0, kW, kH);
  const cv::Mat image = AsMat(pattern);
  std::vector<uint8_t> jpeg;
  cv::imencode(".jpg", image, jpeg, {cv::IMWRITE_JPEG_QUALITY, 90});
  const PixelLayout layout{V4L2_PIX_FMT_MJPEG, kW, kH, 0};
  Image grey;
  for (auto _ : state) {
    auto r = ConvertFrame(layout, jpeg, &grey, nullptr);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_MjpegToGrey1080p)->Unit(benchmark::kMillisecond)->Repetitions(9)->ReportAggregatesOnly(true);

// The capture loop on a GREY stream whose generator returns one prepared image, so the fake's
// share is a row copy per frame and the rest is the driver: DQBUF, timestamp, sequence
// accounting, conversion (a copy for GREY), QBUF. Arg: frame width (height = width * 9 / 16).
void BM_CaptureLoopAgainstFake(benchmark::State& state) {
  const int w = static_cast<int>(state.range(0));
  const int h = w * 9 / 16;
  testing::FakeV4l2Options fo;
  fo.formats = {{V4L2_PIX_FMT_GREY, {{w, h}}}};
  testing::FakeV4l2Io fake(fo);
  const Image image = testing::FakeTestPattern(0, w, h);
  fake.SetFrameGenerator([&](uint64_t, int, int) { return image; });
  V4l2CaptureOptions o;
  o.buffer_count = 4;
  V4l2Capture cap(o, &fake);
  if (!cap.Open() || !cap.Start()) {
    state.SkipWithError("capture did not start");
    return;
  }
  for (auto _ : state) {
    auto f = cap.Grab(1000);
    if (!f) {
      state.SkipWithError(f.error().ToString().c_str());
      break;
    }
    benchmark::DoNotOptimize(f->grey.pixels.data());
  }
  state.counters["dropped"] = static_cast<double>(cap.Stats().dropped);
}
BENCHMARK(BM_CaptureLoopAgainstFake)->Arg(640)->Arg(1920)->Unit(benchmark::kMicrosecond)->Repetitions(9)->ReportAggregatesOnly(true);

}  // namespace
}  // namespace ptzcal::drivers

BENCHMARK_MAIN();
