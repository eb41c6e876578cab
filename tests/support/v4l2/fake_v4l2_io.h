// FakeV4l2Io: a V4L2 capture device behind the V4l2Io interface, with the kernel's semantics for
// the ioctls the drivers use (QUERYCAP, ENUM_FMT, ENUM_FRAMESIZES, S_FMT/G_FMT, REQBUFS,
// QUERYBUF, QBUF, DQBUF, STREAMON/OFF, QUERYCTRL, G_CTRL/S_CTRL): EINVAL for what the device does
// not offer, EAGAIN when no buffer is done, EBUSY for REQBUFS 0 while buffers are mapped, buffers
// that cycle through the queue, sequence numbers that advance over dropped frames, and ENODEV on
// every call made through a file descriptor of an unplugged device. Frames come from a pluggable
// generator (a std::function), so the mock camera can feed rendered frames; the default is a
// moving test pattern. Each Open() returns a real file descriptor (an eventfd), so descriptor
// leaks show in /proc/self/fd.
#pragma once


#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include "drivers/common/image.h"
#include "drivers/v4l2/v4l2_io.h"

namespace ptzcal::testing {

struct FakeV4l2Format {
  uint32_t fourcc = 0;
  std::vector<std::pair<int, int>> sizes;
};

struct FakeV4l2Control {
  uint32_t id = 0;
  int32_t minimum = 0;
  int32_t maximum = 0;
  int32_t step = 1;
  int32_t default_value = 0;
  uint32_t flags = 0;
};

struct FakeV4l2Options {
  std::string path = "/dev/video0";
  std::string driver = "uvcvideo";
  std::string card = "Fake PTZ Camera";
  std::string bus_info = "usb-0000:00:14.0-1";
  uint32_t device_caps = 0;  // 0 = VIDEO_CAPTURE | STREAMING
  std::vector<FakeV4l2Format> formats;  // empty = YUYV 640x480 + 320x240, MJPG 1280x720, NV12 640x480
  // Old drivers answer S_FMT of an unoffered pixel format with EINVAL; current ones substitute the
  // first format they offer. Both exist; both must be handled.
  bool s_fmt_einval = false;
  std::vector<uint32_t> s_fmt_refuses;  // listed by ENUM_FMT, yet refused by S_FMT (broken drivers)
  uint32_t max_buffers = 32;
  std::vector<FakeV4l2Control> controls;
};

// Fills one frame: grey (1 channel, encoded with neutral chroma) or BGR (3) of width x height. A
// plain image, so that a daemon linking the fake maps no OpenCV (bench/daemon).
using FakeFrameGenerator = std::function<drivers::Image(uint64_t sequence, int width, int height)>;

// The default pattern: grey level (x + 3 * y + sequence) mod 256, so a frame's content tells its
// sequence number.
drivers::Image FakeTestPattern(uint64_t sequence, int width, int height);

class FakeV4l2Io final : public drivers::V4l2Io {
 public:
  explicit FakeV4l2Io(FakeV4l2Options options = {});
  ~FakeV4l2Io() override;

  int Open(const std::string& path, int flags) override;
  int Close(int fd) override;
  int Ioctl(int fd, unsigned long request, void* arg) override;
  int Mmap(int fd, size_t length, off_t offset, void** addr) override;
  int Munmap(void* addr, size_t length) override;
  int Poll(int fd, short events, int timeout_ms, short* revents) override;

  // Knobs.
  void SetFrameGenerator(FakeFrameGenerator generator);
  void DropFrames(int n);           // the next n frames find no queued buffer: sequence skips them
  void CorruptNextFrame();          // the next frame is returned with V4L2_BUF_FLAG_ERROR
  void SetStalled(bool stalled);    // no frame becomes ready (a silent UVC stream)
  void SetFrameBytesUsed(uint32_t bytes);  // 0 = the format's size; else a short frame
  void Unplug();  // fds die (ENODEV), the node disappears (open: ENOENT); mappings stay valid
  void Replug();  // the node comes back as a new device

  // Observations.
  int OpenFds() const;
  size_t MappedBuffers() const;
  size_t AllocatedBuffers() const;
  bool Streaming() const;
  uint64_t FramesProduced() const;
  uint32_t CurrentFourcc() const;
  int32_t ControlValue(uint32_t id) const;
  std::vector<std::pair<uint32_t, int32_t>> ControlWrites() const;  // every successful S_CTRL
  int DqbufCalls() const;
  int OpenCalls() const;  // every Open(), successful or not

 private:
  struct Mapping {
    std::shared_ptr<std::vector<uint8_t>> memory;
    size_t length = 0;
  };
  struct BufferSlot {
    std::shared_ptr<std::vector<uint8_t>> memory;
    bool queued = false;
    bool done = false;
    uint32_t bytesused = 0;
    uint32_t sequence = 0;
    uint32_t flags = 0;
    int64_t timestamp_ns = 0;
  };

  int IoctlLocked(int fd, unsigned long request, void* arg);
  bool ProduceFrameLocked();  // fills the oldest queued buffer; false when none is queued or stalled
  void EncodeLocked(const drivers::Image& image, std::vector<uint8_t>* out, uint32_t* bytes);
  void FillFormatLocked(uint32_t fourcc, int width, int height);
  bool FdAliveLocked(int fd) const;

  FakeV4l2Options options_;
  mutable std::mutex mu_;
  FakeFrameGenerator generator_;
  std::map<int, int> fds_;  // fd -> device generation it was opened on
  int generation_ = 0;
  bool present_ = true;
  // Device state (reset on replug).
  uint32_t fourcc_ = 0;
  int width_ = 0, height_ = 0;
  uint32_t bytes_per_line_ = 0, size_image_ = 0;
  std::vector<BufferSlot> buffers_;
  std::vector<uint32_t> queue_order_;  // indices queued, oldest first
  std::vector<uint32_t> done_order_;
  bool streaming_ = false;
  int owner_fd_ = -1;
  uint32_t sequence_ = 0;
  int drop_next_ = 0;
  bool corrupt_next_ = false;
  bool stalled_ = false;
  uint32_t bytes_used_override_ = 0;
  uint64_t produced_ = 0;
  int dqbuf_calls_ = 0;
  int open_calls_ = 0;
  std::map<void*, Mapping> mappings_;
  std::map<uint32_t, int32_t> control_values_;
  std::vector<std::pair<uint32_t, int32_t>> control_writes_;
};

}  // namespace ptzcal::testing
