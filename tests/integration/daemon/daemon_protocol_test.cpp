// The real ptzcald, driven over its socket with raw JSON and through ptzctl: on the mock head, and
// with the real VISCA and Pelco-D drivers talking termios to the simulated cameras on a pty (the
// mock camera then renders what the simulated head points at).
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <random>
#include <set>
#include <thread>

#include "tests/integration/daemon/daemon_fixture.h"

namespace ptzcal::testing {
namespace {

using nlohmann::json;

struct Head {
  const char* name;
  const char* toml;
};

class DaemonTest : public ::testing::TestWithParam<Head> {
 protected:
  void SetUp() override {
    dir_ = MakeTempDir("ptzcald-test-");
    ASSERT_FALSE(dir_.empty());
    daemon_ = std::make_unique<DaemonProcess>(dir_, std::string(GetParam().toml) +
                                                        "[limits]\npan_min_deg = -60\npan_max_deg = 60\n"
                                                        "tilt_min_deg = -20\ntilt_max_deg = 25\n");
    ASSERT_TRUE(daemon_->Start()) << daemon_->log();
    ASSERT_TRUE(client_.Connect(daemon_->socket_path()));
    // One encoder step of the head: positions are compared within it.
    auto st = client_.Call({{"command", "status"}});
    ASSERT_TRUE(st) << daemon_->log();
    for (int i = 0; i < 100 && !st->contains("capabilities"); ++i) {
      usleep(20000);  // the devices open on the device thread; bounded wait for them
      st = client_.Call({{"command", "status"}});
    }
    ASSERT_TRUE(st->contains("capabilities")) << st->dump() << daemon_->log();
    step_ = std::max({0.01, (*st)["capabilities"]["pan_step_deg"].get<double>(),
                      (*st)["capabilities"]["tilt_step_deg"].get<double>()}) + 1e-9;
  }
  void TearDown() override {
    client_.Close();
    if (daemon_) {
      EXPECT_TRUE(daemon_->Stop()) << daemon_->log();
    }
    std::filesystem::remove_all(dir_);
  }
  json Position() {
    auto p = client_.Call({{"command", "position"}});
    EXPECT_TRUE(p && (*p)["class"] == "REPLY") << (p ? p->dump() : "no reply");
    return p ? *p : json();
  }

