#include "tools/rtsp_sim/rtsp_sim_server.h"
#include "drivers/common/image_cv.h"

#include <gst/app/gstappsrc.h>
#include <gst/gst.h>
#include <gst/rtsp-server/rtsp-server.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <set>

#include "drivers/common/clock.h"

namespace ptzcal::sim_ip {
namespace {

int64_t NowNs() { return drivers::MonotonicClock().NowNs(); }

constexpr int kStampBits = 32;
constexpr int kStampBlock = 8;  // JPEG's block size: a block of one grey survives the encoding

void StampSerial(cv::Mat& grey, uint64_t serial) {
  for (int b = 0; b < kStampBits && (b + 2) * kStampBlock <= grey.cols; ++b) {
    const uint8_t v = ((serial >> b) & 1) ? 255 : 0;
    grey(cv::Rect((b + 1) * kStampBlock, 0, kStampBlock, kStampBlock)).setTo(v);
  }
  grey(cv::Rect(0, 0, kStampBlock, kStampBlock)).setTo(255);  // a marker: the stamp is there
}

std::string Launch(const RtspSimOptions& o) {
  std::string encode;
  if (o.encoding == RtspSimEncoding::kH264)
    encode = "x264enc tune=zerolatency speed-preset=ultrafast bframes=0 key-int-max=" + std::to_string(o.fps) +
             " ! rtph264pay name=pay0 pt=96 config-interval=-1";
  else
    encode = "jpegenc quality=" + std::to_string(o.jpeg_quality) + " ! rtpjpegpay name=pay0 pt=26";
  return "( appsrc name=src is-live=true do-timestamp=true format=time ! videoconvert ! video/x-raw,format=I420 ! " +
         encode + " )";
}

}  // namespace

struct RtspSimServer::Impl {
  RtspSimServer* owner = nullptr;
  GMainContext* context = nullptr;
  GMainLoop* loop = nullptr;
  GstRTSPServer* server = nullptr;
  GSource* source = nullptr;
  std::thread loop_thread;
  std::thread feeder;
  std::mutex mutex;
  std::condition_variable cv;
  bool stopping = false;
  std::map<GstRTSPMedia*, GstElement*> sinks;  // each configured media's appsrc (a reference held)

  static void OnMediaConfigure(GstRTSPMediaFactory*, GstRTSPMedia* media, gpointer data) {
    auto* self = static_cast<Impl*>(data);
    GstElement* element = gst_rtsp_media_get_element(media);
    GstElement* appsrc = gst_bin_get_by_name_recurse_up(GST_BIN(element), "src");
    gst_object_unref(element);
    if (!appsrc) return;
    const auto& cam = self->owner->options_.camera;
    GstCaps* caps = gst_caps_new_simple("video/x-raw", "format", G_TYPE_STRING, "GRAY8", "width", G_TYPE_INT,
                                        cam.image_size.width, "height", G_TYPE_INT, cam.image_size.height,
                                        "framerate", GST_TYPE_FRACTION, self->owner->options_.fps, 1, nullptr);
    g_object_set(appsrc, "caps", caps, "max-bytes", static_cast<guint64>(4) * cam.image_size.width *
                                                         cam.image_size.height, nullptr);
    gst_caps_unref(caps);
    g_signal_connect(media, "unprepared", G_CALLBACK(&Impl::OnUnprepared), self);
    ++self->owner->media_built_;
    {
      std::lock_guard lock(self->mutex);
      self->sinks[media] = appsrc;
    }
    self->cv.notify_all();
  }

  static void OnUnprepared(GstRTSPMedia* media, gpointer data) {
    auto* self = static_cast<Impl*>(data);
    GstElement* appsrc = nullptr;
    {
      std::lock_guard lock(self->mutex);
      auto it = self->sinks.find(media);
      if (it == self->sinks.end()) return;
      appsrc = it->second;
      self->sinks.erase(it);
    }
    gst_object_unref(appsrc);
  }

