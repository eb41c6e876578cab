// V4l2Capture: a FrameSource on a V4L2 video capture node (a UVC camera, v4l2loopback), shaped like
// libcamera's V4L2VideoDevice: capability check, format negotiation, memory-mapped streaming with a
// configurable buffer count, non-blocking dequeue with poll and a timeout, sequence gaps counted as
// drops, conversion to grey/BGR, and recovery from unplug (ENODEV: full teardown, then reopen).
// Protocol facts: docs/hardware-protocols.md sections 5.1-5.6; usage in docs/hardware.md.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "drivers/common/driver_error.h"
#include "drivers/frame_source.h"
#include "drivers/v4l2/pixel_format.h"
#include "drivers/v4l2/v4l2_io.h"

namespace ptzcal::drivers {

struct V4l2CaptureOptions {
  std::string device = "/dev/video0";
  // The pixel format wanted; empty = the best the device offers for calibration (CalibrationRank).
  std::optional<uint32_t> fourcc;
  // The frame size wanted; 0 x 0 = the largest the chosen format offers. Otherwise the offered
  // size nearest to it, and the driver's answer to VIDIOC_S_FMT is what is used.
  int width = 0;
  int height = 0;
  int buffer_count = 4;  // mmap buffers requested (the driver may grant more; fewer is an error)
  bool produce_bgr = false;
  // While the device is gone, Grab() looks for it again this often, within its timeout.
  int reopen_interval_ms = 100;
};

// One pixel format the device offers and the frame sizes it lists for it.
struct V4l2FormatInfo {
  uint32_t fourcc = 0;
  std::string description;
  std::vector<std::pair<int, int>> sizes;  // discrete sizes, or the maximum of a stepwise range
};

class V4l2Capture final : public FrameSource {
 public:
  // `io` is borrowed and must outlive this object; nullptr = the real system calls.
  explicit V4l2Capture(V4l2CaptureOptions options, V4l2Io* io = nullptr);
  ~V4l2Capture() override;
  V4l2Capture(const V4l2Capture&) = delete;
  V4l2Capture& operator=(const V4l2Capture&) = delete;

  std::string Name() const override;  // "v4l2[/dev/video0]"
  Result<void> Open() override;
  void Close() override;
  bool IsOpen() const override { return state_ != State::kClosed && state_ != State::kGone; }

  Result<void> Start() override;
  Result<void> Stop() override;

  // The next frame. While the device is gone (after kDeviceGone), the call first tries to reopen
  // it and restart streaming, every reopen_interval_ms within timeout_ms; kDeviceGone when the
  // node is still missing at the deadline.
  Result<Frame> Grab(int timeout_ms) override;

  int Width() const override { return layout_.width; }
  int Height() const override { return layout_.height; }
  FrameSourceStats Stats() const override { return stats_; }

  // Full teardown and reopen, restoring the streaming state it had.
  Result<void> Reopen();

  uint32_t PixelFormat() const { return layout_.fourcc; }
  const PixelLayout& Layout() const { return layout_; }
  const std::vector<V4l2FormatInfo>& OfferedFormats() const { return formats_; }
  std::string Card() const { return card_; }
  std::string BusInfo() const { return bus_info_; }
  bool IsStreaming() const { return state_ == State::kStreaming; }
  bool IsGone() const { return state_ == State::kGone; }
  size_t MappedBuffers() const { return buffers_.size(); }
  uint64_t CorruptFrames() const { return corrupt_frames_; }  // V4L2_BUF_FLAG_ERROR, re-queued

 private:
  enum class State { kClosed, kOpen, kStreaming, kGone };

  struct Buffer {
    void* addr = nullptr;
    size_t length = 0;
    bool queued = false;
  };

  Result<void> OpenDevice();
  Result<void> EnumerateFormats();
  Result<void> NegotiateFormat();
  Result<void> StartStreaming();
  Result<void> QueueBuffer(uint32_t index);
  void ReleaseBuffers();  // STREAMOFF (errors ignored), munmap, REQBUFS 0
  void Teardown();        // ReleaseBuffers, then close
  Result<Frame> GoneError(const std::string& what, int err);
  std::string OfferedText() const;

  V4l2CaptureOptions options_;
  V4l2Io* io_;
  State state_ = State::kClosed;
  bool want_streaming_ = false;  // restored by Reopen()
  int fd_ = -1;
  std::string card_;
  std::string bus_info_;
  std::vector<V4l2FormatInfo> formats_;
  PixelLayout layout_;
  size_t size_image_ = 0;
  std::vector<Buffer> buffers_;
  std::optional<uint32_t> last_sequence_;
  FrameSourceStats stats_;
  uint64_t corrupt_frames_ = 0;
};

}  // namespace ptzcal::drivers
