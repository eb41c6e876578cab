// FrameSource: where the daemon's calibration frames come from (V4L2 capture, RTSP, the mock
// camera's renderer). Frames arrive as 8-bit grey (what the front end works on) and, when asked
// for, BGR, as drivers::Image (a plain buffer: the drivers link no image library).
#pragma once

#include <cstdint>
#include <string>

#include "drivers/common/driver_error.h"
#include "drivers/common/image.h"

namespace ptzcal::drivers {

struct Frame {
  uint64_t sequence = 0;       // as the device counts; gaps are drops
  int64_t timestamp_ns = 0;    // CLOCK_MONOTONIC
  Image grey;                  // 1 channel, always set
  Image bgr;                   // 3 channels (B, G, R), empty unless the source was configured to produce it
};

struct FrameSourceStats {
  uint64_t frames = 0;
  uint64_t dropped = 0;   // sequence gaps
  uint64_t reopened = 0;  // recoveries after the device went away
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;

  virtual std::string Name() const = 0;
  virtual Result<void> Open() = 0;
  virtual void Close() = 0;
  virtual bool IsOpen() const = 0;

  virtual Result<void> Start() = 0;
  virtual Result<void> Stop() = 0;

  // The next frame, waiting at most timeout_ms (kTimeout then). kDeviceGone when unplugged.
  virtual Result<Frame> Grab(int timeout_ms) = 0;

  virtual int Width() const = 0;
  virtual int Height() const = 0;
  virtual FrameSourceStats Stats() const = 0;

  // Why the source cannot deliver frames now, while it recovers on its own (a network stream that
  // dropped and is reconnecting); empty when it is fine or has no such state. Unlike the rest of
  // the interface it may be called from any thread while the source is open (status reads it).
  virtual std::string CurrentFault() const { return {}; }
};

}  // namespace ptzcal::drivers
