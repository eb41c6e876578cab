// The onvif driver against the simulated ONVIF camera (tools/onvif_sim) over real HTTP on
// 127.0.0.1 (an ephemeral port). The simulator checks every request with its own code -- SOAP 1.2
// envelope, action, UsernameToken digest recomputed, HTTP digest -- and each test ends by asserting
// it saw no violation. Where the head went is read from the simulated head, not from the driver.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <sys/stat.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <thread>

#include "drivers/common/soft_limits.h"
#include "drivers/onvif/http_transport.h"
#include "drivers/onvif/onvif_driver.h"
#include "drivers/onvif/onvif_spec.h"
#include "drivers/registry/registry.h"
#include "tools/onvif_sim/onvif_sim_server.h"

namespace ptzcal::drivers {
namespace {

using sim_ip::OnvifAuth;
using sim_ip::OnvifSimFaults;
using sim_ip::OnvifSimOptions;
using sim_ip::OnvifSimServer;
using sim_ip::SimulatedHead;
using ::testing::HasSubstr;
using ::testing::IsEmpty;
using Clock = std::chrono::steady_clock;

AbsoluteMove Abs(std::optional<double> pan, std::optional<double> tilt, std::optional<double> zoom = std::nullopt,
                 double speed = 1.0) {
  AbsoluteMove m;
  m.pan_deg = pan;
  m.tilt_deg = tilt;
  m.zoom = zoom;
  m.speed = speed;
  return m;
}

// A head ten times as fast as the simulator's default, so that the tests take little time.
sim_ip::SimulatedHeadParams FastHead() {
  sim_ip::SimulatedHeadParams p;
  for (auto* a : {&p.pan, &p.tilt, &p.zoom}) {
    a->max_speed *= 10.0;
    a->accel *= 100.0;
  }
  return p;
}

int64_t MsSince(Clock::time_point t0) {
  return std::chrono::duration_cast<std::chrono::milliseconds>(Clock::now() - t0).count();
}

class OnvifDriverTest : public ::testing::Test {
 protected:
  void TearDown() override {
    driver_.reset();
    if (server_) {
      EXPECT_THAT(server_->violations(), IsEmpty()) << "the simulator refused requests of the driver";
      server_->Stop();
    }
  }

  void StartServer(OnvifSimOptions options = {}) {
    server_ = std::make_unique<OnvifSimServer>(head_, options);
    auto r = server_->Start();
    ASSERT_TRUE(r) << r.error().ToString();
    ASSERT_NE(server_->port(), 0);
  }

  // The driver as a user would configure it for the simulator's default camera.
  OnvifOptions Options() const {
    OnvifOptions o;
    o.url = server_->device_url();
    o.username = "admin";
    o.password = "secret";
    o.timeout_ms = 2000;
    o.pan_range_deg = AxisRange{-170.0, 170.0};
    o.tilt_range_deg = AxisRange{-30.0, 90.0};
    return o;
  }

  OnvifDriver& Make(OnvifOptions o) {
    driver_ = std::make_unique<OnvifDriver>(std::make_unique<onvif::CurlHttpTransport>(), std::move(o));
    return *driver_;
  }

  OnvifDriver& Open(OnvifOptions o) {
    OnvifDriver& d = Make(std::move(o));
    auto r = d.Open();
    EXPECT_TRUE(r) << r.error().ToString();
    return d;
  }

  std::vector<std::string> Actions() const {
    std::vector<std::string> a;
    for (const auto& r : server_->requests()) a.push_back(r.action);
    return a;
  }

