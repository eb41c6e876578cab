// Replays every transcript of tests/replay/serial/*.ptzlog against the real driver on a pty, one
// test per file (gpsd's regress-driver, in both directions). The `# Call:` lines are made on the
// driver in order; while a call runs, the player on the pty master checks every `>` line against
// what the driver sends (byte-exact), writes the `<` lines and pauses for `@` lines; after the
// call it checks the `# Expect:` line and that the driver sent nothing more. docs/transcripts.md
// describes the format.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <future>
#include <sstream>

#include "drivers/common/soft_limits.h"
#include "drivers/pelco_d/pelco_d_driver.h"
#include "drivers/serial/pty.h"
#include "drivers/sim/transcript.h"
#include "drivers/visca/visca_driver.h"
#include "tests/unit/drivers_serial/test_util.h"

namespace ptzcal::drivers {
namespace {

using sim::Transcript;
using sim::TranscriptLine;

std::string ReplayDir() { return std::string(PTZCAL_TEST_DATA_DIR) + "/../replay/serial"; }

std::vector<std::string> Transcripts() {
  std::vector<std::string> out;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(ReplayDir(), ec))
    if (e.path().extension() == ".ptzlog") out.push_back(e.path().stem().string());
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<std::string> Words(const std::string& s) {
  std::istringstream in(s);
  std::vector<std::string> w;
  for (std::string x; in >> x;) w.push_back(x);
  return w;
}

Result<std::unique_ptr<PtzDriver>> MakeDriver(const Transcript& t, const std::string& device) {
  SerialConfig sc;
  sc.path = device;
  auto serial = Words(t.Header("Serial"));
  if (!serial.empty()) sc.baud = std::stoi(serial[0]);
  if (serial.size() > 1) sc.framing = *ParseFraming(serial[1]);
  int address = t.Header("Address").empty() ? 1 : std::stoi(t.Header("Address"));
  std::unique_ptr<PtzDriver> d;
  if (t.Header("Driver") == "visca") {
    ViscaOptions o;
    o.address = address;
    o.model = *visca::FindViscaModel(t.Header("Model"));
    o.ack_timeout_ms = 100;
    o.inquiry_timeout_ms = 100;
    o.inquiry_retries = 0;
    d = MakeSerialViscaDriver(sc, o);
  } else if (t.Header("Driver") == "pelco-d") {
    PelcoDOptions o;
    o.serial = sc;
    o.address = static_cast<uint8_t>(address);
    o.model = *FindPelcoDModel(t.Header("Model"));
    o.reply_timeout_ms = 60;
    d = std::make_unique<PelcoDDriver>(o);
  } else {
    return MakeError(Errc::kInvalidArgument, "unknown # Driver: " + t.Header("Driver"));
  }
  SoftLimits limits;
  auto w = Words(t.Header("Limits"));  // "pan LO HI tilt LO HI"
  for (size_t i = 0; i + 2 < w.size(); i += 3) {
    AxisRange r{std::stod(w[i + 1]), std::stod(w[i + 2])};
    if (w[i] == "pan") limits.pan_deg = r;
    if (w[i] == "tilt") limits.tilt_deg = r;
  }
  return std::unique_ptr<PtzDriver>(std::make_unique<SoftLimitedPtz>(std::move(d), limits));
}

// Runs one "# Call:" on the driver; returns "ok", "error <errc>" or "position P T".
std::string RunCall(PtzDriver& d, const std::string& call) {
  auto w = Words(call);
  auto show = [](const Result<void>& r) { return r ? std::string("ok") : "error " + std::string(ToString(r.error().code)); };
  if (w[0] == "open") return show(d.Open());
  if (w[0] == "move-abs") {
    AbsoluteMove m;
    m.pan_deg = std::stod(w[1]);
    m.tilt_deg = std::stod(w[2]);
    return show(d.MoveAbsolute(m));
  }
  if (w[0] == "home") return show(d.Home());
  if (w[0] == "stop") return show(d.Stop());
  if (w[0] == "wait-idle") return show(d.WaitIdle(std::stoi(w[1])));
  if (w[0] == "position") {
    auto p = d.Position();
    if (!p) return "error " + std::string(ToString(p.error().code));
    char buf[64];
    std::snprintf(buf, sizeof buf, "position %.3f %.3f", p->pan_deg, p->tilt_deg);
    return buf;
  }
  return "unknown call " + w[0];
}

class ReplayTest : public ::testing::TestWithParam<std::string> {};

TEST_P(ReplayTest, DriverExchangesExactlyTheTranscript) {
  std::ifstream in(ReplayDir() + "/" + GetParam() + ".ptzlog");
  ASSERT_TRUE(in) << "cannot read " << GetParam();
  std::stringstream ss;
  ss << in.rdbuf();
  auto t = sim::ParseTranscript(ss.str());
  ASSERT_TRUE(t) << t.error().ToString();
  ASSERT_FALSE(t->Header("Source").empty()) << "every transcript says where it comes from";
  auto pty = Pty::Create();
  ASSERT_TRUE(pty);
  auto driver = MakeDriver(*t, pty->slave_path());
  ASSERT_TRUE(driver) << driver.error().ToString();

  // Split into steps at each # Call:.
  struct Step {
    std::string call, expect;
    std::vector<TranscriptLine> lines;
  };
  std::vector<Step> steps;
  for (const auto& l : t->lines) {
    if (l.kind == TranscriptLine::Kind::kHeader && l.key == "Call") steps.push_back({l.text, "", {}});
    else if (l.kind == TranscriptLine::Kind::kHeader && l.key == "Expect" && !steps.empty()) steps.back().expect = l.text;
    else if ((l.kind == TranscriptLine::Kind::kSend || l.kind == TranscriptLine::Kind::kReceive ||
              l.kind == TranscriptLine::Kind::kDelay) && !steps.empty())
      steps.back().lines.push_back(l);
  }
  ASSERT_FALSE(steps.empty());
  for (const auto& step : steps) {
    SCOPED_TRACE("# Call: " + step.call);
    auto call = std::async(std::launch::async, [&] { return RunCall(**driver, step.call); });
    std::vector<uint8_t> rx;
    for (const auto& l : step.lines) {
      if (l.kind == TranscriptLine::Kind::kSend) {
        // Bytes of several '>' lines may arrive in one read: keep what is beyond this line.
        auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(2);
        while (rx.size() < l.bytes.size() && std::chrono::steady_clock::now() < deadline) {
          auto more = testing::DrainMaster(pty->master(), 20);
          rx.insert(rx.end(), more.begin(), more.end());
        }
        std::vector<uint8_t> head(rx.begin(), rx.begin() + static_cast<long>(std::min(rx.size(), l.bytes.size())));
        ASSERT_EQ(sim::FormatHex(head), sim::FormatHex(l.bytes)) << "the driver sent something else";
        rx.erase(rx.begin(), rx.begin() + static_cast<long>(head.size()));
      } else if (l.kind == TranscriptLine::Kind::kReceive) {
        ASSERT_EQ(::write(pty->master(), l.bytes.data(), l.bytes.size()), static_cast<ssize_t>(l.bytes.size()));
      } else {
        std::this_thread::sleep_for(std::chrono::milliseconds(l.delay_ms));  // the transcript's '@' pause
      }
    }
    ASSERT_EQ(call.wait_for(std::chrono::seconds(5)), std::future_status::ready) << "the call did not return";
    std::string result = call.get();
    if (step.expect.rfind("position", 0) == 0) {
      auto want = Words(step.expect), got = Words(result);
      ASSERT_EQ(got.size(), 3u) << result;
      EXPECT_NEAR(std::stod(got[1]), std::stod(want[1]), 1e-3) << result;
      EXPECT_NEAR(std::stod(got[2]), std::stod(want[2]), 1e-3) << result;
    } else {
      EXPECT_EQ(result, step.expect);
    }
    auto extra = testing::DrainMaster(pty->master(), 30);
    extra.insert(extra.begin(), rx.begin(), rx.end());
    EXPECT_TRUE(extra.empty()) << "unexpected bytes after the call: " << sim::FormatHex(extra);
  }
}

INSTANTIATE_TEST_SUITE_P(Transcripts, ReplayTest, ::testing::ValuesIn(Transcripts()),
                         [](const ::testing::TestParamInfo<std::string>& i) { return i.param; });

TEST(TranscriptTest, ParsesAndFormatsEveryLineKind) {
  const char* text = "# Name: x\n# Serial: 9600 8N1\n> 81 09 06 12 FF\n@ 350ms\n< 90 41 FF\n# a comment: with colon\n";
  auto t = sim::ParseTranscript(text);
  ASSERT_TRUE(t) << t.error().ToString();
  ASSERT_EQ(t->lines.size(), 6u);
  EXPECT_EQ(t->Header("Serial"), "9600 8N1");
  EXPECT_EQ(t->lines[2].bytes, (std::vector<uint8_t>{0x81, 0x09, 0x06, 0x12, 0xFF}));
  EXPECT_EQ(t->lines[3].delay_ms, 350);
  EXPECT_EQ(t->lines[5].kind, TranscriptLine::Kind::kComment);
  EXPECT_EQ(t->Format(), text);
  EXPECT_FALSE(sim::ParseTranscript("> 8G\n"));
  EXPECT_FALSE(sim::ParseTranscript("@ 3s\n"));
  EXPECT_FALSE(sim::ParseTranscript("hello\n"));
  EXPECT_FALSE(sim::ParseTranscript(">\n"));
}

}  // namespace
}  // namespace ptzcal::drivers
