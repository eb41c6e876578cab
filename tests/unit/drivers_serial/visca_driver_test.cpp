// ViscaDriver on a real pty against the simulated camera (and over loopback UDP): initialisation,
// absolute moves that land exactly on the published counts, per-model units (EVI-D70, BRC-H700
// with its 5-nibble pan and reversed sign, PTZOptics), at most two commands in flight with
// completions out of order, no zero speed ever sent, every injected fault ending in a retry or a
// clear error within its timeout, re-initialisation after a network change, reconnection after
// a hang-up, and VISCA over IP with retransmission under the same sequence number.
#include <gtest/gtest.h>

#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>

#include "drivers/sim/sim_visca.h"
#include "drivers/visca/visca_driver.h"
#include "tests/unit/drivers_serial/test_util.h"

namespace ptzcal::drivers {
namespace {

using sim::LinkFaults;
using sim::SimViscaCamera;
using sim::SimViscaOptions;
using sim::ViscaFaults;
using testing::Abs;
using testing::Cont;
using testing::Rel;
using testing::TempDir;
using testing::WaitFor;

ViscaOptions DriverOptions(const std::string& model) {
  ViscaOptions o;
  o.model = *visca::FindViscaModel(model);
  o.ack_timeout_ms = 80;
  o.inquiry_timeout_ms = 80;
  o.completion_timeout_ms = 3000;
  o.reconnect_wait_ms = 300;
  o.idle_poll_ms = 20;
  return o;
}

class ViscaDriverTest : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override { Start(GetParam().empty() ? "evi-d70" : GetParam()); }
  void Start(const std::string& model, Rs485Mode rs485 = Rs485Mode::kOff) {
    SimViscaOptions so;
    so.model = *visca::FindViscaModel(model);
    so.model.max_pan_dps = 1000;  // a fast head keeps the suite quick
    so.model.max_tilt_dps = 1000;
    so.link_path = dir_.path("ttyVisca");
    sim_ = std::make_unique<SimViscaCamera>(so);
    ASSERT_TRUE(sim_->Start());
    sim_->SetRecording(true);
    SerialConfig sc;
    sc.path = so.link_path;
    sc.baud = 9600;
    sc.reconnect_min_ms = 5;
    sc.reconnect_max_ms = 50;
    sc.rs485 = rs485;
    driver_ = MakeSerialViscaDriver(sc, DriverOptions(model));
    auto r = driver_->Open();
    ASSERT_TRUE(r) << r.error().ToString();
  }
  void TearDown() override {
    driver_.reset();
    sim_.reset();
  }
  // Every pan-tilt packet the camera received carried non-zero speeds.
  void ExpectNoZeroSpeed() {
    for (const auto& p : sim_->commands())
      if (p.size() >= 6 && p[2] == 0x06 && (p[3] == 0x01 || p[3] == 0x02 || p[3] == 0x03)) {
        EXPECT_NE(p[4], 0) << "zero pan speed sent";
        if (p[3] == 0x01) {
          EXPECT_NE(p[5], 0) << "zero tilt speed sent";
        }
      }
  }