  SimulatedHead head_{FastHead()};
  std::unique_ptr<OnvifSimServer> server_;
  std::unique_ptr<OnvifDriver> driver_;
};

TEST_F(OnvifDriverTest, OpenFindsTheServicesTheFirstPtzProfileAndTheSpaces) {
  StartServer();
  OnvifDriver& d = Open(Options());
  EXPECT_EQ(d.profile_token(), "profile_ptz") << "the first profile has no PTZ configuration";
  EXPECT_THAT(d.ptz_address(), HasSubstr("/onvif/ptz_service"));
  EXPECT_THAT(d.media_address(), HasSubstr("/onvif/media_service"));
  EXPECT_THAT(Actions(), ::testing::ElementsAre("GetSystemDateAndTime", "GetServices", "GetProfiles",
                                                "GetConfigurationOptions"));
  for (const auto& r : server_->requests()) {
    EXPECT_EQ(r.http_status, 200) << r.action << ": " << r.problem;
    if (r.action != "GetSystemDateAndTime") {
      EXPECT_EQ(r.auth, "ws-security") << r.action << ": digest not recomputed";
    }
  }
  const PtzCapabilities c = d.Capabilities();
  EXPECT_EQ(c.pan_deg.min, -170.0);
  EXPECT_EQ(c.pan_deg.max, 170.0);
  EXPECT_EQ(c.tilt_deg.min, -30.0);
  EXPECT_EQ(c.tilt_deg.max, 90.0);
  EXPECT_TRUE(c.has_zoom);
  EXPECT_TRUE(c.relative_move);
  EXPECT_TRUE(c.continuous_move);
}

TEST_F(OnvifDriverTest, OldDevicesWithoutGetServicesAreDiscoveredThroughGetCapabilities) {
  OnvifSimOptions o;
  o.get_services = false;
  StartServer(o);
  OnvifDriver& d = Open(Options());
  EXPECT_THAT(Actions(), ::testing::Contains("GetCapabilities"));
  EXPECT_THAT(d.ptz_address(), HasSubstr("/onvif/ptz_service"));
  ASSERT_TRUE(d.MoveAbsolute(Abs(5.0, 5.0)));
}

TEST_F(OnvifDriverTest, AConfiguredProfileIsUsedAndAnUnknownOneIsRefusedNamingTheKnownOnes) {
  StartServer();
  OnvifOptions o = Options();
  o.profile = "profile_ptz";
  EXPECT_EQ(Open(o).profile_token(), "profile_ptz");
  o.profile = "nope";
  auto r = Make(o).Open();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kInvalidArgument);
  EXPECT_THAT(r.error().message, HasSubstr("profile_sub (no PTZ)"));
}

// A camera whose generic space runs against ptzcal's sense on both axes, over an asymmetric span:
// the mapping must bring the head to the very degrees asked, and read them back.
TEST_F(OnvifDriverTest, AbsoluteMovesMapDegreesThroughTheRangesWithInversion) {
  OnvifSimOptions so;
  so.pan_range_deg = {-150.0, 165.0};  // within the head's end stops (+-170, -30..90)
  so.tilt_range_deg = {-20.0, 70.0};
  so.invert_pan = true;
  so.invert_tilt = true;
  StartServer(so);
  OnvifOptions o = Options();
  o.pan_range_deg = AxisRange{-150.0, 165.0};
  o.tilt_range_deg = AxisRange{-20.0, 70.0};
  o.invert_pan = true;
  o.invert_tilt = true;
  OnvifDriver& d = Open(o);
  for (auto [pan, tilt] : {std::pair{40.0, -12.5}, std::pair{-150.0, 70.0}, std::pair{165.0, -20.0}}) {
    ASSERT_TRUE(d.MoveAbsolute(Abs(pan, tilt))) << pan;
    ASSERT_TRUE(d.WaitIdle(10000));
    const auto s = head_.State();
    EXPECT_NEAR(s.pan_deg, pan, 1e-6);
    EXPECT_NEAR(s.tilt_deg, tilt, 1e-6);
    auto p = d.Position();
    ASSERT_TRUE(p) << p.error().ToString();
    EXPECT_NEAR(p->pan_deg, pan, 1e-6);
    EXPECT_NEAR(p->tilt_deg, tilt, 1e-6);
    EXPECT_FALSE(p->moving);
  }
  // Positive pan speed turns the head to the right (its degrees grow) although the camera's x falls.
  const double before = head_.State().pan_deg;
  ASSERT_TRUE(d.MoveContinuous({.pan_speed = -0.3, .tilt_speed = 0.0, .zoom_speed = 0.0}));
  std::this_thread::sleep_for(std::chrono::milliseconds(150));
  ASSERT_TRUE(d.Stop());
  ASSERT_TRUE(d.WaitIdle(5000));
  EXPECT_LT(head_.State().pan_deg, before - 1.0);
  // Outside the camera's range: refused, nothing sent.
  const size_t sent = server_->requests().size();
  auto r = d.MoveAbsolute(Abs(166.0, 0.0));
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kInvalidArgument);
  EXPECT_EQ(server_->requests().size(), sent);
}

