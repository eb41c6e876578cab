// V4l2Capture against FakeV4l2Io: streaming, sequence and drop accounting, no leaked buffers or
// descriptors, unplug and reopen, format negotiation and its errors, bounded waits.
#include "drivers/v4l2/v4l2_capture.h"

#include <dirent.h>
#include <gtest/gtest.h>
#include <linux/videodev2.h>

#include <opencv2/imgproc.hpp>

#include <chrono>
#include <thread>

#include "drivers/common/image_cv.h"
#include "tests/support/v4l2/fake_v4l2_io.h"

namespace ptzcal::drivers {
namespace {

using testing::FakeV4l2Format;
using testing::FakeV4l2Io;
using testing::FakeV4l2Options;

int CountOpenFds() {
  int n = 0;
  DIR* d = ::opendir("/proc/self/fd");
  if (d == nullptr) return -1;
  while (dirent* e = ::readdir(d))
    if (e->d_name[0] != '.') ++n;
  ::closedir(d);
  return n;
}

// The fake's default pattern, written out from its definition: (x + 3 y + sequence) mod 256.
uint8_t PatternAt(uint64_t sequence, int x, int y) { return static_cast<uint8_t>((x + 3 * y + sequence) & 0xFF); }

V4l2CaptureOptions YuyvOptions(int w = 320, int h = 240) {
  V4l2CaptureOptions o;
  o.device = "/dev/video0";
  o.fourcc = V4L2_PIX_FMT_YUYV;
  o.width = w;
  o.height = h;
  o.buffer_count = 4;
  return o;
}

TEST(DriversV4l2CaptureTest, Streams1000FramesInSequenceWithoutLeaks) {
  const int fds_before = CountOpenFds();
  ASSERT_GT(fds_before, 0);
  FakeV4l2Io fake;
  {
    V4l2Capture cap(YuyvOptions(), &fake);
    ASSERT_TRUE(cap.Open());
    ASSERT_TRUE(cap.Start());
    EXPECT_EQ(cap.Width(), 320);
    EXPECT_EQ(cap.Height(), 240);
    EXPECT_EQ(fake.MappedBuffers(), 4u);
    EXPECT_EQ(CountOpenFds(), fds_before + 1);
    for (uint64_t i = 0; i < 1000; ++i) {
      auto frame = cap.Grab(1000);
      ASSERT_TRUE(frame) << frame.error().ToString();
      ASSERT_EQ(frame->sequence, i);
      ASSERT_EQ(frame->grey.channels, 1);
      ASSERT_EQ(frame->grey.at(0, 0), PatternAt(i, 0, 0));
      ASSERT_EQ(frame->grey.at(239, 319), PatternAt(i, 319, 239));
      ASSERT_GT(frame->timestamp_ns, 0);
      EXPECT_TRUE(frame->bgr.empty());
    }
    // The four buffers cycled: all of them are mapped, none piled up.
    EXPECT_EQ(fake.MappedBuffers(), 4u);
    EXPECT_EQ(fake.FramesProduced(), 1000u);
    const auto stats = cap.Stats();
    EXPECT_EQ(stats.frames, 1000u);
    EXPECT_EQ(stats.dropped, 0u);
    EXPECT_EQ(stats.reopened, 0u);
    ASSERT_TRUE(cap.Stop());
    EXPECT_FALSE(fake.Streaming());
    EXPECT_EQ(fake.MappedBuffers(), 0u);
    // REQBUFS 0 succeeds only after every buffer is unmapped: the fake refuses it with EBUSY before.
    EXPECT_EQ(fake.AllocatedBuffers(), 0u);
    cap.Close();
  }
  EXPECT_EQ(fake.OpenFds(), 0);
  EXPECT_EQ(CountOpenFds(), fds_before);
}

TEST(DriversV4l2CaptureTest, TimestampsAreMonotonicAndIncreasing) {
  FakeV4l2Io fake;
  V4l2Capture cap(YuyvOptions(), &fake);
  ASSERT_TRUE(cap.Open());
  ASSERT_TRUE(cap.Start());
  int64_t last = 0;
  for (int i = 0; i < 20; ++i) {
    auto frame = cap.Grab(1000);
    ASSERT_TRUE(frame);
    EXPECT_GE(frame->timestamp_ns, last);
    last = frame->timestamp_ns;
  }
}

TEST(DriversV4l2CaptureTest, SequenceGapIsCountedAsDrop) {
  FakeV4l2Io fake;
  V4l2Capture cap(YuyvOptions(), &fake);
  ASSERT_TRUE(cap.Open());
  ASSERT_TRUE(cap.Start());
  for (uint64_t i = 0; i < 5; ++i) ASSERT_EQ(cap.Grab(1000)->sequence, i);
  fake.DropFrames(1);
  auto frame = cap.Grab(1000);
  ASSERT_TRUE(frame);
  EXPECT_EQ(frame->sequence, 6u);
  EXPECT_EQ(frame->grey.at(0, 0), PatternAt(6, 0, 0));
  EXPECT_EQ(cap.Stats().dropped, 1u);
  fake.DropFrames(3);
  ASSERT_EQ(cap.Grab(1000)->sequence, 10u);
  EXPECT_EQ(cap.Stats().dropped, 4u);
  EXPECT_EQ(cap.Stats().frames, 7u);
}

TEST(DriversV4l2CaptureTest, ErrorFlaggedBufferIsRequeuedAndSkipped) {
  FakeV4l2Io fake;
  V4l2Capture cap(YuyvOptions(), &fake);
  ASSERT_TRUE(cap.Open());
  ASSERT_TRUE(cap.Start());
  ASSERT_EQ(cap.Grab(1000)->sequence, 0u);
  fake.CorruptNextFrame();
  auto frame = cap.Grab(1000);
  ASSERT_TRUE(frame);
  EXPECT_EQ(frame->sequence, 2u);
  EXPECT_EQ(cap.CorruptFrames(), 1u);
  EXPECT_EQ(cap.Stats().dropped, 1u);  // a corrupt frame is a lost frame
  for (uint64_t i = 3; i < 20; ++i) ASSERT_EQ(cap.Grab(1000)->sequence, i);  // its buffer came back
}

TEST(DriversV4l2CaptureTest, UnplugTearsDownAndReopensWhenTheDeviceReturns) {
  const int fds_before = CountOpenFds();
  FakeV4l2Io fake;
  V4l2Capture cap(YuyvOptions(), &fake);
  ASSERT_TRUE(cap.Open());
  ASSERT_TRUE(cap.Start());
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(cap.Grab(1000));

  fake.Unplug();
  auto gone = cap.Grab(1000);
  ASSERT_FALSE(gone);
  EXPECT_EQ(gone.error().code, Errc::kDeviceGone);
  EXPECT_EQ(gone.error().sys_errno, ENODEV);
  // Full teardown: the old mappings and descriptor belong to the dead device.
  EXPECT_EQ(fake.MappedBuffers(), 0u);
  EXPECT_EQ(fake.OpenFds(), 0);
  EXPECT_EQ(CountOpenFds(), fds_before);
  EXPECT_TRUE(cap.IsGone());

  // Still unplugged: the grab looks for the node again within its timeout, then says so.
  auto still = cap.Grab(30);
  ASSERT_FALSE(still);
  EXPECT_EQ(still.error().code, Errc::kDeviceGone);
  EXPECT_EQ(fake.OpenFds(), 0);

  fake.Replug();
  auto back = cap.Grab(1000);
  ASSERT_TRUE(back) << back.error().ToString();
  EXPECT_EQ(back->sequence, 0u);  // a new device counts from 0
  EXPECT_EQ(cap.Stats().reopened, 1u);
  EXPECT_EQ(cap.Stats().dropped, 0u);
  EXPECT_EQ(cap.Width(), 320);
  EXPECT_EQ(cap.PixelFormat(), V4L2_PIX_FMT_YUYV);  // renegotiated, the fake reset to its default
  for (uint64_t i = 1; i < 50; ++i) ASSERT_EQ(cap.Grab(1000)->sequence, i);
  EXPECT_EQ(fake.MappedBuffers(), 4u);
  cap.Close();
  EXPECT_EQ(fake.MappedBuffers(), 0u);
  EXPECT_EQ(CountOpenFds(), fds_before);
}

TEST(DriversV4l2CaptureTest, GrabWaitsForTheDeviceToComeBack) {
  FakeV4l2Io fake;
  V4l2CaptureOptions o = YuyvOptions();
  o.reopen_interval_ms = 5;
  V4l2Capture cap(o, &fake);
  ASSERT_TRUE(cap.Open());
  ASSERT_TRUE(cap.Start());
  ASSERT_TRUE(cap.Grab(1000));
  fake.Unplug();
  ASSERT_EQ(cap.Grab(1000).error().code, Errc::kDeviceGone);
  // Replug once the grab has looked for the node and missed it; the same grab then gets a frame.
  const int opens = fake.OpenCalls();
  std::thread replugger([&] {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    while (fake.OpenCalls() <= opens && std::chrono::steady_clock::now() < deadline) std::this_thread::yield();
    fake.Replug();
  });
  auto frame = cap.Grab(5000);
  replugger.join();
  ASSERT_TRUE(frame) << frame.error().ToString();
  EXPECT_EQ(frame->sequence, 0u);
  EXPECT_EQ(cap.Stats().reopened, 1u);
  EXPECT_GT(fake.OpenCalls(), opens + 1);  // at least one miss, then the successful reopen
}

TEST(DriversV4l2CaptureTest, UnplugWhilePollingIsReported) {
  FakeV4l2Io fake;
  V4l2Capture cap(YuyvOptions(), &fake);
  ASSERT_TRUE(cap.Open());
  ASSERT_TRUE(cap.Start());
  fake.SetStalled(true);
  const int calls_before = fake.DqbufCalls();
  // Unplug once the grab has started waiting (its first DQBUF said EAGAIN); either way the grab
  // must end with kDeviceGone long before its 5 s timeout.
  std::thread unplugger([&] {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    while (fake.DqbufCalls() == calls_before && std::chrono::steady_clock::now() < deadline) std::this_thread::yield();
    fake.Unplug();
  });
  auto gone = cap.Grab(5000);
  unplugger.join();
  ASSERT_FALSE(gone);
  EXPECT_EQ(gone.error().code, Errc::kDeviceGone);
  EXPECT_EQ(fake.MappedBuffers(), 0u);
  EXPECT_EQ(fake.OpenFds(), 0);
}

TEST(DriversV4l2CaptureTest, UnsupportedFormatListsWhatTheDeviceOffers) {
  FakeV4l2Io fake;
  V4l2CaptureOptions o = YuyvOptions();
  o.fourcc = V4L2_PIX_FMT_RGB24;
  V4l2Capture cap(o, &fake);
  auto r = cap.Open();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kNotSupported);
  const std::string& m = r.error().message;
  EXPECT_NE(m.find("RGB3"), std::string::npos) << m;
  EXPECT_NE(m.find("YUYV 640x480 320x240"), std::string::npos) << m;
  EXPECT_NE(m.find("MJPG 1280x720 640x480"), std::string::npos) << m;
  EXPECT_NE(m.find("NV12 640x480"), std::string::npos) << m;
  EXPECT_FALSE(cap.IsOpen());
  EXPECT_EQ(fake.OpenFds(), 0);
}

TEST(DriversV4l2CaptureTest, DeviceWithOnlyUnconvertibleFormatsIsRefused) {
  FakeV4l2Options fo;
  fo.formats = {{V4L2_PIX_FMT_H264, {{1920, 1080}}}};
  FakeV4l2Io fake(fo);
  V4l2Capture cap(V4l2CaptureOptions{}, &fake);
  auto r = cap.Open();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kNotSupported);
  EXPECT_NE(r.error().message.find("H264 (not convertible) 1920x1080"), std::string::npos) << r.error().message;
}

