// The rtsp frame source against the simulated IP camera's RTSP server (tools/rtsp_sim), over
// loopback, with real time: frames arrive and show what the simulated head points at; a grab
// returns a frame decoded after it was asked for, so a frame from before the head moved is never
// handed out; the source survives the server restarting mid-stream and reports the outage
// meanwhile; a URL nobody answers is a clear error within the timeout.
#include <gtest/gtest.h>
#include <time.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <thread>

#include <opencv2/core.hpp>

#include "drivers/mock/mock_ptz.h"
#include "drivers/common/image_cv.h"
#include "drivers/mock/synthetic_frame_source.h"
#include "drivers/registry/registry.h"
#include "drivers/rtsp/rtsp_frame_source.h"
#include "tools/rtsp_sim/rtsp_sim_server.h"

namespace ptzcal::drivers {
namespace {

using sim_ip::RtspSimOptions;
using sim_ip::RtspSimServer;

// The wait for a session's first frame (connect, describe, set up, the first render and decode):
// generous, as a loaded machine can take seconds for it; a healthy run takes about one.
constexpr int kFirstFrameMs = 15000;

int64_t NowNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// A head the test teleports: the pose the server renders.
struct Head {
  std::mutex mutex;
  TruePose pose{0.0, 0.0, 0.0};
  TruePoseFn Fn() {
    return [this] {
      std::lock_guard lock(mutex);
      return pose;
    };
  }
  void Set(double pan_deg, double tilt_deg) {
    std::lock_guard lock(mutex);
    pose.pan_deg = pan_deg;
    pose.tilt_deg = tilt_deg;
  }
};

// Not the mock's default camera: another size, focal length and scene.
SyntheticCamera TestCamera() {
  SyntheticCamera c;
  c.image_size = {480, 360};
  c.focal_wide_px = 520.0;
  c.focal_tele_px = 1800.0;
  c.cx = 240.0;
  c.cy = 180.0;
  c.scene_seed = 7;
  c.noise_sigma = 0.0;
  return c;
}

// What the camera sees at a pose, rendered directly (no stream); one scene for the whole binary.
cv::Mat DirectRender(const SyntheticCamera& camera, double pan_deg, double tilt_deg) {
  static std::mutex mutex;
  static MockPose pose;
  static SyntheticFrameSource* source = [&camera] {
    auto* s = new SyntheticFrameSource(camera, [] { return pose; });
    EXPECT_TRUE(s->Open());
    EXPECT_TRUE(s->Start());
    return s;
  }();
  std::lock_guard lock(mutex);
  pose.pan_deg = pan_deg;
  pose.tilt_deg = tilt_deg;
  auto f = source->Grab(1000);
  EXPECT_TRUE(f);
  return f ? AsMat(f->grey).clone() : cv::Mat();
}

// Mean absolute difference below the stamp row.
double Difference(const cv::Mat& a, const cv::Mat& b) {
  const cv::Rect body(0, 16, a.cols, a.rows - 16);
  return cv::norm(a(body), b(body), cv::NORM_L1) / body.area();
}

RtspStreamOptions Fast(const std::string& url) {
  RtspStreamOptions o;
  o.url = url;
  o.latency_ms = 20;
  o.stall_timeout_ms = 1000;
  o.backoff_initial_ms = 100;
  o.backoff_max_ms = 400;
  o.connect_timeout_ms = 5000;
  return o;
}

class RtspSourceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    options_.camera = TestCamera();
    options_.stamp_serial = true;
    options_.fps = 20;
    server_ = std::make_unique<RtspSimServer>(head_.Fn(), options_);
    auto started = server_->Start();
    ASSERT_TRUE(started) << started.error().ToString();
  }
  Head head_;
  RtspSimOptions options_;
  std::unique_ptr<RtspSimServer> server_;
};