TEST_F(OnvifDriverTest, WithoutRangesTheCamerasDegreesSpaceIsUsedAndWithoutOneOpenAsksForRanges) {
  OnvifSimOptions so;
  so.publish_degrees = true;
  so.invert_pan = true;
  StartServer(so);
  OnvifOptions o = Options();
  o.pan_range_deg.reset();
  o.tilt_range_deg.reset();
  o.invert_pan = true;
  OnvifDriver& d = Open(o);
  EXPECT_EQ(d.Capabilities().pan_deg.min, -170.0);
  EXPECT_EQ(d.Capabilities().pan_deg.max, 170.0);
  ASSERT_TRUE(d.MoveAbsolute(Abs(-25.0, 33.0)));
  ASSERT_TRUE(d.WaitIdle(5000));
  EXPECT_NEAR(head_.State().pan_deg, -25.0, 1e-9);
  EXPECT_NEAR(head_.State().tilt_deg, 33.0, 1e-9);
  // The camera reports its status in the generic space: read through the span of its degrees.
  auto p = d.Position();
  ASSERT_TRUE(p) << p.error().ToString();
  EXPECT_NEAR(p->pan_deg, -25.0, 1e-6);
  EXPECT_NEAR(p->tilt_deg, 33.0, 1e-6);

  server_->Stop();
  so.publish_degrees = false;
  StartServer(so);
  o.url = server_->device_url();
  auto r = Make(o).Open();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kInvalidArgument);
  EXPECT_THAT(r.error().message, HasSubstr("pan_range_deg"));
}

TEST_F(OnvifDriverTest, RelativeMovesZoomAndTheMoveStatus) {
  StartServer();
  OnvifDriver& d = Open(Options());
  ASSERT_TRUE(d.MoveAbsolute(Abs(10.0, 5.0, 0.25)));
  ASSERT_TRUE(d.WaitIdle(5000));
  EXPECT_NEAR(head_.State().zoom, 0.25, 1e-9);
  ASSERT_TRUE(d.MoveRelative({.pan_deg = 15.0, .tilt_deg = -7.0, .zoom = 0.5, .speed = 1.0}));
  ASSERT_TRUE(d.WaitIdle(5000));
  const auto s = head_.State();
  EXPECT_NEAR(s.pan_deg, 25.0, 1e-6);
  EXPECT_NEAR(s.tilt_deg, -2.0, 1e-6);
  EXPECT_NEAR(s.zoom, 0.75, 1e-6);
  auto p = d.Position();
  ASSERT_TRUE(p);
  EXPECT_NEAR(p->zoom, 0.75, 1e-6);
  EXPECT_NEAR(p->zoom_raw, 0.75, 1e-6);
  // A slow long move is reported as moving until it is over.
  ASSERT_TRUE(d.MoveAbsolute(Abs(-100.0, 0.0, std::nullopt, 0.2)));
  auto during = d.Position();
  ASSERT_TRUE(during);
  EXPECT_TRUE(during->moving);
  ASSERT_TRUE(d.WaitIdle(10000));
  EXPECT_NEAR(head_.State().pan_deg, -100.0, 1e-6);
  EXPECT_FALSE(head_.State().pan_tilt_moving);
}

TEST_F(OnvifDriverTest, HttpDigestIsTheFallbackWhenTheCameraTakesNoUsernameToken) {
  OnvifSimOptions so;
  so.auth = OnvifAuth::kHttpDigest;
  StartServer(so);
  OnvifDriver& d = Open(Options());
  EXPECT_TRUE(d.using_http_digest());
  ASSERT_TRUE(d.MoveAbsolute(Abs(3.0, 4.0)));
  ASSERT_TRUE(d.WaitIdle(5000));
  EXPECT_NEAR(head_.State().pan_deg, 3.0, 1e-6);
  const auto requests = server_->requests();
  ASSERT_FALSE(requests.empty());
  EXPECT_EQ(requests.back().auth, "http-digest");
}

TEST_F(OnvifDriverTest, AWrongPasswordIsAClearAuthenticationError) {
  for (OnvifAuth auth : {OnvifAuth::kWsSecurity, OnvifAuth::kHttpDigest, OnvifAuth::kEither}) {
    OnvifSimOptions so;
    so.auth = auth;
    StartServer(so);
    OnvifOptions o = Options();
    o.password = "wrong";
    auto r = Make(o).Open();
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, Errc::kDeviceError);
    EXPECT_THAT(r.error().message, HasSubstr("authentication failed (check username and password)"));
    EXPECT_THAT(r.error().message, HasSubstr("NotAuthorized")) << static_cast<int>(auth);
    server_->Stop();
  }
}