TEST(DriversV4l2CaptureTest, BestFormatForCalibration) {
  {
    // Default fake: MJPG offers the largest frames.
    FakeV4l2Io fake;
    V4l2Capture cap(V4l2CaptureOptions{}, &fake);
    ASSERT_TRUE(cap.Open());
    EXPECT_EQ(cap.PixelFormat(), V4L2_PIX_FMT_MJPEG);
    EXPECT_EQ(cap.Width(), 1280);
    EXPECT_EQ(fake.CurrentFourcc(), V4L2_PIX_FMT_MJPEG);
  }
  {
    // Same size everywhere: uncompressed luma wins.
    FakeV4l2Options fo;
    fo.formats = {{V4L2_PIX_FMT_MJPEG, {{640, 480}}}, {V4L2_PIX_FMT_YUYV, {{640, 480}}},
                  {V4L2_PIX_FMT_GREY, {{640, 480}}}, {V4L2_PIX_FMT_NV12, {{640, 480}}}};
    FakeV4l2Io fake(fo);
    V4l2Capture cap(V4l2CaptureOptions{}, &fake);
    ASSERT_TRUE(cap.Open());
    EXPECT_EQ(cap.PixelFormat(), V4L2_PIX_FMT_GREY);
  }
  {
    // A requested size picks the format that offers it.
    FakeV4l2Io fake;
    V4l2CaptureOptions o;
    o.width = 320;
    o.height = 240;
    V4l2Capture cap(o, &fake);
    ASSERT_TRUE(cap.Open());
    EXPECT_EQ(cap.PixelFormat(), V4L2_PIX_FMT_YUYV);
    EXPECT_EQ(cap.Width(), 320);
    EXPECT_EQ(cap.Height(), 240);
  }
}