  static GstRTSPFilterResult DropClient(GstRTSPServer*, GstRTSPClient*, gpointer) { return GST_RTSP_FILTER_REMOVE; }
};

RtspSimServer::RtspSimServer(drivers::TruePoseFn pose, RtspSimOptions options)
    : pose_(std::move(pose)), options_(std::move(options)), port_(options_.port) {}

RtspSimServer::~RtspSimServer() { Stop(); }

std::string RtspSimServer::url() const {
  return "rtsp://" + options_.bind_address + ":" + std::to_string(port_) + options_.path;
}

drivers::Result<void> RtspSimServer::Start() {
  using drivers::Errc;
  using drivers::MakeError;
  if (impl_) return {};
  GError* err = nullptr;
  if (!gst_init_check(nullptr, nullptr, &err)) {
    std::string why = err ? err->message : "unknown error";
    if (err) g_error_free(err);
    return MakeError(Errc::kNotSupported, "cannot initialise GStreamer: " + why);
  }
  const char* encoder = options_.encoding == RtspSimEncoding::kH264 ? "x264enc" : "jpegenc";
  if (GstElementFactory* f = gst_element_factory_find(encoder)) gst_object_unref(f);
  else return MakeError(Errc::kNotSupported, std::string("GStreamer has no ") + encoder +
                                                 (options_.encoding == RtspSimEncoding::kH264
                                                      ? " (install gstreamer1.0-plugins-ugly)"
                                                      : " (install gstreamer1.0-plugins-good)"));
  if (!renderer_) {
    // The scene is built once and kept across restarts (building it is the slow part).
    drivers::SyntheticCamera camera = options_.camera;
    camera.frame_interval_ms = std::max(1, 1000 / std::max(1, options_.fps));
    auto pose = [this] {
      const drivers::TruePose p = pose_();
      drivers::MockPose m;
      m.pan_deg = p.pan_deg;
      m.tilt_deg = p.tilt_deg;
      m.zoom = p.zoom;
      return m;
    };
    auto renderer = std::make_unique<drivers::SyntheticFrameSource>(camera, pose, &drivers::MonotonicClock());
    if (auto r = renderer->Open(); !r) return std::unexpected(r.error());
    if (auto r = renderer->Start(); !r) return std::unexpected(r.error());
    renderer_ = std::move(renderer);
  }
  // A client's DESCRIBE is answered once the first buffer has gone through the encoder. A render
  // now leaves the renderer holding the view of the present pose, so that first frame of a
  // session costs only its noise when the head has not moved since (never a stale view sent).
  (void)renderer_->Grab(10000);

  auto impl = std::make_unique<Impl>();
  impl->owner = this;
  impl->context = g_main_context_new();
  impl->loop = g_main_loop_new(impl->context, FALSE);
  impl->server = gst_rtsp_server_new();
  gst_rtsp_server_set_address(impl->server, options_.bind_address.c_str());
  gst_rtsp_server_set_service(impl->server, std::to_string(port_).c_str());
  GstRTSPMountPoints* mounts = gst_rtsp_server_get_mount_points(impl->server);
  GstRTSPMediaFactory* factory = gst_rtsp_media_factory_new();
  gst_rtsp_media_factory_set_launch(factory, Launch(options_).c_str());
  gst_rtsp_media_factory_set_shared(factory, TRUE);
  g_signal_connect(factory, "media-configure", G_CALLBACK(&Impl::OnMediaConfigure), impl.get());
  gst_rtsp_mount_points_add_factory(mounts, options_.path.c_str(), factory);  // takes the factory
  g_object_unref(mounts);
  impl->source = gst_rtsp_server_create_source(impl->server, nullptr, &err);
  if (!impl->source) {
    std::string why = err ? err->message : "unknown error";
    if (err) g_error_free(err);
    g_object_unref(impl->server);
    g_main_loop_unref(impl->loop);
    g_main_context_unref(impl->context);
    return MakeError(Errc::kIo, "the RTSP server cannot listen on " + options_.bind_address + ":" +
                                    std::to_string(port_) + ": " + why);
  }
  g_source_attach(impl->source, impl->context);
  port_ = static_cast<uint16_t>(gst_rtsp_server_get_bound_port(impl->server));
  Impl* raw = impl.get();
  impl->loop_thread = std::thread([raw] {
    g_main_context_push_thread_default(raw->context);
    g_main_loop_run(raw->loop);
    g_main_context_pop_thread_default(raw->context);
  });
  impl_ = std::move(impl);
  impl_->feeder = std::thread([this] { Feed(); });
  return {};
}

void RtspSimServer::Stop() {
  if (!impl_) return;
  {
    std::lock_guard lock(impl_->mutex);
    impl_->stopping = true;
  }
  impl_->cv.notify_all();
  impl_->feeder.join();
  // Clients are dropped and the listening socket closed on the loop's own thread.
  struct Ctx {
    Impl* impl;
  } ctx{impl_.get()};
  g_main_context_invoke(
      impl_->context,
      [](gpointer data) -> gboolean {
        Impl* impl = static_cast<Ctx*>(data)->impl;
        gst_rtsp_server_client_filter(impl->server, &Impl::DropClient, nullptr);
        g_source_destroy(impl->source);
        g_main_loop_quit(impl->loop);
        return G_SOURCE_REMOVE;
      },
      &ctx);
  impl_->loop_thread.join();
  g_source_unref(impl_->source);
  // Whatever the loop did not get to (a session torn down but not yet unprepared).
  for (auto& [media, appsrc] : impl_->sinks) gst_object_unref(appsrc);
  impl_->sinks.clear();
  g_object_unref(impl_->server);
  // Pending sources of the context (session timeouts) go with it.
  while (g_main_context_iteration(impl_->context, FALSE)) {
  }
  g_main_loop_unref(impl_->loop);
  g_main_context_unref(impl_->context);
  impl_.reset();
}

std::optional<int64_t> RtspSimServer::RenderTimeNs(uint64_t serial) const {
  std::lock_guard lock(times_mutex_);
  auto it = render_times_.find(serial);
  if (it == render_times_.end()) return std::nullopt;
  return it->second;
}

std::optional<uint64_t> RtspSimServer::ReadSerialStamp(const cv::Mat& grey) {
  if (grey.type() != CV_8UC1 || grey.cols < (kStampBits + 1) * kStampBlock || grey.rows < kStampBlock)
    return std::nullopt;
  auto level = [&](int block) {
    // The centre of the block: the edges ring after compression.
    const int x = block * kStampBlock + kStampBlock / 2, y = kStampBlock / 2;
    return static_cast<int>(grey.at<uint8_t>(y, x));
  };
  if (level(0) < 200) return std::nullopt;
  uint64_t serial = 0;
  for (int b = 0; b < kStampBits; ++b) {
    const int v = level(b + 1);
    if (v > 55 && v < 200) return std::nullopt;  // neither black nor white: not a clean read
    if (v >= 200) serial |= uint64_t{1} << b;
  }
  return serial;
}

void RtspSimServer::Feed() {
  for (;;) {
    {
      std::unique_lock lock(impl_->mutex);
      impl_->cv.wait(lock, [this] { return impl_->stopping || !impl_->sinks.empty(); });
      if (impl_->stopping) return;
    }
    if (paused_) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
      continue;
    }
    auto frame = renderer_->Grab(1000);
    if (!frame) continue;
    const uint64_t serial = ++serial_;
    cv::Mat grey = drivers::AsMat(frame->grey);
    if (options_.stamp_serial) StampSerial(grey, serial);
    {
      std::lock_guard lock(times_mutex_);
      render_times_[serial] = NowNs();
      while (render_times_.size() > 1000) render_times_.erase(render_times_.begin());
    }
    const size_t bytes = grey.total();
    std::lock_guard lock(impl_->mutex);
    for (auto& [media, appsrc] : impl_->sinks) {
      GstBuffer* buffer = gst_buffer_new_allocate(nullptr, bytes, nullptr);
      if (grey.isContinuous()) gst_buffer_fill(buffer, 0, grey.data, bytes);
      else gst_buffer_fill(buffer, 0, grey.clone().data, bytes);
      gst_app_src_push_buffer(GST_APP_SRC(appsrc), buffer);  // takes the buffer
    }
  }
}

}  // namespace ptzcal::sim_ip