  std::string dir_;
  std::unique_ptr<DaemonProcess> daemon_;
  JsonClient client_;
  double step_ = 0.01;
};

INSTANTIATE_TEST_SUITE_P(Heads, DaemonTest,
                         ::testing::Values(Head{"mock", ""},
                                           Head{"visca", "[ptz]\ndriver = \"visca\"\nsimulate = \"visca\"\n"},
                                           Head{"pelco_d", "[ptz]\ndriver = \"pelco-d\"\nsimulate = \"pelco-d\"\n"}),
                         [](const ::testing::TestParamInfo<Head>& i) { return std::string(i.param.name); });

TEST_P(DaemonTest, GreetsWithItsVersionAndEchoesRequestIds) {
  EXPECT_EQ(client_.greeting()["proto_major"], 1);
  ASSERT_TRUE(client_.Send({{"id", "abc"}, {"command", "status"}}));
  auto r = client_.Next();
  ASSERT_TRUE(r);
  EXPECT_EQ((*r)["class"], "REPLY");
  EXPECT_EQ((*r)["id"], "abc");
  EXPECT_NE((*r)["ptz"].get<std::string>().find(GetParam().name == std::string("pelco_d") ? "pelco" : GetParam().name),
            std::string::npos) << (*r)["ptz"];
  EXPECT_EQ((*r)["limits"]["pan_max_deg"], 60.0);
}

TEST_P(DaemonTest, MovesWithinLimitsAndWaitsForTheHead) {
  auto r = client_.Call({{"command", "move"}, {"pan_deg", 25.0}, {"tilt_deg", -10.0}, {"wait", true}}, 30000);
  ASSERT_TRUE(r);
  ASSERT_EQ((*r)["class"], "REPLY") << r->dump();
  EXPECT_EQ((*r)["settled"], true);
  const json p = Position();
  EXPECT_NEAR(p["pan_deg"].get<double>(), 25.0, step_);
  EXPECT_NEAR(p["tilt_deg"].get<double>(), -10.0, step_);
  EXPECT_FALSE(p["moving"].get<bool>());
  // Relative moves are relative to where the head is.
  r = client_.Call({{"command", "move"}, {"relative", true}, {"pan_deg", -5.0}, {"wait", true}}, 30000);
  ASSERT_TRUE(r && (*r)["class"] == "REPLY") << r->dump();
  EXPECT_NEAR(Position()["pan_deg"].get<double>(), 20.0, step_);
}

// Safety: a move outside the soft limits is refused over the socket and the head does not move.
TEST_P(DaemonTest, MoveOutsideSoftLimitsIsRefusedAndTheHeadStaysPut) {
  auto r = client_.Call({{"command", "move"}, {"pan_deg", 10.0}, {"wait", true}}, 30000);
  ASSERT_TRUE(r && (*r)["class"] == "REPLY");
  for (const json& bad : {json{{"command", "move"}, {"pan_deg", 61.0}},
                          json{{"command", "move"}, {"tilt_deg", -20.5}},
                          json{{"command", "move"}, {"pan_deg", 30.0}, {"tilt_deg", 26.0}},
                          json{{"command", "move"}, {"relative", true}, {"pan_deg", 55.0}}}) {
    auto e = client_.Call(bad);
    ASSERT_TRUE(e);
    EXPECT_EQ((*e)["class"], "ERROR") << bad.dump();
    EXPECT_EQ((*e)["code"], "out-of-limits") << e->dump();
    const json p = Position();
    EXPECT_NEAR(p["pan_deg"].get<double>(), 10.0, step_);
    EXPECT_NEAR(p["tilt_deg"].get<double>(), 0.0, step_);
    EXPECT_FALSE(p["moving"].get<bool>()) << "the head started moving after a refused move";
  }
  std::string out;
  EXPECT_EQ(RunPtzctl(daemon_->socket_path(), {"move", "--pan", "100"}, &out), 5);
}

TEST_P(DaemonTest, BadRequestsGetErrorRepliesAndTheConnectionCarriesOn) {
  struct Case {
    std::string line;
    const char* code;
  } cases[] = {
      {"this is not json", "bad-json"},
      {"[1, 2, 3]", "bad-json"},
      {R"({"id": 1})", "bad-argument"},
      {R"({"id": 2, "command": "fly"})", "unknown-command"},
      {R"({"id": 3, "command": "move", "pan_deg": "left"})", "bad-argument"},
      {R"({"id": 4, "command": "move"})", "bad-argument"},
      {R"({"id": 5, "command": "move", "pan_deg": 1, "speed": 0})", "bad-argument"},
      {R"({"id": 6, "command": "subscribe", "events": ["weather"]})", "bad-argument"},
      {R"({"id": 7, "command": "calibration", "history": -1})", "bad-argument"},
      {R"({"id": 8, "command": "export", "format": "xml"})", "bad-argument"},
      {R"({"id": 9, "command": "recalibrate", "zooms": [2.0]})", "bad-argument"},
      {R"({"id": 10, "command": "cancel"})", "not-found"},
      {R"({"id": 11, "command": "calibration"})", "no-calibration"},
  };
  for (const Case& c : cases) {
    ASSERT_TRUE(client_.SendRaw(c.line + "\n"));
    auto r = client_.Next();
    ASSERT_TRUE(r) << c.line;
    EXPECT_EQ((*r)["class"], "ERROR") << c.line;
    EXPECT_EQ((*r)["code"], c.code) << c.line << " -> " << r->dump();
  }
  // An oversize line: one error, then the next request works.
  ASSERT_TRUE(client_.SendRaw(std::string(200000, 'x') + "\n"));
  auto r = client_.Next();
  ASSERT_TRUE(r);
  EXPECT_EQ((*r)["code"], "line-too-long");
  r = client_.Call({{"command", "status"}});
  ASSERT_TRUE(r);
  EXPECT_EQ((*r)["class"], "REPLY");
}

TEST_P(DaemonTest, PtzctlExitCodes) {
  std::string out;
  EXPECT_EQ(RunPtzctl(daemon_->socket_path(), {"status"}, &out), 0);
  EXPECT_NE(out.find("release"), std::string::npos);
  EXPECT_EQ(RunPtzctl(daemon_->socket_path(), {"--json", "position"}, &out), 0);
  EXPECT_TRUE(json::accept(out)) << out;
  EXPECT_EQ(RunPtzctl(daemon_->socket_path(), {"calibration"}, &out), 9);
  EXPECT_EQ(RunPtzctl(daemon_->socket_path(), {"fly"}, &out), 2);
  EXPECT_EQ(RunPtzctl(daemon_->socket_path(), {"move", "--pan", "ten"}, &out), 2);
  EXPECT_EQ(RunPtzctl(dir_ + "/nobody.sock", {"status"}, &out), 3);
}

// A client that half-closes is still answered: a move with "wait" (after the head settles) and a
// pipeline of position requests, every one, then the daemon closes.
TEST_P(DaemonTest, HalfClosedClientGetsEveryOwedReply) {
  JsonClient c;
  ASSERT_TRUE(c.Connect(daemon_->socket_path()));
  std::string batch = json{{"id", 0}, {"command", "move"}, {"pan_deg", 12.0}, {"wait", true}}.dump() + "\n";
  constexpr int kPositions = 20;
  for (int i = 1; i <= kPositions; ++i) batch += json{{"id", i}, {"command", "position"}}.dump() + "\n";
  ASSERT_TRUE(c.SendRaw(batch));
  c.ShutdownWrite();
  std::set<int> ids;
  json move_reply;
  while (auto m = c.Next(30000)) {
    if (!m->contains("id")) continue;
    EXPECT_EQ((*m)["class"], "REPLY") << m->dump();
    ids.insert((*m)["id"].get<int>());
    if ((*m)["id"] == 0) move_reply = *m;
  }
  EXPECT_EQ(ids.size(), static_cast<size_t>(kPositions + 1)) << "replies lost after the half-close";
  ASSERT_TRUE(move_reply.is_object()) << "the move's reply was lost";
  EXPECT_EQ(move_reply["settled"], true);
  EXPECT_NEAR(move_reply["position"]["pan_deg"].get<double>(), 12.0, step_);
}

// A NUL byte ends nothing: the whole line is bad-json and the head does not move.
TEST_P(DaemonTest, ALineWithANulByteIsBadJsonAndNothingMoves) {
  // One literal with the NUL inside (GCC 12 at -O3 reports a false -Warray-bounds on
  // `std::string&& + char`).
  using namespace std::string_literals;
  ASSERT_TRUE(client_.SendRaw(R"({"command":"move","pan_deg":30,"wait":true})" "\0" "junk\n"s));
  auto r = client_.Next();
  ASSERT_TRUE(r);
  EXPECT_EQ((*r)["code"], "bad-json") << r->dump();
  usleep(200000);
  const json p = Position();
  EXPECT_NEAR(p["pan_deg"].get<double>(), 0.0, step_);
  EXPECT_FALSE(p["moving"].get<bool>());
}

TEST_P(DaemonTest, AnOverflowingNumberIsABadArgumentWithTheIdEchoed) {
  ASSERT_TRUE(client_.SendRaw(R"({"id": 8, "command": "move", "pan_deg": 1e999})" "\n"));
  auto r = client_.Next();
  ASSERT_TRUE(r);
  EXPECT_EQ((*r)["code"], "bad-argument") << r->dump();
  EXPECT_EQ((*r)["id"], 8);
  EXPECT_NE((*r)["message"].get<std::string>().find("pan_deg"), std::string::npos) << r->dump();
}

// 50 clients at once, one of them sending garbage, oversize lines and half-closing: every
// well-formed request is answered, and the daemon keeps neither memory nor descriptors.
TEST_P(DaemonTest, FiftyClientsWithGarbageLeakNothing) {
  // Warm up so that lazily allocated buffers are counted in the baseline.
  // (position goes through the device thread, so the devices, and the mock renderer with its
  // textures, are open by then.)
  for (int i = 0; i < 20; ++i) ASSERT_TRUE(client_.Call({{"command", i % 2 ? "status" : "position"}}));
  const long rss_before = daemon_->RssKb();
  const int fds_before = daemon_->OpenFds();
  ASSERT_GT(rss_before, 0);

  constexpr int kClients = 50;
  constexpr int kRequests = 40;
  std::vector<std::thread> threads;
  std::atomic<int> answered{0}, failures{0};
  for (int t = 0; t < kClients; ++t) {
    threads.emplace_back([&, t] {
      JsonClient c;
      if (!c.Connect(daemon_->socket_path())) {
        ++failures;
        return;
      }
      if (t == 0) {
        // The bad client: random bytes, an oversize line, invalid JSON, then it half-closes.
        std::mt19937 rng(5);
        std::string junk(5000, '\0');
        for (char& ch : junk) ch = static_cast<char>(rng());
        c.SendRaw(junk + "\n");
        c.SendRaw(std::string(300000, '{') + "\n");
        c.SendRaw("{\"command\":\n");
        c.SendRaw(R"({"id": 77, "command": "status"})" "\n");
        c.ShutdownWrite();
        bool got = false;
        while (auto m = c.Next(5000))
          if ((*m).value("id", 0) == 77) got = true;
        if (!got) ++failures;
        return;
      }
      for (int i = 0; i < kRequests; ++i) {
        auto r = c.Call({{"command", i % 2 ? "status" : "position"}});
        if (r && (*r)["class"] == "REPLY") ++answered;
        else ++failures;
      }
      if (t % 10 == 1) {
        // Half-closed after a request: the reply still arrives, then the daemon closes.
        c.Send({{"id", 5}, {"command", "status"}});
        c.ShutdownWrite();
        auto r = c.Next(5000);
        if (!r || (*r)["id"] != 5) ++failures;
      }
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(failures.load(), 0);
  EXPECT_EQ(answered.load(), (kClients - 1) * kRequests);
  // The daemon is still fine and has let every connection go.
  ASSERT_TRUE(client_.Call({{"command", "status"}}));
  for (int i = 0; i < 100 && daemon_->OpenFds() != fds_before; ++i) usleep(20000);
  EXPECT_EQ(daemon_->OpenFds(), fds_before);
  EXPECT_LT(daemon_->RssKb() - rss_before, 5 * 1024) << "RSS before " << rss_before << " kB";
}

}  // namespace
}  // namespace ptzcal::testing