TEST(DriversV4l2CaptureTest, SFmtRefusalIsDetected) {
  // ENUM_FMT lists MJPG but S_FMT will not take it: current drivers substitute their first format,
  // old ones return EINVAL. Both must give the list of offered formats, not a wrong stream.
  for (bool einval : {false, true}) {
    FakeV4l2Options fo;
    fo.formats = {{V4L2_PIX_FMT_YUYV, {{640, 480}}}, {V4L2_PIX_FMT_MJPEG, {{640, 480}}}};
    fo.s_fmt_refuses = {V4L2_PIX_FMT_MJPEG};
    fo.s_fmt_einval = einval;
    FakeV4l2Io fake(fo);
    V4l2CaptureOptions o;
    o.fourcc = V4L2_PIX_FMT_MJPEG;
    V4l2Capture cap(o, &fake);
    auto r = cap.Open();
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, Errc::kNotSupported);
    EXPECT_NE(r.error().message.find("YUYV 640x480, MJPG 640x480"), std::string::npos) << r.error().message;
    EXPECT_EQ(fake.OpenFds(), 0);
  }
}

TEST(DriversV4l2CaptureTest, MjpegAndNv12StreamsConvert) {
  // A smooth image, so that JPEG compression stays within a few grey levels.
  auto gradient = [](uint64_t seq, int w, int h) {
    Image m = Image::Make(w, h, 1);
    for (int r = 0; r < h; ++r)
      for (int c = 0; c < w; ++c) m.row(r)[c] = static_cast<uint8_t>((c * 200 / w + r * 40 / h + seq) & 0xFF);
    return m;
  };
  for (uint32_t fourcc : {V4L2_PIX_FMT_MJPEG, V4L2_PIX_FMT_NV12}) {
    FakeV4l2Io fake;
    fake.SetFrameGenerator(gradient);
    V4l2CaptureOptions o;
    o.fourcc = fourcc;
    o.width = 640;
    o.height = 480;
    o.produce_bgr = true;
    V4l2Capture cap(o, &fake);
    ASSERT_TRUE(cap.Open());
    ASSERT_TRUE(cap.Start());
    for (uint64_t i = 0; i < 5; ++i) {
      auto frame = cap.Grab(1000);
      ASSERT_TRUE(frame) << frame.error().ToString();
      ASSERT_EQ(frame->sequence, i);
      ASSERT_EQ(frame->bgr.channels, 3);
      ASSERT_EQ(frame->bgr.width, 640);
      ASSERT_EQ(frame->bgr.height, 480);
      cv::Mat diff;
      cv::absdiff(AsMat(frame->grey), AsMat(gradient(i, 640, 480)), diff);
      EXPECT_LT(cv::mean(diff)[0], 1.5) << FourccToString(fourcc);
      if (fourcc == V4L2_PIX_FMT_NV12) {
        EXPECT_EQ(cv::countNonZero(diff), 0);
      }
    }
  }
}

