// The boundary between the `rtsp` frame source (rtsp_frame_source.h, linked into every program)
// and its GStreamer half (rtsp_stream_gst.cpp, a module loaded with dlopen only when
// [frames] source = "rtsp"): a daemon configured otherwise never maps GStreamer. Nothing here
// includes GStreamer or OpenCV; frames cross as plain bytes.
//
// The stream: rtspsrc ! decodebin ! videoconvert ! appsink (max-buffers=1, drop=true), so the
// decoder never queues frames behind the one a grab wants; a supervisor thread watches the bus and
// a stall timer, tears the pipeline down when the stream drops and rebuilds it with backoff.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "drivers/common/driver_error.h"

namespace ptzcal::drivers {

struct RtspStreamOptions {
  std::string url;                  // rtsp://[user:password@]host[:port]/path
  bool tcp = true;                  // RTP interleaved in the RTSP connection (else RTP over UDP)
  int latency_ms = 50;              // rtspsrc's jitter buffer
  bool bgr = false;                 // frames as BGR (else 8-bit grey)
  int connect_timeout_ms = 5000;    // TCP connect / first answer of the server
  int stall_timeout_ms = 2000;      // no frame for this long while playing: the stream dropped
  int backoff_initial_ms = 100;     // first wait before reconnecting; doubles up to backoff_max_ms
  int backoff_max_ms = 2000;
};

struct RtspRawFrame {
  int width = 0;
  int height = 0;
  int channels = 1;                 // 1 grey, 3 BGR; rows packed (width * channels bytes)
  uint64_t sequence = 0;            // counted by the source from 1; gaps are frames the sink dropped
  int64_t arrival_ns = 0;           // CLOCK_MONOTONIC when the decoded frame reached the sink
  std::vector<uint8_t> pixels;
};

struct RtspStreamStats {
  uint64_t frames = 0;
  uint64_t dropped = 0;             // decoded frames replaced in the sink before anyone took them
  uint64_t reconnects = 0;          // pipelines rebuilt after the stream dropped
  uint64_t recovered = 0;           // of those, the ones that delivered a frame again
};

class RtspStream {
 public:
  virtual ~RtspStream() = default;
  // Builds the pipeline and sets it playing; connection happens in the background.
  virtual Result<void> Start() = 0;
  virtual void Stop() = 0;
  // The first frame that reached the sink after after_ns (CLOCK_MONOTONIC), waiting at most
  // timeout_ms. kDeviceGone while the stream is down (the message says why and that it is
  // reconnecting); at once when the stream has failed and never delivered since Start().
  virtual Result<RtspRawFrame> Grab(int64_t after_ns, int timeout_ms) = 0;
  // Why the stream is down now, empty while it flows (or is stopped). Any thread.
  virtual std::string Outage() const = 0;
  virtual RtspStreamStats Stats() const = 0;
};

// The module's one entry point, resolved by name.
using MakeRtspStreamFn = Result<std::unique_ptr<RtspStream>>(const RtspStreamOptions& options);
inline constexpr const char kMakeRtspStreamSymbol[] = "ptzcal_make_rtsp_stream";
inline constexpr const char kRtspModuleFile[] = "ptzcal_rtsp.so";

}  // namespace ptzcal::drivers