  TempDir dir_;
  std::unique_ptr<SimViscaCamera> sim_;
  std::unique_ptr<ViscaDriver> driver_;
};

class ViscaD70Test : public ViscaDriverTest {};

TEST_P(ViscaD70Test, OpenSendsAddressSetAndIfClearBroadcastFirst) {
  auto t = sim_->TakeTranscript();
  std::vector<std::vector<uint8_t>> sent;
  for (const auto& l : t.lines)
    if (l.kind == sim::TranscriptLine::Kind::kSend) sent.push_back(l.bytes);
  ASSERT_GE(sent.size(), 2u);
  EXPECT_EQ(sent[0], visca::AddressSet());
  EXPECT_EQ(sent[1], visca::IfClearBroadcast());
}

TEST_P(ViscaD70Test, AbsoluteMoveLandsOnThePublishedCounts) {
  // EVI-D70 table: +90 deg = 04B0, and -10 deg is FF7B (the protocols doc's vector).
  ASSERT_TRUE(driver_->MoveAbsolute(Abs(90.0, -10.0)));
  auto idle = driver_->WaitIdle(3000);
  ASSERT_TRUE(idle) << idle.error().ToString();
  EXPECT_EQ(sim_->pan_counts(), 0x04B0);
  EXPECT_EQ(sim_->tilt_counts(), -133);
  auto p = driver_->Position();
  ASSERT_TRUE(p) << p.error().ToString();
  double step = driver_->Capabilities().pan_step_deg;
  EXPECT_NEAR(p->pan_deg, 90.0, step);
  EXPECT_NEAR(p->tilt_deg, -10.0, step);
  ExpectNoZeroSpeed();
}

TEST_P(ViscaD70Test, PositionMatchesTheSimulator) {
  sim_->SetPose(-2267, 1200, 0x7AC0);  // -170 deg, +90 deg, digital tele
  auto p = driver_->Position();
  ASSERT_TRUE(p) << p.error().ToString();
  EXPECT_NEAR(p->pan_deg, -170.0, 0.075);
  EXPECT_NEAR(p->tilt_deg, 90.0, 1e-9);
  EXPECT_EQ(p->zoom_raw, 0x7AC0);
  EXPECT_EQ(p->zoom, 1.0);  // normalised to optical tele, clamped
}

TEST_P(ViscaD70Test, TwoCommandsInFlightCompleteOutOfOrder) {
  // A long pan and a short zoom: the zoom (socket 2) completes before the pan (socket 1).
  ASSERT_TRUE(driver_->MoveAbsolute(Abs(-120.0, 0.0, std::nullopt, 0x1000, 0.1)));
  EXPECT_EQ(driver_->in_flight(), 2);
  // A third command must wait for a socket instead of provoking "buffer full".
  ASSERT_TRUE(driver_->MoveAbsolute(Abs(std::nullopt, std::nullopt, std::nullopt, 0x0800)));
  EXPECT_LE(driver_->in_flight(), 2);
  auto idle = driver_->WaitIdle(5000);
  ASSERT_TRUE(idle) << idle.error().ToString();
  EXPECT_EQ(sim_->max_busy_sockets(), 2);
  EXPECT_EQ(sim_->zoom_raw(), 0x0800);
  EXPECT_EQ(sim_->pan_counts(), -1600);
  EXPECT_EQ(sim_->tilt_counts(), 0);
  auto t = sim_->TakeTranscript();
  std::vector<std::vector<uint8_t>> replies;
  for (const auto& l : t.lines)
    if (l.kind == sim::TranscriptLine::Kind::kReceive) replies.push_back(l.bytes);
  auto first_completion = std::find_if(replies.begin(), replies.end(), [](const auto& r) {
    return r.size() == 3 && (r[1] & 0xF0) == 0x50 && (r[1] & 0x0F) != 0;
  });
  ASSERT_NE(first_completion, replies.end());
  EXPECT_EQ((*first_completion)[1], 0x52) << "the zoom in socket 2 completed first";
  EXPECT_EQ(driver_->unmatched_completions(), 0);
}

TEST_P(ViscaD70Test, StopAndDrivesNeverCarryAZeroSpeed) {
  ASSERT_TRUE(driver_->MoveContinuous(Cont(0.5, 0.0)));
  ASSERT_TRUE(WaitFor([&] { return sim_->pan_counts() > 50; }, 2000));
  ASSERT_TRUE(driver_->MoveContinuous(Cont(0.0, -0.01)));
  ASSERT_TRUE(driver_->Stop());
  auto idle = driver_->WaitIdle(3000);
  ASSERT_TRUE(idle) << idle.error().ToString();
  ExpectNoZeroSpeed();
  auto cmds = sim_->commands();
  bool saw_stop = std::any_of(cmds.begin(), cmds.end(), [](const auto& p) {
    return p.size() == 9 && p[3] == 0x01 && p[6] == 0x03 && p[7] == 0x03;
  });
  EXPECT_TRUE(saw_stop);
}

TEST_P(ViscaD70Test, StopCancelsTheOlderCommandWhenBothSocketsAreBusy) {
  ASSERT_TRUE(driver_->MoveAbsolute(Abs(150.0, 80.0, std::nullopt, 0x7A00, 0.05)));
  ASSERT_EQ(driver_->in_flight(), 2);
  auto t0 = std::chrono::steady_clock::now();
  auto r = driver_->Stop();
  ASSERT_TRUE(r) << r.error().ToString();
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::milliseconds(1000)) << "stop waited behind the move";
  auto idle = driver_->WaitIdle(3000);
  (void)idle;  // the cancelled move reports "command cancelled"
  EXPECT_LT(sim_->pan_counts(), 150 * 1200 / 90);
}