TEST(DriversV4l2CaptureTest, StalledStreamTimesOutAndRecovers) {
  FakeV4l2Io fake;
  V4l2Capture cap(YuyvOptions(), &fake);
  ASSERT_TRUE(cap.Open());
  ASSERT_TRUE(cap.Start());
  ASSERT_TRUE(cap.Grab(1000));
  fake.SetStalled(true);
  auto r = cap.Grab(20);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kTimeout);
  fake.SetStalled(false);
  auto frame = cap.Grab(1000);
  ASSERT_TRUE(frame);
  EXPECT_EQ(frame->sequence, 1u);
}

TEST(DriversV4l2CaptureTest, ShortFramesAreAnErrorWithinTheTimeout) {
  FakeV4l2Io fake;
  fake.SetFrameBytesUsed(100);
  V4l2Capture cap(YuyvOptions(), &fake);
  ASSERT_TRUE(cap.Open());
  ASSERT_TRUE(cap.Start());
  auto r = cap.Grab(30);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kGarbledReply);
  EXPECT_GT(cap.CorruptFrames(), 0u);
}

TEST(DriversV4l2CaptureTest, RefusesNodesThatCannotCapture) {
  FakeV4l2Options fo;
  fo.device_caps = V4L2_CAP_META_CAPTURE | V4L2_CAP_STREAMING;
  FakeV4l2Io fake(fo);
  V4l2Capture cap(V4l2CaptureOptions{}, &fake);
  auto r = cap.Open();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kNotSupported);
  EXPECT_NE(r.error().message.find("metadata"), std::string::npos);
  EXPECT_EQ(fake.OpenFds(), 0);

  FakeV4l2Options no_stream;
  no_stream.device_caps = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_READWRITE;
  FakeV4l2Io fake2(no_stream);
  V4l2Capture cap2(V4l2CaptureOptions{}, &fake2);
  r = cap2.Open();
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("streaming"), std::string::npos);
}

