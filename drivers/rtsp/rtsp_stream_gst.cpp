// The GStreamer half of the `rtsp` frame source (rtsp_stream.h), built as a module that the
// source loads with dlopen: only a configuration with [frames] source = "rtsp" maps GStreamer.
//
// rtspsrc ! decodebin ! videoconvert ! video/x-raw,format=GRAY8|BGR ! appsink. The appsink runs
// unsynchronised (sync=false: a frame is handed on when decoded, not when its timestamp comes
// due), with one buffer that a newer one replaces (max-buffers=1 drop=true), and its new-sample
// callback copies each decoded frame into one slot stamped with CLOCK_MONOTONIC. A grab asked at
// time T waits for a frame that reached the slot after T, so a frame decoded before the head
// settled is never handed out as if it were newer.
#include <gst/app/gstappsink.h>
#include <gst/gst.h>
#include <gst/video/video.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <mutex>
#include <string>
#include <thread>

#include "drivers/rtsp/rtsp_stream.h"

namespace ptzcal::drivers {
namespace {

int64_t NowNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// GStreamer is initialised once per process and never deinitialised (its registry and threads
// outlive any one stream; the module stays loaded).
Result<void> InitGstreamer() {
  static std::once_flag once;
  static std::string error;
  std::call_once(once, [] {
    GError* err = nullptr;
    if (!gst_init_check(nullptr, nullptr, &err)) {
      error = std::string("cannot initialise GStreamer: ") + (err ? err->message : "unknown error");
      if (err) g_error_free(err);
    }
  });
  if (!error.empty()) return MakeError(Errc::kNotSupported, error);
  return {};
}

// The URL as messages may show it: a password in it replaced by ***.
std::string Redacted(const std::string& url) {
  const size_t scheme = url.find("://");
  const size_t at = url.find('@', scheme == std::string::npos ? 0 : scheme + 3);
  if (scheme == std::string::npos || at == std::string::npos) return url;
  const size_t colon = url.find(':', scheme + 3);
  if (colon == std::string::npos || colon > at) return url;
  return url.substr(0, colon + 1) + "***" + url.substr(at);
}

bool HasElement(const char* name) {
  GstElementFactory* f = gst_element_factory_find(name);
  if (!f) return false;
  gst_object_unref(f);
  return true;
}

class GstRtspStream final : public RtspStream {
 public:
  explicit GstRtspStream(RtspStreamOptions options) : options_(std::move(options)), shown_url_(Redacted(options_.url)) {}
  ~GstRtspStream() override { Stop(); }

  Result<void> Start() override {
    if (auto r = InitGstreamer(); !r) return r;
    for (const char* e : {"rtspsrc", "decodebin", "videoconvert", "appsink"})
      if (!HasElement(e))
        return MakeError(Errc::kNotSupported, std::string("GStreamer has no element '") + e +
                                                  "' (install gstreamer1.0-plugins-base and -good)");
    std::lock_guard lock(mutex_);
    if (running_) return {};
    running_ = true;
    stopping_ = false;
    delivered_ = false;
    failed_ = false;
    outage_.clear();
    supervisor_ = std::thread([this] { Supervise(); });
    return {};
  }

  void Stop() override {
    {
      std::lock_guard lock(mutex_);
      if (!running_) return;
      stopping_ = true;
    }
    cv_.notify_all();
    supervisor_.join();
    std::lock_guard lock(mutex_);
    running_ = false;
    outage_.clear();
  }

  Result<RtspRawFrame> Grab(int64_t after_ns, int timeout_ms) override {
    std::unique_lock lock(mutex_);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(std::max(0, timeout_ms));
    for (;;) {
      if (!running_) return MakeError(Errc::kNotOpen, "the rtsp stream " + shown_url_ + " is not started");
      if (latest_.sequence != 0 && latest_.arrival_ns > after_ns) {
        if (latest_.sequence > handed_sequence_ + 1 && handed_sequence_ != 0)
          stats_.dropped += latest_.sequence - handed_sequence_ - 1;
        handed_sequence_ = latest_.sequence;
        return latest_;
      }
      // A stream that never came up since Start() (a wrong URL, no server) fails at once.
      if (failed_ && !delivered_) return MakeError(Errc::kDeviceGone, outage_);
      if (cv_.wait_until(lock, deadline) == std::cv_status::timeout) break;
    }
    if (!outage_.empty()) return MakeError(Errc::kDeviceGone, outage_);
    return MakeError(Errc::kTimeout, "no frame from " + shown_url_ + " within " + std::to_string(timeout_ms) + " ms");
  }