TEST_P(ViscaD70Test, BufferFullIsRetriedOnce) {
  ViscaFaults f;
  f.buffer_full_next = 1;
  sim_->SetFaults(f);
  ASSERT_TRUE(driver_->MoveAbsolute(Abs(10.0, 10.0)));
  ASSERT_TRUE(driver_->WaitIdle(3000));
  EXPECT_EQ(sim_->pan_counts(), 133);
  f.buffer_full_next = 5;  // persistent: a clear error
  sim_->SetFaults(f);
  auto r = driver_->MoveAbsolute(Abs(20.0, 10.0));
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kBusy);
}

TEST_P(ViscaD70Test, NotExecutableIsReportedByWaitIdle) {
  ViscaFaults f;
  f.not_executable_next = 1;
  sim_->SetFaults(f);
  ASSERT_TRUE(driver_->MoveAbsolute(Abs(30.0, 0.0)));  // ACKed, then refused
  auto r = driver_->WaitIdle(1000);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kDeviceError);
  EXPECT_NE(r.error().message.find("not executable"), std::string::npos);
  ASSERT_TRUE(driver_->MoveAbsolute(Abs(30.0, 0.0)));  // the next one works
  ASSERT_TRUE(driver_->WaitIdle(3000));
  EXPECT_EQ(sim_->pan_counts(), 400);
}

TEST_P(ViscaD70Test, MissingCompletionTimesOutLateCompletionSucceeds) {
  ViscaFaults f;
  f.missing_completions = 1;
  sim_->SetFaults(f);
  ASSERT_TRUE(driver_->MoveAbsolute(Abs(5.0, 0.0)));
  auto t0 = std::chrono::steady_clock::now();
  // A short wait (a caller polling in slices) times out without forgetting the command.
  auto r = driver_->WaitIdle(300);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kTimeout);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::milliseconds(1000));
  // Past completion_timeout_ms (3 s in this fixture) from sending, the completion counts as lost:
  // the wait ends there, not at the caller's longer deadline.
  r = driver_->WaitIdle(10000);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kTimeout);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::milliseconds(4500));
  // The driver forgets the lost command and resynchronises (address set + IF_Clear) before the
  // next one, which then completes even when its completion comes late.
  f = {};
  f.late_completion_ms = 150;
  sim_->SetFaults(f);
  ASSERT_TRUE(driver_->MoveAbsolute(Abs(-5.0, 0.0)));
  EXPECT_EQ(driver_->reinitialisations(), 2);
  auto ok = driver_->WaitIdle(2000);
  ASSERT_TRUE(ok) << ok.error().ToString();
  EXPECT_EQ(sim_->pan_counts(), -67);
}