TEST(DriversV4l2CaptureTest, FewerBuffersThanRequestedIsAnErrorWithoutLeaks) {
  FakeV4l2Options fo;
  fo.max_buffers = 2;
  FakeV4l2Io fake(fo);
  V4l2CaptureOptions o = YuyvOptions();
  o.buffer_count = 6;
  V4l2Capture cap(o, &fake);
  ASSERT_TRUE(cap.Open());
  auto r = cap.Start();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kNotSupported);
  EXPECT_EQ(fake.MappedBuffers(), 0u);
  EXPECT_EQ(fake.AllocatedBuffers(), 0u);
  cap.Close();
  EXPECT_EQ(fake.OpenFds(), 0);
}

TEST(DriversV4l2CaptureTest, WrongStateAndBadArguments) {
  FakeV4l2Io fake;
  V4l2Capture cap(YuyvOptions(), &fake);
  auto g = cap.Grab(10);
  ASSERT_FALSE(g);
  EXPECT_EQ(g.error().code, Errc::kNotOpen);
  auto s = cap.Start();
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().code, Errc::kNotOpen);

  V4l2CaptureOptions o = YuyvOptions();
  o.buffer_count = 0;
  V4l2Capture bad(o, &fake);
  auto r = bad.Open();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kInvalidArgument);

  V4l2CaptureOptions missing = YuyvOptions();
  missing.device = "/dev/video7";
  V4l2Capture none(missing, &fake);
  r = none.Open();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().sys_errno, ENOENT);
  EXPECT_EQ(fake.OpenFds(), 0);
}

TEST(DriversV4l2CaptureTest, RestartAfterStopStreamsAgain) {
  FakeV4l2Io fake;
  V4l2Capture cap(YuyvOptions(), &fake);
  ASSERT_TRUE(cap.Open());
  for (int round = 0; round < 3; ++round) {
    ASSERT_TRUE(cap.Start());
    for (uint64_t i = 0; i < 10; ++i) ASSERT_EQ(cap.Grab(1000)->sequence, i);
    ASSERT_TRUE(cap.Stop());
    EXPECT_EQ(fake.MappedBuffers(), 0u);
  }
  EXPECT_EQ(cap.Stats().dropped, 0u);
}

}  // namespace
}  // namespace ptzcal::drivers
