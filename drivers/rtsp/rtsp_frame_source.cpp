#include "drivers/rtsp/rtsp_frame_source.h"

#include <algorithm>
#include <cstring>
#include <mutex>

#include "base/module_loader.h"
#include "drivers/common/clock.h"

namespace ptzcal::drivers {
namespace {

int64_t NowNs() { return MonotonicClock().NowNs(); }

// The module, loaded once per process and never unloaded: GStreamer keeps threads and a registry
// for the life of the process once initialised.
Result<MakeRtspStreamFn*> LoadModule() {
  static std::mutex mutex;
  static MakeRtspStreamFn* make = nullptr;
  static std::string error;
  std::lock_guard lock(mutex);
  if (make) return make;
  auto path = FindModule(kRtspModuleFile, ModuleSearchDirs("PTZCAL_MODULE_DIR"));
  if (!path) return MakeError(Errc::kNotSupported, "the rtsp frame source needs its GStreamer module: " + path.error());
  auto module = LoadedModule::Open(*path);
  if (!module) return MakeError(Errc::kNotSupported, "the rtsp frame source: " + module.error());
  auto symbol = module->Symbol<MakeRtspStreamFn>(kMakeRtspStreamSymbol);
  if (!symbol) return MakeError(Errc::kNotSupported, "the rtsp frame source: " + symbol.error());
  module->Leak();
  make = *symbol;
  return make;
}

}  // namespace

std::string RtspUrlShown(const std::string& url) {
  std::string s = url;
  if (const size_t scheme = s.find("://"); scheme != std::string::npos) s = s.substr(scheme + 3);
  const size_t slash = s.find('/');
  const size_t at = s.rfind('@', slash == std::string::npos ? s.size() : slash);
  if (at != std::string::npos) s = s.substr(at + 1);
  return s;
}

RtspFrameSource::RtspFrameSource(RtspStreamOptions options) : options_(std::move(options)) {}

RtspFrameSource::~RtspFrameSource() { Close(); }

std::string RtspFrameSource::Name() const { return "rtsp[" + RtspUrlShown(options_.url) + "]"; }

Result<void> RtspFrameSource::Open() {
  if (stream_) return {};
  auto make = LoadModule();
  if (!make) return std::unexpected(make.error());
  auto stream = (**make)(options_);
  if (!stream) return std::unexpected(stream.error());
  std::lock_guard lock(stream_mutex_);
  stream_ = std::move(*stream);
  return {};
}

void RtspFrameSource::Close() {
  if (!stream_) return;
  (void)Stop();
  std::lock_guard lock(stream_mutex_);
  stream_.reset();
}

Result<void> RtspFrameSource::Start() {
  if (!stream_) return MakeError(Errc::kNotOpen, Name() + " is not open");
  if (auto r = stream_->Start(); !r) return r;
  streaming_ = true;
  return {};
}

Result<void> RtspFrameSource::Stop() {
  if (stream_ && streaming_) stream_->Stop();
  streaming_ = false;
  return {};
}

Result<Frame> RtspFrameSource::Grab(int timeout_ms) {
  if (!stream_ || !streaming_) return MakeError(Errc::kNotOpen, Name() + " is not streaming");
  auto raw = stream_->Grab(NowNs(), timeout_ms);
  if (!raw) return std::unexpected(raw.error());
  Frame f;
  f.sequence = raw->sequence;
  f.timestamp_ns = raw->arrival_ns;
  width_ = raw->width;
  height_ = raw->height;
  if (raw->channels == 3) {
    f.bgr = Image::Make(raw->width, raw->height, 3);
    std::memcpy(f.bgr.pixels.data(), raw->pixels.data(), std::min(raw->pixels.size(), f.bgr.pixels.size()));
    f.grey = Image::Make(raw->width, raw->height, 1);
    for (size_t i = 0; i < f.grey.pixels.size(); ++i) {
      const uint8_t* p = f.bgr.pixels.data() + 3 * i;  // Rec. 601 luma, rounded as OpenCV's BGR2GRAY
      f.grey.pixels[i] = static_cast<uint8_t>((4899 * p[2] + 9617 * p[1] + 1868 * p[0] + 8192) >> 14);
    }
  } else {
    f.grey = Image::Make(raw->width, raw->height, 1);
    std::memcpy(f.grey.pixels.data(), raw->pixels.data(), std::min(raw->pixels.size(), f.grey.pixels.size()));
  }
  return f;
}

FrameSourceStats RtspFrameSource::Stats() const {
  FrameSourceStats s;
  if (!stream_) return s;
  const RtspStreamStats r = stream_->Stats();
  s.frames = r.frames;
  s.dropped = r.dropped;
  s.reopened = r.recovered;
  return s;
}

std::string RtspFrameSource::CurrentFault() const {
  std::lock_guard lock(stream_mutex_);
  return stream_ ? stream_->Outage() : std::string();
}

}  // namespace ptzcal::drivers