TEST_F(RtspSourceTest, FramesShowWhatTheHeadPointsAt) {
  head_.Set(20.0, 5.0);
  RtspFrameSource source(Fast(server_->url()));
  ASSERT_TRUE(source.Open());
  ASSERT_TRUE(source.Start());
  auto f = source.Grab(kFirstFrameMs);
  ASSERT_TRUE(f) << f.error().ToString();
  EXPECT_EQ(AsMat(f->grey).type(), CV_8UC1);
  EXPECT_EQ(AsMat(f->grey).cols, 480);
  EXPECT_EQ(AsMat(f->grey).rows, 360);
  EXPECT_EQ(source.Width(), 480);
  EXPECT_TRUE(RtspSimServer::ReadSerialStamp(AsMat(f->grey)).has_value());
  // Closer to the view at the pose than to one 3 degrees away, and close in absolute terms
  // (what JPEG at quality 90 leaves).
  const cv::Mat here = DirectRender(TestCamera(), 20.0, 5.0);
  const cv::Mat there = DirectRender(TestCamera(), 23.0, 5.0);
  const double d_here = Difference(AsMat(f->grey), here), d_there = Difference(AsMat(f->grey), there);
  EXPECT_LT(d_here, 4.0);
  EXPECT_LT(d_here * 3, d_there);
  EXPECT_TRUE(source.CurrentFault().empty());
}

TEST_F(RtspSourceTest, H264StreamDecodes) {
  RtspSimOptions h264 = options_;
  h264.encoding = sim_ip::RtspSimEncoding::kH264;
  h264.port = 0;
  RtspSimServer server(head_.Fn(), h264);
  auto started = server.Start();
  if (!started && started.error().code == Errc::kNotSupported) GTEST_SKIP() << started.error().ToString();
  ASSERT_TRUE(started);
  RtspFrameSource source(Fast(server.url()));
  ASSERT_TRUE(source.Open());
  ASSERT_TRUE(source.Start());
  auto f = source.Grab(kFirstFrameMs);
  ASSERT_TRUE(f) << f.error().ToString();
  EXPECT_EQ(AsMat(f->grey).cols, 480);
  EXPECT_LT(Difference(AsMat(f->grey), DirectRender(TestCamera(), 0.0, 0.0)), 6.0)
      << "frame " << f->sequence << ": serial stamp "
      << (RtspSimServer::ReadSerialStamp(AsMat(f->grey)) ? "readable" : "unreadable") << ", mean grey "
      << cv::mean(AsMat(f->grey))[0];
}

TEST_F(RtspSourceTest, AGrabReturnsAFrameDecodedAfterItWasAsked) {
  RtspFrameSource source(Fast(server_->url()));
  ASSERT_TRUE(source.Open());
  ASSERT_TRUE(source.Start());
  ASSERT_TRUE(source.Grab(kFirstFrameMs));
  const cv::Mat before = DirectRender(TestCamera(), 0.0, 0.0);
  const cv::Mat after = DirectRender(TestCamera(), 12.0, -4.0);
  std::vector<double> latencies_ms;
  for (int i = 0; i < 5; ++i) {
    // Let frames of the old view pile up: a queue would hand one of them out next.
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    const bool moved = i % 2 == 0;
    head_.Set(moved ? 12.0 : 0.0, moved ? -4.0 : 0.0);
    const int64_t settled_ns = NowNs();
    // Nothing of the pose before is rendered once the head is set; what was in flight must not
    // come back: a grab asked now returns a frame that reached the sink after now, and with a
    // pipeline latency under 200 ms, one rendered after the move.
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    const int64_t asked_ns = NowNs();
    auto f = source.Grab(3000);
    ASSERT_TRUE(f) << f.error().ToString();
    EXPECT_GT(f->timestamp_ns, asked_ns);
    auto serial = RtspSimServer::ReadSerialStamp(AsMat(f->grey));
    ASSERT_TRUE(serial.has_value());
    auto rendered = server_->RenderTimeNs(*serial);
    ASSERT_TRUE(rendered.has_value());
    EXPECT_GT(*rendered, settled_ns);
    latencies_ms.push_back((f->timestamp_ns - *rendered) / 1e6);
    const cv::Mat& want = moved ? after : before;
    const cv::Mat& stale = moved ? before : after;
    EXPECT_LT(Difference(AsMat(f->grey), want) * 3, Difference(AsMat(f->grey), stale));
  }
  std::sort(latencies_ms.begin(), latencies_ms.end());
  EXPECT_LT(latencies_ms.back(), 200.0);
  std::printf("render-to-grab latency: median %.1f ms, max %.1f ms\n", latencies_ms[2], latencies_ms.back());
  // Successive grabs are successive frames, never the same one twice.
  auto a = source.Grab(2000), b = source.Grab(2000);
  ASSERT_TRUE(a && b);
  EXPECT_GT(b->sequence, a->sequence);
  EXPECT_GT(*RtspSimServer::ReadSerialStamp(AsMat(b->grey)), *RtspSimServer::ReadSerialStamp(AsMat(a->grey)));
}

