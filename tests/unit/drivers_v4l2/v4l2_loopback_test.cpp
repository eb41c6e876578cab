// The same capture checks against the real kernel: a v4l2loopback node fed by this test, and a
// real camera named by PTZCAL_TEST_V4L2_DEVICE. Both skip with a message when absent (always on
// the build host, whose kernel has no V4L2); docs/hardware.md says how to run them.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <linux/videodev2.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "drivers/v4l2/v4l2_capture.h"

namespace ptzcal::drivers {
namespace {

// The first /dev/videoN whose driver is v4l2loopback, or "".
std::string FindLoopback() {
  for (int n = 0; n < 64; ++n) {
    const std::string path = "/dev/video" + std::to_string(n);
    const int fd = ::open(path.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) continue;
    v4l2_capability cap{};
    const bool ok = ::ioctl(fd, VIDIOC_QUERYCAP, &cap) == 0 &&
                    std::strncmp(reinterpret_cast<const char*>(cap.driver), "v4l2 loopback", 13) == 0;
    ::close(fd);
    if (ok) return path;
  }
  return "";
}

TEST(DriversV4l2LoopbackTest, StreamsWhatIsWrittenIn) {
  const std::string device = FindLoopback();
  if (device.empty())
    GTEST_SKIP() << "no v4l2loopback device (sudo modprobe v4l2loopback exclusive_caps=0; see docs/hardware.md)";
  constexpr int kW = 640, kH = 480;
  const int out = ::open(device.c_str(), O_WRONLY | O_CLOEXEC);
  ASSERT_GE(out, 0) << std::strerror(errno);
  v4l2_format fmt{};
  fmt.type = V4L2_BUF_TYPE_VIDEO_OUTPUT;
  fmt.fmt.pix.width = kW;
  fmt.fmt.pix.height = kH;
  fmt.fmt.pix.pixelformat = V4L2_PIX_FMT_YUYV;
  fmt.fmt.pix.field = V4L2_FIELD_NONE;
  fmt.fmt.pix.bytesperline = 2 * kW;
  fmt.fmt.pix.sizeimage = 2 * kW * kH;
  ASSERT_EQ(::ioctl(out, VIDIOC_S_FMT, &fmt), 0) << std::strerror(errno);

  std::atomic<bool> stop{false};
  std::thread writer([&] {
    std::vector<uint8_t> frame(2 * kW * kH);
    for (uint32_t k = 0; !stop; ++k) {
      for (int r = 0; r < kH; ++r)
        for (int c = 0; c < kW; ++c) {
          frame[2 * (r * kW + c)] = static_cast<uint8_t>((c + k) & 0xFF);
          frame[2 * (r * kW + c) + 1] = 128;
        }
      if (::write(out, frame.data(), frame.size()) < 0) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));  // a 100 fps source
    }
  });

  V4l2CaptureOptions o;
  o.device = device;
  o.fourcc = V4L2_PIX_FMT_YUYV;
  o.width = kW;
  o.height = kH;
  V4l2Capture cap(o);
  auto opened = cap.Open();
  if (opened) opened = cap.Start();
  bool ok = static_cast<bool>(opened);
  std::string why = opened ? "" : opened.error().ToString();
  uint64_t first = 0, last = 0;
  for (int i = 0; ok && i < 50; ++i) {
    auto f = cap.Grab(2000);
    if (!f) {
      ok = false;
      why = f.error().ToString();
      break;
    }
    if (i == 0) first = f->sequence;
    EXPECT_TRUE(i == 0 || f->sequence > last);
    last = f->sequence;
    // Every row of the written pattern is a ramp of slope 1.
    EXPECT_EQ(static_cast<uint8_t>(f->grey.at(10, 11) - f->grey.at(10, 10)), 1);
  }
  cap.Close();
  stop = true;
  writer.join();
  ::close(out);
  ASSERT_TRUE(ok) << why;
  EXPECT_EQ(cap.Stats().frames, 50u);
  EXPECT_EQ(cap.Stats().dropped, last - first + 1 - 50);
}

TEST(DriversV4l2CameraTest, StreamsFromTheNamedCamera) {
  const char* device = std::getenv("PTZCAL_TEST_V4L2_DEVICE");
  if (device == nullptr || *device == '\0')
    GTEST_SKIP() << "set PTZCAL_TEST_V4L2_DEVICE=/dev/videoN to run against a real camera";
  V4l2CaptureOptions o;
  o.device = device;
  o.produce_bgr = true;
  V4l2Capture cap(o);
  auto r = cap.Open();
  ASSERT_TRUE(r) << r.error().ToString();
  ASSERT_TRUE(cap.Start());
  uint64_t last = 0;
  for (int i = 0; i < 100; ++i) {
    auto f = cap.Grab(3000);
    ASSERT_TRUE(f) << f.error().ToString();
    EXPECT_EQ(f->grey.width, cap.Width());
    EXPECT_EQ(f->bgr.channels, 3);
    EXPECT_TRUE(i == 0 || f->sequence > last);
    last = f->sequence;
  }
  ASSERT_TRUE(cap.Stop());
  std::printf("%s (%s): %s %dx%d, %llu frames, %llu dropped\n", device, cap.Card().c_str(),
              FourccToString(cap.PixelFormat()).c_str(), cap.Width(), cap.Height(),
              static_cast<unsigned long long>(cap.Stats().frames), static_cast<unsigned long long>(cap.Stats().dropped));
}

}  // namespace
}  // namespace ptzcal::drivers
