// The command handlers, run on the daemon's state without a socket (handler_harness.h): each test
// sends request lines through the command table and checks the one answer it owes.
#include <cmath>
#include <fstream>

#include "daemon/ptzcald/commands.h"
#include "tests/support/prometheus_text.h"
#include "tests/unit/daemon_ptzcald/handler_harness.h"

namespace ptzcal::daemon::testing {
namespace {

using nlohmann::json;

ZoomCalibration Setting(double zoom, double zoom_raw, double fx) {
  ZoomCalibration z;
  z.zoom = zoom;
  z.zoom_raw = zoom_raw;
  z.intrinsics = {fx, fx, 0.0, 320.5, 240.5};
  z.stddev = {0.5, 0.5, 0.0, 0.3, 0.3};
  z.rms_px = 0.2;
  z.frames = 9;
  return z;
}

CalibrationRecord Record(std::vector<ZoomCalibration> zooms) {
  CalibrationRecord r;
  r.image_size = {640, 480};
  r.zooms = std::move(zooms);
  return r;
}

TEST(CommandTable, EveryCommandIsFoundAndNamesAreUnique) {
  std::set<std::string_view> names;
  for (auto group : {HeadCommands(), JobCommands(), CalibrationCommands(), AdminCommands()})
    for (const CommandEntry& e : group) {
      EXPECT_TRUE(names.insert(e.name).second) << e.name;
      EXPECT_EQ(FindCommand(e.name), e.handler) << e.name;
    }
  for (const char* documented : {"status", "position", "move", "stop", "recalibrate", "cancel", "calibration",
                                 "export", "subscribe", "reload", "log-level", "center", "project", "metrics"})
    EXPECT_TRUE(names.count(documented)) << documented;
  EXPECT_EQ(FindCommand("fly"), nullptr);
}

TEST_F(HandlerTest, MalformedLinesAndUnknownCommandsGetTheirCodesWithTheId) {
  Build();
  EXPECT_EQ(Ask("not json")["code"], "bad-json");
  json r = Ask(R"({"id": 4, "command": "fly"})");
  EXPECT_EQ(r["code"], "unknown-command");
  EXPECT_EQ(r["id"], 4);
  r = Ask(std::string(R"({"id": 5, "command": "status"})") + '\0' + "junk");
  EXPECT_EQ(r["code"], "bad-json");
}

TEST_F(HandlerTest, PositionReportsTheHeadOrItsFailure) {
  script_->position = {12.5, -3.0, 0.25, 4096.0, false};
  Build();
  json r = Ask(R"({"id": "p", "command": "position"})");
  EXPECT_EQ(r["class"], "REPLY");
  EXPECT_EQ(r["id"], "p");
  EXPECT_EQ(r["pan_deg"], 12.5);
  EXPECT_EQ(r["tilt_deg"], -3.0);
  EXPECT_EQ(r["zoom_raw"], 4096.0);
  {
    std::lock_guard l(*mu_);
    script_->position_error = drivers::Error{drivers::Errc::kTimeout, 0, "no reply in 200 ms"};
  }
  r = Ask(R"({"id": 2, "command": "position"})");
  EXPECT_EQ(r["code"], "device-error");
  EXPECT_NE(r["message"].get<std::string>().find("no reply in 200 ms"), std::string::npos);
}

TEST_F(HandlerTest, MoveArgumentsAreCheckedBeforeTheHeadIsTouched) {
  Build();
  const char* bad[] = {
      R"({"command": "move"})",
      R"({"command": "move", "pan_deg": "left"})",
      R"({"command": "move", "pan_deg": 1, "speed": 0})",
      R"({"command": "move", "pan_deg": 1, "speed": 1.5})",
      R"({"command": "move", "relative": true, "zoom_raw": 100})",
      R"({"command": "move", "pan_deg": 1, "wait": "yes"})",
  };
  for (const char* line : bad) EXPECT_EQ(Ask(line)["code"], "bad-argument") << line;
  std::lock_guard l(*mu_);
  EXPECT_EQ(script_->position.pan_deg, 0.0);
}

TEST_F(HandlerTest, TheDriversRefusalKeepsItsCode) {
  script_->move_error = drivers::Error{drivers::Errc::kOutOfLimits, 0, "pan 200 outside [-170, 170]"};
  Build();
  json r = Ask(R"({"id": 9, "command": "move", "pan_deg": 200})");
  EXPECT_EQ(r["code"], "out-of-limits");
  EXPECT_EQ(r["id"], 9);
  {
    std::lock_guard l(*mu_);
    script_->move_error = drivers::Error{drivers::Errc::kDeviceGone, 0, "unplugged"};
  }
  EXPECT_EQ(Ask(R"({"command": "move", "pan_deg": 2})")["code"], "device-error");
}

TEST_F(HandlerTest, MoveWithWaitAnswersOnlyOnceTheHeadIsIdle) {
  script_->idle_after_polls = 3;
  Build();
  json r = Ask(R"({"id": 1, "command": "move", "pan_deg": 10, "tilt_deg": 5, "wait": true})");
  EXPECT_EQ(r["class"], "REPLY");
  EXPECT_EQ(r["id"], 1);
  EXPECT_EQ(r["settled"], true);
  EXPECT_EQ(r["position"]["pan_deg"], 10.0);
  EXPECT_EQ(r["position"]["moving"], false);
  EXPECT_TRUE(state_->move_waiters.empty());
  // Without wait: accepted at once.
  r = Ask(R"({"id": 2, "command": "move", "pan_deg": 1})");
  EXPECT_EQ(r["accepted"], true);
}

TEST_F(HandlerTest, PipelinedWaitsOfOneClientAreEachAnswered) {
  script_->idle_after_polls = 2;
  Build();
  Dispatch(*state_, 1, R"({"id": 1, "command": "move", "pan_deg": 10, "wait": true})");
  Dispatch(*state_, 1, R"({"id": 2, "command": "move", "pan_deg": 20, "wait": true})");
  ASSERT_TRUE(out_.RunUntil([&] {
    PollMoveWaiters(*state_);
    return Replies(1) == 2;
  }));
  std::set<int> ids;
  for (const auto& l : out_.lines) ids.insert(l.json["id"].get<int>());
  EXPECT_EQ(ids, (std::set<int>{1, 2}));
}

// An answer that closes the connection (the last one a half-closed client was owed) forgets the
// client's other waits while the loop is still walking them.
TEST_F(HandlerTest, AnAnswerThatClosesTheConnectionLeavesTheWaitListWhole) {
  script_->idle_after_polls = 1;
  options_.config.recalibration.settle_timeout_ms = 500;
  Build();
  out_.after_reply = [this](int client) { state_->ForgetClient(client); };
  for (int i = 0; i < 3; ++i)
    Dispatch(*state_, 1, R"({"command": "move", "pan_deg": 10, "wait": true})");
  Dispatch(*state_, 2, R"({"command": "move", "pan_deg": 11, "wait": true})");
  ASSERT_TRUE(out_.RunUntil([&] {
    PollMoveWaiters(*state_);
    return Replies(1) >= 1 && Replies(2) >= 1;
  }));
  out_.RunUntil([] { return false; }, 100);
  EXPECT_EQ(Replies(1), 1u) << "answers to a client already gone";
  EXPECT_EQ(Replies(2), 1u);
  EXPECT_TRUE(state_->move_waiters.empty());
  // The same when the deadline passes.
  {
    std::lock_guard l(*mu_);
    script_->idle_after_polls = 1000000;
  }
  for (int i = 0; i < 3; ++i)
    Dispatch(*state_, 3, R"({"command": "move", "pan_deg": 12, "wait": true})");
  ASSERT_TRUE(out_.RunUntil([&] {
    now_ms_ += 100;
    PollMoveWaiters(*state_);
    return Replies(3) >= 1 && state_->move_waiters.empty();
  }));
  EXPECT_EQ(out_.lines.back().json["code"], "device-error");
}

TEST_F(HandlerTest, AMoveThatNeverSettlesTimesOutWithDeviceError) {
  script_->idle_after_polls = 1000000;
  options_.config.recalibration.settle_timeout_ms = 500;
  Build();
  Dispatch(*state_, 1, R"({"id": 3, "command": "move", "pan_deg": 10, "wait": true})");
  ASSERT_TRUE(out_.RunUntil([&] {
    now_ms_ += 100;  // the loop's clock, not the wall's
    PollMoveWaiters(*state_);
    return Replies(1) == 1;
  }));
  EXPECT_EQ(out_.lines.back().json["code"], "device-error");
  EXPECT_EQ(out_.lines.back().json["id"], 3);
}

TEST_F(HandlerTest, StatusSaysWhatTheDaemonKnows) {
  options_.config.limits.pan_max_deg = 95.0;
  Build();
  json r = Ask(R"({"command": "status"})");
  EXPECT_EQ(r["proto_major"], kProtoMajor);
  EXPECT_EQ(r["ptz"], "fake");
  EXPECT_EQ(r["frames"], "none");
  EXPECT_EQ(r["limits"]["pan_max_deg"], 95.0);
  EXPECT_FALSE(r.contains("calibration"));
  EXPECT_FALSE(r.contains("state_warning"));
}

TEST_F(HandlerTest, StatusWarnsWhenTheStateFileWasUnreadableAndAnOlderRecordIsServed) {
  {
    auto store = CalibrationStore::Open(dir_);
    ASSERT_TRUE(store);
    ASSERT_TRUE(store->Commit(Record({Setting(0.0, 0.0, 700.0)})));
    ASSERT_TRUE(store->Commit(Record({Setting(0.0, 0.0, 710.0)})));
  }
  std::ofstream(dir_ + "/calibration.json") << "{\"schema_version\": 1, \"seq";  // torn by hand
  std::filesystem::remove(dir_ + "/history/00000002.json");
  Build();
  json r = Ask(R"({"command": "status"})");
  ASSERT_TRUE(r.contains("state_warning")) << r.dump();
  EXPECT_NE(r["state_warning"].get<std::string>().find("00000001.json"), std::string::npos) << r["state_warning"];
  EXPECT_EQ(r["calibration"]["sequence"], 1);
}

TEST_F(HandlerTest, CalibrationAtARawZoomSaysItsNormalisedZoom) {
  // The head reports raw zoom 0..16384; one setting calibrated at the wide end.
  script_->caps.has_zoom = true;
  script_->caps.zoom_raw = {0.0, 16384.0};
  Build();
  state_->capabilities = script_->caps;
  ASSERT_TRUE(state_->store.Commit(Record({Setting(0.0, 0.0, 700.0)})));
  json r = Ask(R"({"command": "calibration", "zoom_raw": 8192})");
  ASSERT_EQ(r["class"], "REPLY") << r.dump();
  EXPECT_DOUBLE_EQ(r["at"]["zoom"].get<double>(), 0.5);
  EXPECT_EQ(r["at"]["zoom_raw"], 8192.0);
  EXPECT_EQ(r["at"]["extrapolated"], true);
  r = Ask(R"({"command": "calibration", "zoom": 0.25})");
  EXPECT_DOUBLE_EQ(r["at"]["zoom_raw"].get<double>(), 4096.0);
  EXPECT_DOUBLE_EQ(r["at"]["zoom"].get<double>(), 0.25);
}

TEST_F(HandlerTest, CalibrationBetweenTwoSettingsFollowsTheZoomModel) {
  // No capabilities yet (head not open): the two settings relate zoom and raw.
  Build();
  ASSERT_TRUE(state_->store.Commit(Record({Setting(0.2, 1000.0, 600.0), Setting(0.6, 3000.0, 1350.0)})));
  json r = Ask(R"({"command": "calibration", "zoom_raw": 2000})");
  ASSERT_EQ(r["class"], "REPLY") << r.dump();
  EXPECT_NEAR(r["at"]["zoom"].get<double>(), 0.4, 1e-12);
  EXPECT_EQ(r["at"]["extrapolated"], false);
  // Two settings: the focal length is interpolated in log f, so the midpoint is the geometric mean.
  EXPECT_NEAR(r["at"]["fx"].get<double>(), std::sqrt(600.0 * 1350.0), 1e-9);
  r = Ask(R"({"command": "calibration", "zoom": 0.4})");
  EXPECT_NEAR(r["at"]["zoom_raw"].get<double>(), 2000.0, 1e-9);
  EXPECT_EQ(Ask(R"({"command": "calibration", "zoom": 0.4, "zoom_raw": 2000})")["code"], "bad-argument");
}

TEST_F(HandlerTest, CalibrationWithoutAnyRecordSaysSo) {
  Build();
  EXPECT_EQ(Ask(R"({"command": "calibration"})")["code"], "no-calibration");
  EXPECT_EQ(Ask(R"({"command": "export", "format": "opencv-yaml"})")["code"], "no-calibration");
  EXPECT_EQ(Ask(R"({"command": "calibration", "history": 0})")["code"], "bad-argument");
}

TEST_F(HandlerTest, ExportWritesTheInterpolatedCameraAtTheAskedZoom) {
  Build();
  ASSERT_TRUE(state_->store.Commit(Record({Setting(0.0, 0.0, 700.0), Setting(1.0, 100.0, 1400.0)})));
  json r = Ask(R"({"command": "export", "format": "opencv-yaml", "zoom_raw": 100})");
  ASSERT_EQ(r["class"], "REPLY") << r.dump();
  EXPECT_EQ(r["zoom_raw"], 100.0);
  const std::string text = r["content"];
  const size_t at = text.find("data: [");
  ASSERT_NE(at, std::string::npos) << text;
  EXPECT_NEAR(std::stod(text.substr(at + 7)), 1400.0, 1e-9) << text;  // fx, at the tele setting
  EXPECT_EQ(Ask(R"({"command": "export", "format": "xml"})")["code"], "bad-argument");
}

TEST_F(HandlerTest, SubscribeReplacesTheSetAndRefusesUnknownEvents) {
  Build();
  json r = Ask(R"({"command": "subscribe", "events": ["drift", "position"]})");
  EXPECT_EQ(r["events"], json::array({"drift", "position"}));
  EXPECT_TRUE(out_.AnySubscriber("position"));
  EXPECT_EQ(Ask(R"({"command": "subscribe", "events": ["weather"]})")["code"], "bad-argument");
  Ask(R"({"command": "subscribe", "events": []})");
  EXPECT_FALSE(out_.AnySubscriber("position"));
}

TEST_F(HandlerTest, CancelWithoutAJobAndBadLogLevelsAreRefused) {
  Build();
  EXPECT_EQ(Ask(R"({"command": "cancel"})")["code"], "not-found");
  EXPECT_EQ(Ask(R"({"command": "cancel", "job": "one"})")["code"], "bad-argument");
  EXPECT_EQ(Ask(R"({"command": "log-level", "level": "loud"})")["code"], "bad-argument");
  EXPECT_EQ(Ask(R"({"command": "log-level", "level": "info", "category": "NoSuchCategory"})")["code"], "not-found");
  EXPECT_EQ(Ask(R"({"command": "reload"})")["reloaded"], false);
}

// A move that ends decreasing is pre-positioned below its target first; one from below is sent as is.
TEST_F(HandlerTest, MovesEndWithAnApproachFromBelow) {
  script_->position = {20.0, 10.0, 0.0, 0.0, false};
  Build();
  FakeHead* head = head_;
  EXPECT_EQ(Ask(R"({"command": "move", "pan_deg": 10, "tilt_deg": 12})")["accepted"], true);
  EXPECT_EQ(head->moves, 2);  // pan decreases: pre-position, then the target
  EXPECT_EQ(Ask(R"({"command": "move", "pan_deg": 15})")["accepted"], true);
  EXPECT_EQ(head->moves, 3);  // from below by more than the approach: one move
  EXPECT_EQ(Ask(R"({"command": "move", "relative": true, "tilt_deg": -2})")["accepted"], true);
  EXPECT_EQ(head->moves, 5);
  json p = Ask(R"({"command": "position"})");
  EXPECT_DOUBLE_EQ(p["pan_deg"].get<double>(), 15.0);
  EXPECT_DOUBLE_EQ(p["tilt_deg"].get<double>(), 10.0);
}

// "wait" answers once the position has also held still for the settle interval.
TEST_F(HandlerTest, WaitHoldsForTheSettleInterval) {
  script_->idle_after_polls = 1;
  options_.config.recalibration.settle_interval_ms = 250;
  Build();
  Dispatch(*state_, 1, R"({"id": 7, "command": "move", "pan_deg": 10, "wait": true})");
  // Idle, but the loop's clock has not moved: no answer yet.
  out_.RunUntil([&] {
    PollMoveWaiters(*state_);
    return false;
  }, 200);
  EXPECT_EQ(Replies(1), 0u);
  ASSERT_TRUE(out_.RunUntil([&] {
    now_ms_ += 50;
    PollMoveWaiters(*state_);
    return Replies(1) == 1;
  }));
  EXPECT_GE(now_ms_, 1250);
  EXPECT_EQ(out_.lines.back().json["settled"], true);
}

CalibrationRecord PointingRecord() {
  CalibrationRecord r = Record({Setting(0.0, 0.0, 700.0)});
  r.zooms[0].intrinsics.cx = 322;
  r.zooms[0].intrinsics.cy = 238;
  HeadRecord h;
  h.geometry = {0.996, 1.003, -0.7, 0.3, 0.2, 0.5};
  for (auto& u : h.uncertainty) u.stddev = 0.001;
  r.head = h;
  return r;
}

TEST_F(HandlerTest, CenterAndProjectNeedACalibration) {
  Build();
  EXPECT_EQ(Ask(R"({"command": "center", "u": 100, "v": 100})")["code"], "no-calibration");
  EXPECT_EQ(Ask(R"({"command": "project", "pan_deg": 1, "tilt_deg": 0})")["code"], "no-calibration");
  EXPECT_EQ(Ask(R"({"command": "center", "u": 100})")["code"], "bad-argument");
  EXPECT_EQ(Ask(R"({"command": "project", "pan_deg": "x", "tilt_deg": 0})")["code"], "bad-argument");
}

TEST_F(HandlerTest, CenterMovesToThePlannedTargetAndWaits) {
  script_->position = {10.0, 5.0, 0.0, 0.0, false};
  Build();
  ASSERT_TRUE(state_->store.Commit(PointingRecord()));
  json r = Ask(R"({"id": 3, "command": "center", "u": 500.5, "v": 100.5, "wait": true})");
  ASSERT_EQ(r["class"], "REPLY") << r.dump();
  EXPECT_EQ(r["command"], "center");
  EXPECT_EQ(r["settled"], true);
  const double pan = r["target"]["pan_deg"], tilt = r["target"]["tilt_deg"];
  EXPECT_GT(pan, 10.0);   // right of the centre
  EXPECT_GT(tilt, 5.0);   // above it
  EXPECT_DOUBLE_EQ(r["position"]["pan_deg"].get<double>(), pan);
  EXPECT_DOUBLE_EQ(r["position"]["tilt_deg"].get<double>(), tilt);
  EXPECT_GE(r["predicted_residual_px"].get<double>(), 0.0);
  // project of the pose just reached is the principal point.
  json p = Ask(R"({"command": "project", "pan_deg": )" + std::to_string(pan) + R"(, "tilt_deg": )" + std::to_string(tilt) + "}");
  ASSERT_TRUE(p["pixel"].is_object()) << p.dump();
  EXPECT_NEAR(p["pixel"]["u"].get<double>(), 322.0, 1e-3);
  EXPECT_NEAR(p["pixel"]["v"].get<double>(), 238.0, 1e-3);
  EXPECT_TRUE(Ask(R"({"command": "project", "pan_deg": 150, "tilt_deg": 0})")["pixel"].is_null());
}

TEST_F(HandlerTest, CenterRefusesAPixelOffTheFrameAndATargetBeyondTheLimitsSendingNothing) {
  script_->position = {169.5, 0.0, 0.0, 0.0, false};
  Build();
  ASSERT_TRUE(state_->store.Commit(PointingRecord()));
  FakeHead* head = head_;
  EXPECT_EQ(Ask(R"({"command": "center", "u": 640.5, "v": 100})")["code"], "bad-argument");
  EXPECT_EQ(Ask(R"({"command": "center", "u": 639, "v": 240})")["code"], "out-of-limits");
  EXPECT_EQ(head->moves, 0);
}

// The metrics of a calibrated daemon: the committed focal lengths per raw zoom, their stddev,
// and the calibration's age, read back through the format's own reader.
TEST_F(HandlerTest, MetricsReportTheCommittedCalibration) {
  Build();
  ASSERT_TRUE(state_->store.Commit(Record({Setting(0.2, 1000.0, 600.0), Setting(0.6, 3000.0, 1350.0)})));
  json r = Ask(R"({"id": 9, "command": "metrics"})");
  ASSERT_EQ(r["class"], "REPLY") << r.dump();
  EXPECT_EQ(r["id"], 9);
  EXPECT_EQ(r["format"], "prometheus-text");
  auto e = ptzcal::testing::ParsePrometheusText(r["content"].get<std::string>());
  ASSERT_TRUE(e) << e.error();
  ASSERT_NE(e->Find("ptzcal_focal_px", {{"zoom_raw", "1000"}}), nullptr);
  EXPECT_EQ(e->Find("ptzcal_focal_px", {{"zoom_raw", "1000"}})->value, 600.0);
  EXPECT_EQ(e->Find("ptzcal_focal_px", {{"zoom_raw", "3000"}})->value, 1350.0);
  EXPECT_EQ(e->Find("ptzcal_focal_stddev_px", {{"zoom_raw", "3000"}})->value, 0.5);
  const auto* age = e->Find("ptzcal_calibration_age_seconds");
  ASSERT_NE(age, nullptr);
  // Committed a moment ago (the timestamp has one-second resolution).
  EXPECT_GE(age->value, 0.0);
  EXPECT_LE(age->value, 5.0);
}

}  // namespace
}  // namespace ptzcal::daemon::testing
