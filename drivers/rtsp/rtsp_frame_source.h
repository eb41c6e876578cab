// RtspFrameSource: a FrameSource on an RTSP stream (an IP camera's H.264/H.265/MJPEG), decoded by
// GStreamer in a module (rtsp_stream.h) that is loaded on Open(), so that only a daemon whose
// frames come over RTSP maps GStreamer. A grab returns the first frame decoded after the grab was
// asked for, never one buffered from before; while the stream is down the module reconnects with
// backoff and CurrentFault() says so. Usage and the plugins it needs: docs/hardware.md.
#pragma once

#include <memory>
#include <mutex>
#include <string>

#include "drivers/frame_source.h"
#include "drivers/rtsp/rtsp_stream.h"

namespace ptzcal::drivers {

class RtspFrameSource final : public FrameSource {
 public:
  explicit RtspFrameSource(RtspStreamOptions options);
  ~RtspFrameSource() override;

  std::string Name() const override;  // "rtsp[host:port/path]", without credentials
  // Loads the GStreamer module and prepares the stream (no network yet). kNotSupported when the
  // module or GStreamer's plugins are missing.
  Result<void> Open() override;
  void Close() override;
  bool IsOpen() const override { return stream_ != nullptr; }
  Result<void> Start() override;  // connects in the background
  Result<void> Stop() override;
  // The first frame decoded after this call began. kDeviceGone while the stream is down (after
  // timeout_ms, or at once when it never came up since Start()), kTimeout when it is up but slow.
  Result<Frame> Grab(int timeout_ms) override;
  int Width() const override { return width_; }
  int Height() const override { return height_; }
  FrameSourceStats Stats() const override;
  std::string CurrentFault() const override;

 private:
  RtspStreamOptions options_;
  // Set and reset on the thread that opens the source, read by CurrentFault() from any thread.
  mutable std::mutex stream_mutex_;
  std::unique_ptr<RtspStream> stream_;
  bool streaming_ = false;
  int width_ = 0;
  int height_ = 0;
};

// "host:port/path" of an rtsp:// URL, without scheme and credentials (names and messages).
std::string RtspUrlShown(const std::string& url);

}  // namespace ptzcal::drivers