  std::string Outage() const override {
    std::lock_guard lock(mutex_);
    return outage_;
  }

  RtspStreamStats Stats() const override {
    std::lock_guard lock(mutex_);
    return stats_;
  }

 private:
  // Builds the pipeline, or says why it cannot be built.
  GstElement* Build(std::string* why) {
    const char* format = options_.bgr ? "BGR" : "GRAY8";
    const std::string description =
        std::string("rtspsrc name=src ! decodebin ! videoconvert ! video/x-raw,format=") + format +
        " ! appsink name=sink max-buffers=1 drop=true sync=false enable-last-sample=false";
    GError* err = nullptr;
    GstElement* pipeline = gst_parse_launch(description.c_str(), &err);
    if (err) {
      *why = std::string("cannot build the pipeline: ") + err->message;
      g_error_free(err);
      if (pipeline) gst_object_unref(pipeline);
      return nullptr;
    }
    GstElement* src = gst_bin_get_by_name(GST_BIN(pipeline), "src");
    g_object_set(src, "location", options_.url.c_str(), "latency", static_cast<guint>(options_.latency_ms),
                 "drop-on-latency", options_.tcp ? FALSE : TRUE, "tcp-timeout", static_cast<guint64>(options_.connect_timeout_ms) * 1000,
                 nullptr);
    // Over TCP nothing is lost, only late: a packet the jitter buffer dropped for lateness would
    // leave a hole that an H.264 decoder conceals with grey (seen under load). Over UDP a late
    // packet is as good as lost, and holding the buffer for it would only add latency.
    gst_util_set_object_arg(G_OBJECT(src), "protocols", options_.tcp ? "tcp" : "udp");
    gst_object_unref(src);
    // A client that joins a stream between key frames gets predicted frames with nothing to
    // predict from: the decoder is told to drop them rather than hand out grey half-pictures.
    g_signal_connect(pipeline, "deep-element-added", G_CALLBACK(&GstRtspStream::OnElementAdded), nullptr);
    GstElement* sink = gst_bin_get_by_name(GST_BIN(pipeline), "sink");
    GstAppSinkCallbacks callbacks{};
    callbacks.new_sample = &GstRtspStream::OnSample;
    gst_app_sink_set_callbacks(GST_APP_SINK(sink), &callbacks, this, nullptr);
    gst_object_unref(sink);
    return pipeline;
  }

  static void OnElementAdded(GstBin*, GstBin*, GstElement* element, gpointer) {
    if (g_object_class_find_property(G_OBJECT_GET_CLASS(element), "output-corrupt"))
      g_object_set(element, "output-corrupt", FALSE, nullptr);
  }

  static GstFlowReturn OnSample(GstAppSink* sink, gpointer data) {
    auto* self = static_cast<GstRtspStream*>(data);
    GstSample* sample = gst_app_sink_pull_sample(sink);
    if (!sample) return GST_FLOW_OK;
    const int64_t arrival = NowNs();
    GstVideoInfo info;
    GstVideoFrame vframe;
    GstBuffer* buffer = gst_sample_get_buffer(sample);
    if (buffer && !GST_BUFFER_FLAG_IS_SET(buffer, GST_BUFFER_FLAG_CORRUPTED) &&
        gst_video_info_from_caps(&info, gst_sample_get_caps(sample)) &&
        gst_video_frame_map(&vframe, &info, buffer, GST_MAP_READ)) {
      const int w = GST_VIDEO_FRAME_WIDTH(&vframe), h = GST_VIDEO_FRAME_HEIGHT(&vframe);
      const int channels = self->options_.bgr ? 3 : 1;
      const int stride = GST_VIDEO_FRAME_PLANE_STRIDE(&vframe, 0);
      const auto* src = static_cast<const uint8_t*>(GST_VIDEO_FRAME_PLANE_DATA(&vframe, 0));
      {
        std::lock_guard lock(self->mutex_);
        RtspRawFrame& f = self->latest_;
        f.width = w;
        f.height = h;
        f.channels = channels;
        f.pixels.resize(static_cast<size_t>(w) * h * channels);
        for (int y = 0; y < h; ++y)
          std::memcpy(f.pixels.data() + static_cast<size_t>(y) * w * channels, src + static_cast<size_t>(y) * stride,
                      static_cast<size_t>(w) * channels);
        f.sequence = ++self->sequence_;
        f.arrival_ns = arrival;
        self->last_frame_ns_ = arrival;
        ++self->stats_.frames;
        if (!self->outage_.empty() && self->delivered_) ++self->stats_.recovered;
        self->outage_.clear();
        self->delivered_ = true;
      }
      gst_video_frame_unmap(&vframe);
      self->cv_.notify_all();
    }
    gst_sample_unref(sample);
    return GST_FLOW_OK;
  }