TEST_P(ViscaD70Test, NetworkChangeTriggersReinitialisation) {
  EXPECT_EQ(driver_->reinitialisations(), 1);
  ViscaFaults f;
  f.network_change_next = 1;
  sim_->SetFaults(f);
  ASSERT_TRUE(driver_->Position());  // sees 90 38 FF among the replies
  ASSERT_TRUE(driver_->MoveAbsolute(Abs(1.0, 1.0)));
  EXPECT_EQ(driver_->reinitialisations(), 2);
  ASSERT_TRUE(driver_->WaitIdle(2000));
}

TEST_P(ViscaD70Test, RepliesFromTheWrongAddressAreAccepted) {
  ViscaFaults f;
  f.reply_sender = 2;  // PTZOptics firmware answering A0 41 FF
  sim_->SetFaults(f);
  ASSERT_TRUE(driver_->MoveAbsolute(Abs(2.0, 2.0)));
  ASSERT_TRUE(driver_->WaitIdle(2000));
  EXPECT_EQ(sim_->pan_counts(), 27);
}

TEST_P(ViscaD70Test, LinkFaultsEndInRetryOrClearError) {
  sim_->SetPose(100, 200, 300);
  LinkFaults lf;
  lf.garbage_replies = 4;
  lf.garbage = {0x13, 0x90, 0x00, 0xFF, 0x88, 0x07};
  sim_->SetLinkFaults(lf);
  auto p = driver_->Position();
  ASSERT_TRUE(p) << p.error().ToString();
  EXPECT_EQ(p->zoom_raw, 300);
  lf = {};
  lf.drop_sent_bytes = 2;  // the first reply loses its header: the inquiry is resent
  sim_->SetLinkFaults(lf);
  p = driver_->Position();
  ASSERT_TRUE(p) << p.error().ToString();
  lf = {};
  lf.mute_replies = 1000;
  sim_->SetLinkFaults(lf);
  auto t0 = std::chrono::steady_clock::now();
  auto q = driver_->Position();
  ASSERT_FALSE(q);
  EXPECT_EQ(q.error().code, Errc::kTimeout);
  auto m = driver_->MoveAbsolute(Abs(3.0, 3.0));
  ASSERT_FALSE(m);
  EXPECT_EQ(m.error().code, Errc::kTimeout);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::milliseconds(1500));
}

TEST_P(ViscaD70Test, Rs485EchoedCommandsAreNotReplies) {
  LinkFaults lf;
  lf.rs485_echo = true;
  sim_->SetLinkFaults(lf);
  ASSERT_TRUE(driver_->MoveAbsolute(Abs(4.0, 4.0)));
  ASSERT_TRUE(driver_->WaitIdle(2000));
  EXPECT_EQ(sim_->pan_counts(), 53);
}

TEST_P(ViscaD70Test, ReconnectsAfterHangUpWhenThePtyReappears) {
  ASSERT_TRUE(driver_->Position());
  sim_->HangUp();
  auto gone = driver_->Position();
  ASSERT_FALSE(gone);
  EXPECT_EQ(gone.error().code, Errc::kDeviceGone);
  ASSERT_TRUE(sim_->Reappear());
  sim_->SetPose(-300, 100, 0);
  auto p = driver_->Position();
  ASSERT_TRUE(p) << p.error().ToString();
  EXPECT_NEAR(p->pan_deg, -300 * 0.075, 1e-9);
  EXPECT_EQ(driver_->reinitialisations(), 2);  // address set + IF_Clear again
  ASSERT_TRUE(driver_->MoveAbsolute(Abs(0.0, 0.0)));
  ASSERT_TRUE(driver_->WaitIdle(2000));
  EXPECT_EQ(sim_->pan_counts(), 0);
}

TEST_P(ViscaD70Test, RelativeMoveIsSentAsCounts) {
  ASSERT_TRUE(driver_->MoveRelative(Rel(-7.5, 3.0)));
  ASSERT_TRUE(driver_->WaitIdle(2000));
  EXPECT_EQ(sim_->pan_counts(), -100);
  EXPECT_EQ(sim_->tilt_counts(), 40);
}

