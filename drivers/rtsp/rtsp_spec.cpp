#include "drivers/rtsp/rtsp_spec.h"

#include "drivers/rtsp/rtsp_frame_source.h"

namespace ptzcal::drivers {
namespace {

OptionIssues CheckRtsp(const OptionValues& o) {
  OptionIssues issues;
  const std::string url = o.String("url");
  // Built with append(): GCC 12 warns falsely (-Wrestrict, PR 105329) on chained operator+.
  std::string why = "'";
  if (url.rfind("rtsp://", 0) != 0 && url.rfind("rtsps://", 0) != 0)
    issues.push_back({"url", why.append(url).append("' is not an rtsp:// (or rtsps://) URL")});
  else if (const std::string shown = RtspUrlShown(url); shown.empty() || shown[0] == '/')
    issues.push_back({"url", why.append(url).append("' names no host")});
  return issues;
}

Result<std::unique_ptr<FrameSource>> MakeRtsp(const OptionValues& o, const DriverContext&, TruePoseFn) {
  RtspStreamOptions r;
  r.url = o.String("url");
  r.tcp = o.String("transport") == "tcp";
  r.latency_ms = static_cast<int>(o.Integer("latency_ms"));
  return std::unique_ptr<FrameSource>(std::make_unique<RtspFrameSource>(r));
}

}  // namespace

const FrameSourceSpec& RtspFrameSourceSpec() {
  static const FrameSourceSpec spec = [] {
    FrameSourceSpec s;
    s.name = "rtsp";
    s.summary = "an IP camera's RTSP stream (H.264, H.265, MJPEG), decoded by GStreamer";
    s.options = {
        RequiredString("url", "the stream, rtsp://[user:password@]host[:port]/path"),
        StringOption("transport", "RTP over the RTSP connection (tcp) or over UDP", "tcp", {"tcp", "udp"}),
        IntegerOption("latency_ms", "the jitter buffer: frames wait this long for late packets", 50, 0, 5000),
    };
    s.check = CheckRtsp;
    s.make = MakeRtsp;
    return s;
  }();
  return spec;
}

}  // namespace ptzcal::drivers