TEST_F(OnvifDriverTest, ASoapFaultIsAnErrorNamingItsCodeAndReason) {
  StartServer();
  OnvifDriver& d = Open(Options());
  OnvifSimFaults f;
  f.soap_fault_next = 1;
  f.fault_code = "env:Receiver";
  f.fault_subcode = "ter:Action";
  f.fault_reason = "pan motor overheated";
  server_->SetFaults(f);
  auto r = d.MoveAbsolute(Abs(1.0, 1.0));
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kDeviceError);
  EXPECT_THAT(r.error().message, HasSubstr("env:Receiver/ter:Action"));
  EXPECT_THAT(r.error().message, HasSubstr("pan motor overheated"));
  EXPECT_THAT(r.error().message, HasSubstr("AbsoluteMove"));
  EXPECT_TRUE(d.MoveAbsolute(Abs(1.0, 1.0))) << "one fault, then service as usual";
}

TEST_F(OnvifDriverTest, AStalledCameraIsATimeoutWithinTimeoutMs) {
  StartServer();
  OnvifOptions o = Options();
  o.timeout_ms = 300;
  OnvifDriver& d = Open(o);
  OnvifSimFaults f;
  f.stall_next = 1;
  f.stall_ms = 20000;
  server_->SetFaults(f);
  const auto t0 = Clock::now();
  auto r = d.Position();
  const int64_t took = MsSince(t0);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kTimeout);
  EXPECT_THAT(r.error().message, HasSubstr("300 ms"));
  EXPECT_GE(took, 250);
  EXPECT_LE(took, 1500);
}

TEST_F(OnvifDriverTest, ARefusedConnectionIsDeviceGoneAtOnce) {
  StartServer();
  OnvifOptions o = Options();
  server_->Stop();  // the port is free now: connections are refused
  server_.reset();
  const auto t0 = Clock::now();
  auto r = Make(o).Open();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kDeviceGone);
  EXPECT_THAT(r.error().message, HasSubstr("cannot connect"));
  EXPECT_LE(MsSince(t0), o.timeout_ms);
}

TEST_F(OnvifDriverTest, GarbledAndTruncatedAnswersAreGarbledReplies) {
  StartServer();
  OnvifDriver& d = Open(Options());
  for (bool truncate : {false, true}) {
    OnvifSimFaults f;
    f.garble_next = 1;
    f.truncate = truncate;
    server_->SetFaults(f);
    const auto t0 = Clock::now();
    auto r = d.Position();
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, Errc::kGarbledReply) << r.error().message;
    EXPECT_THAT(r.error().message, HasSubstr("GetStatus"));
    EXPECT_LE(MsSince(t0), 2000);
  }
  EXPECT_TRUE(d.Position());
}

// The daemon wraps every driver in SoftLimitedPtz; through it, an ONVIF head must never be sent
// a target outside the limits, and a continuous move must stop at them.
TEST_F(OnvifDriverTest, SoftLimitsHoldForOnvifMoves) {
  StartServer();
  SoftLimits limits;
  limits.pan_deg = AxisRange{-30.0, 30.0};
  limits.tilt_deg = AxisRange{-10.0, 20.0};
  OnvifOptions o = Options();
  o.max_pan_speed_dps = head_.params().pan.max_speed;
  o.max_tilt_speed_dps = head_.params().tilt.max_speed;
  auto inner = std::make_unique<OnvifDriver>(std::make_unique<onvif::CurlHttpTransport>(), o);
  SoftLimitedPtz ptz(std::move(inner), limits);
  ASSERT_TRUE(ptz.Open());
  EXPECT_EQ(ptz.Capabilities().pan_deg.max, 30.0);

  server_->ClearLog();
  EXPECT_EQ(ptz.MoveAbsolute(Abs(45.0, 0.0)).error().code, Errc::kOutOfLimits);
  EXPECT_EQ(ptz.MoveAbsolute(Abs(0.0, -11.0)).error().code, Errc::kOutOfLimits);
  ASSERT_TRUE(ptz.MoveAbsolute(Abs(25.0, 0.0)));
  ASSERT_TRUE(ptz.WaitIdle(5000));
  EXPECT_EQ(ptz.MoveRelative({.pan_deg = 10.0, .tilt_deg = 0.0, .zoom = 0.0, .speed = 1.0}).error().code,
            Errc::kOutOfLimits);
  for (const auto& r : server_->requests()) {
    if (r.action != "AbsoluteMove" && r.action != "RelativeMove") continue;
    EXPECT_LE(r.pan_target_deg, 30.0);
    EXPECT_GE(r.pan_target_deg, -30.0);
  }
  EXPECT_NEAR(head_.State().pan_deg, 25.0, 1e-6);

  // Continuous towards +30 at 2% of 1200 deg/s: stopped before the limit.
  ASSERT_TRUE(ptz.MoveContinuous({.pan_speed = 0.02, .tilt_speed = 0.0, .zoom_speed = 0.0}));
  auto idle = ptz.WaitIdle(5000);
  ASSERT_TRUE(idle) << idle.error().ToString();
  EXPECT_LE(head_.State().pan_deg, 30.0);
  EXPECT_GT(head_.State().pan_deg, 26.0) << "stopped far too early";
}