TEST_F(RtspSourceTest, AFrameFromBeforeTheGrabIsNeverHandedOut) {
  RtspStreamOptions o = Fast(server_->url());
  o.stall_timeout_ms = 3000;
  RtspFrameSource source(o);
  ASSERT_TRUE(source.Open());
  ASSERT_TRUE(source.Start());
  auto first = source.Grab(kFirstFrameMs);
  ASSERT_TRUE(first) << first.error().ToString();
  // The stream holds: the newest decoded frame is now from before any grab that follows.
  server_->SetPaused(true);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const uint64_t last_sent = server_->frames_rendered();
  auto stale = source.Grab(500);
  ASSERT_FALSE(stale) << "handed out frame " << stale->sequence << ", decoded before the grab";
  EXPECT_EQ(stale.error().code, Errc::kTimeout) << stale.error().ToString();
  server_->SetPaused(false);
  auto fresh = source.Grab(3000);
  ASSERT_TRUE(fresh) << fresh.error().ToString();
  EXPECT_GT(*RtspSimServer::ReadSerialStamp(AsMat(fresh->grey)), last_sent);
}

TEST_F(RtspSourceTest, RecoversAfterTheServerRestartsAndReportsTheOutage) {
  RtspFrameSource source(Fast(server_->url()));
  ASSERT_TRUE(source.Open());
  ASSERT_TRUE(source.Start());
  ASSERT_TRUE(source.Grab(kFirstFrameMs));
  const uint16_t port = server_->port();
  server_->Stop();
  const int64_t stopped_ns = NowNs();
  // The outage shows, with why, while the server is away.
  std::string fault;
  for (int i = 0; i < 50 && fault.empty(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    fault = source.CurrentFault();
  }
  ASSERT_FALSE(fault.empty()) << "no outage reported within 5 s of the server going away";
  EXPECT_NE(fault.find("reconnecting"), std::string::npos) << fault;
  EXPECT_NE(fault.find(std::to_string(port)), std::string::npos) << fault;
  const double detect_ms = (NowNs() - stopped_ns) / 1e6;
  auto during = source.Grab(300);
  ASSERT_FALSE(during);
  EXPECT_EQ(during.error().code, Errc::kDeviceGone) << during.error().ToString();
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));

  RtspSimOptions same = options_;
  same.port = port;
  server_ = std::make_unique<RtspSimServer>(head_.Fn(), same);
  ASSERT_TRUE(server_->Start());
  const int64_t restarted_ns = NowNs();
  auto back = source.Grab(kFirstFrameMs);
  ASSERT_TRUE(back) << back.error().ToString();
  const double recover_ms = (NowNs() - restarted_ns) / 1e6;
  EXPECT_TRUE(RtspSimServer::ReadSerialStamp(AsMat(back->grey)).has_value());
  EXPECT_TRUE(source.CurrentFault().empty()) << source.CurrentFault();
  EXPECT_GE(source.Stats().reopened, 1u);
  std::printf("outage reported %.0f ms after the server stopped; frames again %.0f ms after it restarted\n",
              detect_ms, recover_ms);
}