TEST_P(ViscaD70Test, InvalidRequestsSendNothing) {
  auto before = sim_->commands().size();
  EXPECT_EQ(driver_->MoveAbsolute(Abs(171.0, 0.0)).error().code, Errc::kInvalidArgument);
  EXPECT_EQ(driver_->MoveAbsolute(Abs(std::nan(""), 0.0)).error().code, Errc::kInvalidArgument);
  EXPECT_EQ(driver_->MoveAbsolute(Abs(0.0, 0.0, std::nullopt, std::nullopt, 0.0)).error().code, Errc::kInvalidArgument);
  EXPECT_EQ(driver_->MoveContinuous(Cont(2.0)).error().code, Errc::kInvalidArgument);
  EXPECT_EQ(sim_->commands().size(), before);
}

INSTANTIATE_TEST_SUITE_P(EviD70, ViscaD70Test, ::testing::Values("evi-d70"));

class ViscaModelsTest : public ViscaDriverTest {};

TEST_P(ViscaModelsTest, EndStopsLandOnThePublishedCounts) {
  const std::string model = GetParam();
  auto m = *visca::FindViscaModel(model);
  // The right end (+pan) and the up end (+tilt) of each model's published table.
  ASSERT_TRUE(driver_->MoveAbsolute(Abs(m.PanMaxDeg(), m.TiltMaxDeg(), 0.5)));
  auto idle = driver_->WaitIdle(5000);
  ASSERT_TRUE(idle) << idle.error().ToString();
  int32_t right_end = model == "brc-h700" ? -35416 /* 0xF75A8 */ : (model == "ptzoptics" ? 0x2200 : 0x08DB);
  int32_t up_end = model == "brc-h700" ? 0x493D : (model == "ptzoptics" ? 0x1200 : 0x04B0);
  EXPECT_EQ(sim_->pan_counts(), right_end);
  EXPECT_EQ(sim_->tilt_counts(), up_end);
  EXPECT_EQ(sim_->zoom_raw(), m.zoom_tele / 2);
  auto p = driver_->Position();
  ASSERT_TRUE(p) << p.error().ToString();
  EXPECT_NEAR(p->pan_deg, m.PanMaxDeg(), driver_->Capabilities().pan_step_deg);
  EXPECT_NEAR(p->tilt_deg, m.TiltMaxDeg(), driver_->Capabilities().tilt_step_deg);
  ExpectNoZeroSpeed();
}

INSTANTIATE_TEST_SUITE_P(Models, ViscaModelsTest, ::testing::Values("evi-d70", "brc-h700", "ptzoptics"));

TEST(ViscaEchoDiscardTest, DiscardsTheEchoOnAnRs485Line) {
  TempDir dir;
  SimViscaOptions so;
  so.link_path = dir.path("tty");
  SimViscaCamera cam(so);
  ASSERT_TRUE(cam.Start());
  LinkFaults lf;
  lf.rs485_echo = true;
  cam.SetLinkFaults(lf);
  SerialConfig sc;
  sc.path = so.link_path;
  sc.rs485 = Rs485Mode::kDiscardEcho;
  auto d = MakeSerialViscaDriver(sc, DriverOptions("evi-d70"));
  ASSERT_TRUE(d->Open());
  cam.SetPose(1200, -400, 0);
  auto p = d->Position();
  ASSERT_TRUE(p) << p.error().ToString();
  EXPECT_NEAR(p->pan_deg, 90.0, 1e-9);
  EXPECT_NEAR(p->tilt_deg, -30.0, 1e-9);
}