// Through the driver table, as ptzcald and `ptzcal ptz` make it: the maker loads ptzcal_onvif.so
// (from the build tree here) and the driver it returns works.
TEST_F(OnvifDriverTest, TheTableMakesTheDriverFromItsModule) {
  StartServer();
  const PtzDriverSpec* spec = FindPtzDriver("onvif");
  ASSERT_NE(spec, nullptr);
  OptionInputs in;
  in["url"] = OptionInput{OptionValue(server_->device_url())};
  in["username"] = OptionInput{OptionValue(std::string("admin"))};
  in["password"] = OptionInput{OptionValue(std::string("secret"))};
  in["pan_range_deg"] = OptionInput{OptionValue(NumberRange{-170.0, 170.0})};
  in["tilt_range_deg"] = OptionInput{OptionValue(NumberRange{-30.0, 90.0})};
  auto v = ValidatePtzOptions(*spec, in);
  ASSERT_TRUE(std::holds_alternative<OptionValues>(v));
  auto backend = MakePtzBackend(*spec, std::get<OptionValues>(v), DriverContext{});
  ASSERT_TRUE(backend) << backend.error().ToString();
  ASSERT_TRUE(backend->driver->Open());
  EXPECT_THAT(backend->driver->Name(), HasSubstr("onvif["));
  ASSERT_TRUE(backend->driver->MoveAbsolute(Abs(-12.0, 8.0)));
  ASSERT_TRUE(backend->driver->WaitIdle(5000));
  EXPECT_NEAR(head_.State().pan_deg, -12.0, 1e-6);
  EXPECT_NEAR(head_.State().tilt_deg, 8.0, 1e-6);
}

