#include "drivers/uvc/uvc_spec.h"

#include "drivers/uvc/uvc_ptz.h"
#include "drivers/v4l2/pixel_format.h"
#include "drivers/v4l2/v4l2_capture.h"

namespace ptzcal::drivers {
namespace {

OptionIssues CheckUvc(const OptionValues& o) {
  OptionIssues issues;
  CheckDirection(o, "pan_dir", &issues);
  CheckDirection(o, "tilt_dir", &issues);
  return issues;
}

Result<std::unique_ptr<PtzDriver>> MakeUvc(const OptionValues& o, const DriverContext& context) {
  UvcPtzOptions u;
  u.device = o.String("device");
  u.pan_direction = static_cast<int>(o.Integer("pan_dir"));
  u.tilt_direction = static_cast<int>(o.Integer("tilt_dir"));
  return std::unique_ptr<PtzDriver>(std::make_unique<UvcPtz>(u, context.v4l2_io));
}

OptionIssues CheckV4l2(const OptionValues& o) {
  OptionIssues issues;
  const std::string format = o.String("format");
  if (format != "auto" && !FourccFromString(format))
    issues.push_back({"format", "'" + format + "' is not a V4L2 pixel format (YUYV, MJPG, NV12, GREY, ...) or auto"});
  return issues;
}

Result<std::unique_ptr<FrameSource>> MakeV4l2(const OptionValues& o, const DriverContext& context, TruePoseFn) {
  V4l2CaptureOptions c;
  c.device = o.String("device");
  c.width = static_cast<int>(o.Integer("width"));
  c.height = static_cast<int>(o.Integer("height"));
  if (const std::string format = o.String("format"); format != "auto") {
    auto fourcc = FourccFromString(format);
    if (!fourcc) return MakeError(Errc::kInvalidArgument, "'" + format + "' is not a V4L2 pixel format");
    c.fourcc = *fourcc;
  }
  c.buffer_count = static_cast<int>(o.Integer("buffers"));
  return std::unique_ptr<FrameSource>(std::make_unique<V4l2Capture>(c, context.v4l2_io));
}

}  // namespace

OptionSpec DirectionOption(std::string key, std::string doc) {
  return IntegerOption(std::move(key), std::move(doc), 1, -1, 1);
}

void CheckDirection(const OptionValues& options, const std::string& key, OptionIssues* issues) {
  if (options.Has(key) && options.Integer(key) == 0) issues->push_back({key, "must be 1 or -1, got 0"});
}

const PtzDriverSpec& UvcDriverSpec() {
  static const PtzDriverSpec spec = [] {
    PtzDriverSpec s;
    s.name = "uvc";
    s.summary = "UVC camera pan/tilt/zoom through V4L2 controls (arc-seconds)";
    s.options = {
        RequiredString("device", "the camera's V4L2 node, /dev/videoN"),
        DirectionOption("pan_dir", "-1 when the camera pans against the convention (pan right +)"),
        DirectionOption("tilt_dir", "-1 when the camera tilts against the convention (tilt up +), e.g. mounted upside down"),
    };
    s.check = CheckUvc;
    s.make = MakeUvc;
    return s;
  }();
  return spec;
}

const FrameSourceSpec& V4l2FrameSourceSpec() {
  static const FrameSourceSpec spec = [] {
    FrameSourceSpec s;
    s.name = "v4l2";
    s.summary = "a V4L2 capture device (a UVC camera, a capture card), mmap streaming";
    s.options = {
        RequiredString("device", "the capture node, /dev/videoN"),
        StringOption("format", "pixel format (YUYV, MJPG, NV12, GREY, ...) or auto: the best offered for calibration",
                     "auto"),
        IntegerOption("width", "frame width wanted (the nearest offered is used)", 640, 16, 16384),
        IntegerOption("height", "frame height wanted", 480, 16, 16384),
        IntegerOption("buffers", "mmap buffers requested", 4, 1, 32),
    };
    s.check = CheckV4l2;
    s.make = MakeV4l2;
    return s;
  }();
  return spec;
}

}  // namespace ptzcal::drivers