TEST(ViscaIpTest, MovesAndQueriesOverLoopbackUdp) {
  sim::SimViscaIpCamera cam;
  ASSERT_TRUE(cam.Start());
  visca::UdpOptions u;
  u.host = "127.0.0.1";
  u.port = cam.port();
  auto d = MakeUdpViscaDriver(u, DriverOptions("evi-d70"));
  auto r = d->Open();
  ASSERT_TRUE(r) << r.error().ToString();
  ASSERT_TRUE(d->MoveAbsolute(Abs(90.0, -10.0, std::nullopt, 0x4000)));
  auto idle = d->WaitIdle(5000);
  ASSERT_TRUE(idle) << idle.error().ToString();
  EXPECT_EQ(cam.pan_counts(), 0x04B0);
  EXPECT_EQ(cam.tilt_counts(), -133);
  EXPECT_EQ(cam.zoom_raw(), 0x4000);
  auto p = d->Position();
  ASSERT_TRUE(p) << p.error().ToString();
  EXPECT_NEAR(p->pan_deg, 90.0, 0.075);
  EXPECT_TRUE(d->Name().starts_with("visca-ip["));
}

TEST(ViscaIpTest, LostDatagramIsRetransmittedWithTheSameSequence) {
  sim::SimViscaIpCamera cam;
  ASSERT_TRUE(cam.Start());
  visca::UdpOptions u;
  u.port = cam.port();
  auto o = DriverOptions("evi-d70");
  o.ack_timeout_ms = 40;
  auto d = MakeUdpViscaDriver(u, o);
  ASSERT_TRUE(d->Open());
  cam.DropNextDatagrams(1);
  ASSERT_TRUE(d->MoveAbsolute(Abs(1.5, 0.0)));
  ASSERT_TRUE(d->WaitIdle(3000));
  auto& t = static_cast<visca::UdpViscaTransport&>(d->transport());
  EXPECT_EQ(t.retransmissions(), 1);
  EXPECT_EQ(cam.executed_sequences(), 1);
  EXPECT_EQ(cam.pan_counts(), 20);
}

TEST(ViscaIpTest, NoCameraIsAClearErrorNotAHang) {
  // A bound but silent UDP socket: RESET gets no answer.
  int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  socklen_t len = sizeof a;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  visca::UdpOptions u;
  u.port = ntohs(a.sin_port);
  u.reset_timeout_ms = 50;
  auto d = MakeUdpViscaDriver(u, DriverOptions("evi-d70"));
  auto t0 = std::chrono::steady_clock::now();
  auto r = d->Open();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kTimeout);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::milliseconds(1000));
  ::close(fd);
}

}  // namespace
}  // namespace ptzcal::drivers

namespace ptzcal::drivers {
namespace {

// The camera side of the zero-speed vector of the protocols doc: the simulated camera answers
// the obs-ptz stop 81 01 06 01 00 00 03 03 FF with a syntax error, as the BRC-300 did, and
// accepts the corrected stop our codec produces.
TEST(ViscaCameraCoreTest, ZeroSpeedStopIsASyntaxErrorTheSafeStopIsAccepted) {
  sim::ViscaCameraCore cam{SimViscaOptions{}};
  std::vector<visca::Packet> out;
  auto emit = [&](visca::Packet p, int, uint32_t) { out.push_back(std::move(p)); };
  cam.Handle({0x81, 0x01, 0x06, 0x01, 0x00, 0x00, 0x03, 0x03, 0xFF}, 0, emit);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0], (visca::Packet{0x90, 0x60, 0x02, 0xFF}));
  out.clear();
  cam.Handle(*visca::PanTiltStop(1, 0x0C, 0x0A), 0, emit);
  ASSERT_GE(out.size(), 2u);
  EXPECT_EQ(out[0], (visca::Packet{0x90, 0x41, 0xFF}));
  EXPECT_EQ(out[1], (visca::Packet{0x90, 0x51, 0xFF}));
  out.clear();
  cam.Handle({0x81, 0x21, 0xFF}, 0, emit);  // cancel an empty socket
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0], (visca::Packet{0x90, 0x61, 0x05, 0xFF}));
}

}  // namespace
}  // namespace ptzcal::drivers