// The simulator's checks are not vacuous: requests that break SOAP 1.2, the action or the token
// are refused and recorded, and a tampered digest does not authenticate.
TEST(OnvifSimulatorTest, RefusesWhatACorrectClientNeverSends) {
  SimulatedHead head;
  OnvifSimOptions so;
  so.auth = OnvifAuth::kWsSecurity;
  OnvifSimServer server(head, so);
  ASSERT_TRUE(server.Start());
  onvif::CurlHttpTransport http;
  const std::string ptz = "http://127.0.0.1:" + std::to_string(server.port()) + "/onvif/ptz_service";
  auto post = [&](const std::string& body, const std::string& content_type) {
    onvif::HttpRequest r;
    r.url = ptz;
    r.body = body;
    r.content_type = content_type;
    r.timeout_ms = 2000;
    auto a = http.Post(r);
    EXPECT_TRUE(a) << a.error().ToString();
    return a ? a->status : 0;
  };
  auto token = onvif::MakeUsernameToken("admin", "secret", std::time(nullptr));
  ASSERT_TRUE(token);
  const onvif::SoapRequest good = onvif::GetStatusRequest(*token, "profile_ptz");
  EXPECT_EQ(post(good.envelope, good.ContentType()), 200);
  EXPECT_TRUE(server.violations().empty());
  EXPECT_EQ(server.requests().back().auth, "ws-security");

  // The same token again: a replay.
  EXPECT_EQ(post(good.envelope, good.ContentType()), 400);
  ASSERT_EQ(server.violations().size(), 1u);
  EXPECT_THAT(server.violations().back(), HasSubstr("replay"));

  // SOAP 1.1's namespace.
  auto fresh = [&] { return onvif::GetStatusRequest(*onvif::MakeUsernameToken("admin", "secret", std::time(nullptr)), "profile_ptz"); };
  std::string soap11 = fresh().envelope;
  soap11.replace(soap11.find("http://www.w3.org/2003/05/soap-envelope"), 39, "http://schemas.xmlsoap.org/soap/envelope/");
  EXPECT_EQ(post(soap11, good.ContentType()), 400);
  EXPECT_THAT(server.violations().back(), HasSubstr("not a SOAP 1.2 Envelope"));

  // An action that names another operation; a SOAP 1.1 content type.
  const onvif::SoapRequest r = fresh();
  EXPECT_EQ(post(r.envelope, "application/soap+xml; action=\"http://www.onvif.org/ver20/ptz/wsdl/Stop\""), 400);
  EXPECT_THAT(server.violations().back(), HasSubstr("does not name the body's"));
  EXPECT_EQ(post(fresh().envelope, "text/xml"), 415);
  EXPECT_EQ(server.violations().size(), 4u);

  // A digest computed for another Created: well formed, but not authenticated.
  auto t = *onvif::MakeUsernameToken("admin", "secret", std::time(nullptr));
  t.created = onvif::FormatUtc(std::time(nullptr) - 1);
  const onvif::SoapRequest tampered = onvif::GetStatusRequest(t, "profile_ptz");
  EXPECT_EQ(post(tampered.envelope, tampered.ContentType()), 400);
  EXPECT_EQ(server.requests().back().auth, "none");
  EXPECT_THAT(server.requests().back().problem, HasSubstr("not authorized"));
  EXPECT_EQ(server.violations().size(), 4u) << "a wrong password is not the client's protocol error";
  server.Stop();
}

TEST(OnvifSpecTest, TheTableDeclaresTheDriverAndItsOptions) {
  const PtzDriverSpec* spec = FindPtzDriver("onvif");
  ASSERT_NE(spec, nullptr);
  OptionInputs in;
  in["url"] = OptionInput{OptionValue(std::string("http://192.0.2.1/onvif/device_service"))};
  in["pan_range_deg"] = OptionInput{OptionValue(std::string("-170,170")), true};
  in["tilt_range_deg"] = OptionInput{OptionValue(NumberRange{-30.0, 90.0})};
  auto ok = ValidatePtzOptions(*spec, in);
  ASSERT_TRUE(std::holds_alternative<OptionValues>(ok));
  const auto& v = std::get<OptionValues>(ok);
  EXPECT_EQ(v.Range("pan_range_deg"), (NumberRange{-170.0, 170.0}));
  EXPECT_EQ(v.Integer("timeout_ms"), 5000);

  in["tilt_range_deg"] = OptionInput{OptionValue(NumberRange{90.0, -30.0})};
  in["password"] = OptionInput{OptionValue(std::string("x"))};
  auto bad = ValidatePtzOptions(*spec, in);
  ASSERT_TRUE(std::holds_alternative<OptionIssues>(bad));
  EXPECT_EQ(std::get<OptionIssues>(bad).front().key, "tilt_range_deg");

  in.erase("tilt_range_deg");
  auto rules = ValidatePtzOptions(*spec, in);
  ASSERT_TRUE(std::holds_alternative<OptionIssues>(rules));
  std::vector<std::string> keys;
  for (const auto& i : std::get<OptionIssues>(rules)) keys.push_back(i.key);
  EXPECT_THAT(keys, ::testing::UnorderedElementsAre("tilt_range_deg", "username"));
}

TEST(OnvifPasswordFileTest, APasswordFileReadableByEveryoneIsRefused) {
  const auto dir = std::filesystem::temp_directory_path() / ("ptzcal-onvif-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto path = dir / "password";
  std::ofstream(path) << "s3cret\nignored\n";
  ::chmod(path.c_str(), 0644);
  auto open = ReadPasswordFile(path.string());
  ASSERT_FALSE(open);
  EXPECT_THAT(open.error().message, HasSubstr("readable by everyone"));
  ::chmod(path.c_str(), 0600);
  auto ok = ReadPasswordFile(path.string());
  ASSERT_TRUE(ok) << ok.error().ToString();
  EXPECT_EQ(*ok, "s3cret");
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace ptzcal::drivers