  // The supervisor: one pipeline at a time; when it fails (a bus error, end of stream, no frame
  // for stall_timeout_ms) it is torn down, the outage recorded, and a new one built after a
  // backoff that doubles from backoff_initial_ms to backoff_max_ms and starts over once frames flow.
  void Supervise() {
    int backoff_ms = options_.backoff_initial_ms;
    for (;;) {
      std::string why;
      if (GstElement* pipeline = Build(&why)) {
        RunPipeline(pipeline, &why, &backoff_ms);
        gst_element_set_state(pipeline, GST_STATE_NULL);
        gst_object_unref(pipeline);
      }
      std::unique_lock lock(mutex_);
      if (stopping_) return;
      failed_ = true;
      ++stats_.reconnects;
      outage_ = "rtsp stream " + shown_url_ + ": " + why + "; reconnecting in " + std::to_string(backoff_ms) + " ms";
      cv_.notify_all();
      if (cv_.wait_for(lock, std::chrono::milliseconds(backoff_ms), [this] { return stopping_; })) return;
      backoff_ms = std::min(backoff_ms * 2, options_.backoff_max_ms);
    }
  }

  void RunPipeline(GstElement* pipeline, std::string* why, int* backoff_ms) {
    GstBus* bus = gst_element_get_bus(pipeline);
    const int64_t started_ns = NowNs();
    uint64_t first_sequence;
    {
      std::lock_guard lock(mutex_);
      first_sequence = sequence_;
    }
    gst_element_set_state(pipeline, GST_STATE_PLAYING);
    for (;;) {
      GstMessage* m = gst_bus_timed_pop_filtered(bus, 50 * GST_MSECOND,
                                                 static_cast<GstMessageType>(GST_MESSAGE_ERROR | GST_MESSAGE_EOS));
      if (m) {
        if (GST_MESSAGE_TYPE(m) == GST_MESSAGE_ERROR) {
          GError* err = nullptr;
          gchar* debug = nullptr;
          gst_message_parse_error(m, &err, &debug);
          *why = err ? err->message : "stream error";
          if (debug) {
            // The debug text's last line names the cause (connection refused, 404 Not Found).
            std::string d = debug;
            const size_t nl = d.rfind('\n');
            *why += " (" + (nl == std::string::npos ? d : d.substr(nl + 1)) + ")";
          }
          if (err) g_error_free(err);
          g_free(debug);
        } else {
          *why = "the server ended the stream";
        }
        gst_message_unref(m);
        break;
      }
      std::lock_guard lock(mutex_);
      if (stopping_) break;
      const bool flowing = sequence_ != first_sequence;
      if (flowing) *backoff_ms = options_.backoff_initial_ms;
      const int64_t since_ns = NowNs() - (flowing ? last_frame_ns_ : started_ns);
      const int limit_ms = flowing ? options_.stall_timeout_ms : options_.connect_timeout_ms + options_.stall_timeout_ms;
      if (since_ns > static_cast<int64_t>(limit_ms) * 1'000'000) {
        *why = flowing ? "no frame for " + std::to_string(since_ns / 1'000'000) + " ms"
                       : "no frame within " + std::to_string(limit_ms) + " ms of connecting";
        break;
      }
    }
    gst_object_unref(bus);
  }

  const RtspStreamOptions options_;
  const std::string shown_url_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::thread supervisor_;
  bool running_ = false;
  bool stopping_ = false;
  bool delivered_ = false;  // a frame since Start()
  bool failed_ = false;     // a pipeline failed since Start()
  std::string outage_;
  RtspRawFrame latest_;
  uint64_t sequence_ = 0;
  uint64_t handed_sequence_ = 0;
  int64_t last_frame_ns_ = 0;
  RtspStreamStats stats_;
};

}  // namespace
}  // namespace ptzcal::drivers

extern "C" __attribute__((visibility("default"))) ptzcal::drivers::Result<std::unique_ptr<ptzcal::drivers::RtspStream>>
ptzcal_make_rtsp_stream(const ptzcal::drivers::RtspStreamOptions& options) {
  if (options.url.rfind("rtsp://", 0) != 0 && options.url.rfind("rtsps://", 0) != 0)
    return ptzcal::drivers::MakeError(ptzcal::drivers::Errc::kInvalidArgument,
                                      "'" + options.url + "' is not an rtsp:// URL");
  return std::unique_ptr<ptzcal::drivers::RtspStream>(std::make_unique<ptzcal::drivers::GstRtspStream>(options));
}
