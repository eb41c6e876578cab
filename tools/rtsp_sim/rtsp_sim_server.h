// RtspSimServer: a simulated IP camera's video side, an RTSP server (GStreamer's gst-rtsp-server)
// streaming what a simulated head points at, rendered by the synthetic frame source
// (drivers/mock/synthetic_frame_source.h, the calibration library's renderer) at that head's true
// pose. With the ONVIF server of tools/onvif_sim over the same head it is `ptzcal sim-ip`; the
// tests of the rtsp frame source use it alone.
//
// Frames are rendered only while a client plays the stream, paced at fps on CLOCK_MONOTONIC, and
// pushed into appsrc ! videoconvert ! jpegenc ! rtpjpegpay (MJPEG, plugins-good) or x264enc !
// rtph264pay (H.264, plugins-ugly). With stamp_serial each frame carries its serial number in its
// top row of 8x8 blocks (ReadSerialStamp), so a test can tell which render a decoded frame is and
// when it was rendered (RenderTimeNs).
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "drivers/common/driver_error.h"
#include "drivers/common/driver_spec.h"
#include "drivers/mock/synthetic_frame_source.h"

namespace ptzcal::sim_ip {

enum class RtspSimEncoding { kMjpeg, kH264 };

struct RtspSimOptions {
  std::string bind_address = "127.0.0.1";
  uint16_t port = 0;  // 0: an ephemeral port (port() says which)
  std::string path = "/stream";
  int fps = 15;
  RtspSimEncoding encoding = RtspSimEncoding::kMjpeg;
  int jpeg_quality = 90;
  drivers::SyntheticCamera camera;  // the hidden camera; its image size is the stream's
  bool stamp_serial = false;
};

class RtspSimServer {
 public:
  RtspSimServer(drivers::TruePoseFn pose, RtspSimOptions options = {});
  ~RtspSimServer();
  RtspSimServer(const RtspSimServer&) = delete;
  RtspSimServer& operator=(const RtspSimServer&) = delete;

  // Starts serving (again, after Stop(), on the same port when it had one).
  drivers::Result<void> Start();
  // Drops every client and closes the port.
  void Stop();

  uint16_t port() const { return port_; }
  std::string url() const;  // rtsp://127.0.0.1:<port>/stream
  uint64_t frames_rendered() const { return serial_.load(); }
  // CLOCK_MONOTONIC when the frame of this serial was rendered (the last 1000 are kept).
  std::optional<int64_t> RenderTimeNs(uint64_t serial) const;
  // The media pipelines built so far (one per client session after each start).
  int media_built() const { return media_built_.load(); }

  // Holds the stream: no frame is rendered or sent while paused (the session stays up).
  void SetPaused(bool paused) { paused_ = paused; }

  // The serial stamped into a frame, when the stamp reads cleanly.
  static std::optional<uint64_t> ReadSerialStamp(const cv::Mat& grey);

  struct Impl;

 private:
  void Feed();

  drivers::TruePoseFn pose_;
  RtspSimOptions options_;
  uint16_t port_ = 0;
  std::unique_ptr<drivers::SyntheticFrameSource> renderer_;
  std::unique_ptr<Impl> impl_;
  std::atomic<uint64_t> serial_{0};
  std::atomic<bool> paused_{false};
  std::atomic<int> media_built_{0};
  mutable std::mutex times_mutex_;
  std::map<uint64_t, int64_t> render_times_;
};

}  // namespace ptzcal::sim_ip