TEST(RtspSource, AUrlNobodyAnswersIsAClearErrorWithinTheTimeout) {
  // A port nothing listens on: take one from the kernel and close it again.
  RtspSimServer probe([] { return TruePose{}; });
  ASSERT_TRUE(probe.Start());
  const std::string url = probe.url();
  probe.Stop();
  RtspFrameSource source(Fast(url));
  ASSERT_TRUE(source.Open());
  ASSERT_TRUE(source.Start());
  const auto t0 = std::chrono::steady_clock::now();
  auto f = source.Grab(4000);
  const double took_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_FALSE(f);
  EXPECT_EQ(f.error().code, Errc::kDeviceGone);
  EXPECT_NE(f.error().message.find(RtspUrlShown(url)), std::string::npos) << f.error().message;
  EXPECT_LT(took_ms, 4500.0);
  std::printf("unreachable server: '%s' after %.0f ms\n", f.error().message.c_str(), took_ms);
}

TEST(RtspSource, AWrongPathIsAClearError) {
  RtspSimServer server([] { return TruePose{}; });
  ASSERT_TRUE(server.Start());
  RtspFrameSource source(Fast("rtsp://127.0.0.1:" + std::to_string(server.port()) + "/nothing-here"));
  ASSERT_TRUE(source.Open());
  ASSERT_TRUE(source.Start());
  auto f = source.Grab(4000);
  ASSERT_FALSE(f);
  EXPECT_EQ(f.error().code, Errc::kDeviceGone);
  EXPECT_NE(f.error().message.find("/nothing-here"), std::string::npos) << f.error().message;
}

TEST(RtspSource, PasswordsNeverShowInNamesOrMessages) {
  RtspFrameSource source(Fast("rtsp://admin:hunter2@127.0.0.1:1/live"));
  EXPECT_EQ(source.Name(), "rtsp[127.0.0.1:1/live]");
  ASSERT_TRUE(source.Open());
  ASSERT_TRUE(source.Start());
  auto f = source.Grab(3000);
  ASSERT_FALSE(f);
  EXPECT_EQ(f.error().message.find("hunter2"), std::string::npos) << f.error().message;
}

TEST(RtspSpec, TheTableValidatesTheKeys) {
  const FrameSourceSpec* spec = FindFrameSource("rtsp");
  ASSERT_NE(spec, nullptr);
  auto ok = ValidateFrameOptions(*spec, {{"url", {OptionValue(std::string("rtsp://cam.local/stream1"))}}});
  ASSERT_TRUE(std::holds_alternative<OptionValues>(ok));
  EXPECT_EQ(std::get<OptionValues>(ok).String("transport"), "tcp");
  auto bad_url = ValidateFrameOptions(*spec, {{"url", {OptionValue(std::string("http://cam.local/"))}}});
  ASSERT_TRUE(std::holds_alternative<OptionIssues>(bad_url));
  EXPECT_EQ(std::get<OptionIssues>(bad_url).front().key, "url");
  auto bad_transport = ValidateFrameOptions(*spec, {{"url", {OptionValue(std::string("rtsp://cam/s"))}},
                                                    {"transport", {OptionValue(std::string("sctp"))}}});
  ASSERT_TRUE(std::holds_alternative<OptionIssues>(bad_transport));
  EXPECT_EQ(std::get<OptionIssues>(bad_transport).front().key, "transport");
}

TEST(RtspSource, UdpTransportDeliversFrames) {
  Head head;
  RtspSimOptions o;
  o.camera = TestCamera();
  RtspSimServer server(head.Fn(), o);
  ASSERT_TRUE(server.Start());
  RtspStreamOptions udp = Fast(server.url());
  udp.tcp = false;
  RtspFrameSource source(udp);
  ASSERT_TRUE(source.Open());
  ASSERT_TRUE(source.Start());
  auto f = source.Grab(kFirstFrameMs);
  ASSERT_TRUE(f) << f.error().ToString();
  EXPECT_EQ(AsMat(f->grey).rows, 360);
}

}  // namespace
}  // namespace ptzcal::drivers
