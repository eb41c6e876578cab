// The `rtsp` entry of the driver table (drivers/registry/registry.h): frames from an IP camera's
// RTSP stream, decoded by the GStreamer module (rtsp_frame_source.h).
#pragma once

#include "drivers/common/driver_spec.h"

namespace ptzcal::drivers {

const FrameSourceSpec& RtspFrameSourceSpec();

}  // namespace ptzcal::drivers
