#include "daemon/core/protocol.h"

#include <gtest/gtest.h>

namespace ptzcal::daemon {
namespace {

using nlohmann::json;

TEST(Protocol, ParsesARequestAndKeepsItsId) {
  json id;
  auto r = ParseRequest(R"({"id": 7, "command": "move", "pan_deg": 10.5})", &id);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->command, "move");
  EXPECT_EQ(r->id, 7);
  auto pan = OptionalNumber(r->args, "pan_deg");
  ASSERT_TRUE(pan);
  EXPECT_EQ(**pan, 10.5);
}

TEST(Protocol, BadInputGivesTheDocumentedCodes) {
  json id;
  EXPECT_EQ(ParseRequest("{nope", &id).error().code, Errc::kBadJson);
  EXPECT_EQ(ParseRequest("[1,2]", &id).error().code, Errc::kBadJson);
  EXPECT_EQ(ParseRequest(R"({"id": 3})", &id).error().code, Errc::kBadArgument);
  EXPECT_EQ(id, 3);  // still echoed in the error reply
  EXPECT_EQ(ParseRequest(R"({"command": 5})", &id).error().code, Errc::kBadArgument);
  EXPECT_EQ(ParseRequest(R"({"id": [1], "command": "status"})", &id).error().code, Errc::kBadArgument);
  auto r = ParseRequest(R"({"command": "move", "pan_deg": "ten"})", &id);
  ASSERT_TRUE(r);
  auto pan = OptionalNumber(r->args, "pan_deg");
  ASSERT_FALSE(pan);
  EXPECT_NE(pan.error().message.find("pan_deg"), std::string::npos);
}

TEST(Protocol, RepliesEchoTheIdAndEndInANewline) {
  const std::string line = EncodeReply("abc", "status", json{{"ok", true}});
  ASSERT_EQ(line.back(), '\n');
  const json j = json::parse(line);
  EXPECT_EQ(j["class"], "REPLY");
  EXPECT_EQ(j["id"], "abc");
  EXPECT_EQ(j["command"], "status");
  const json e = json::parse(EncodeError(4, Errc::kOutOfLimits, "pan 200 outside [-170, 170]"));
  EXPECT_EQ(e["class"], "ERROR");
  EXPECT_EQ(e["code"], "out-of-limits");
  EXPECT_EQ(e["id"], 4);
  EXPECT_EQ(ErrcFromWire("out-of-limits"), Errc::kOutOfLimits);
}

TEST(Protocol, InvalidUtf8IsReplacedNotThrown) {
  const std::string bad = "\xff\xfe";
  EXPECT_NO_THROW({
    const std::string line = EncodeError(bad, Errc::kBadJson, bad);
    EXPECT_TRUE(json::accept(line));
  });
}

TEST(LineSplitter, SplitsAcrossChunksAndStripsCr) {
  LineSplitter s(64);
  std::string line;
  s.Append("{\"a\"", 4);
  EXPECT_EQ(s.Next(&line), LineSplitter::Status::kNone);
  s.Append(":1}\r\n{}\n", 9);
  ASSERT_EQ(s.Next(&line), LineSplitter::Status::kLine);
  EXPECT_EQ(line, "{\"a\":1}");
  ASSERT_EQ(s.Next(&line), LineSplitter::Status::kLine);
  EXPECT_EQ(line, "{}");
  EXPECT_EQ(s.Next(&line), LineSplitter::Status::kNone);
}

// An oversize line is reported once, never buffered beyond the limit, and the next line after it
// is still read correctly.
TEST(LineSplitter, OversizeLineIsDroppedAndReportedOnce) {
  LineSplitter s(16);
  std::string line;
  const std::string big(1000, 'x');
  for (int i = 0; i < 10; ++i) {
    s.Append(big.data(), big.size());
    EXPECT_LE(s.buffered(), 16u + big.size());
    const auto st = s.Next(&line);
    if (i == 0) EXPECT_EQ(st, LineSplitter::Status::kOversize);
    else EXPECT_EQ(st, LineSplitter::Status::kNone);
  }
  s.Append("\n{\"ok\":1}\n", 10);
  ASSERT_EQ(s.Next(&line), LineSplitter::Status::kLine);
  EXPECT_EQ(line, "{\"ok\":1}");
  // A complete oversize line in one chunk.
  s.Append((big + "\nok\n").data(), big.size() + 4);
  EXPECT_EQ(s.Next(&line), LineSplitter::Status::kOversize);
  ASSERT_EQ(s.Next(&line), LineSplitter::Status::kLine);
  EXPECT_EQ(line, "ok");
}

}  // namespace
}  // namespace ptzcal::daemon

namespace ptzcal::daemon {
namespace {

TEST(Protocol, ANulByteAnywhereMakesTheLineBadJson) {
  using namespace std::string_view_literals;
  nlohmann::json id;
  // Spelled as string_view literals with the NUL inside: GCC 12 at -O3 reports a false
  // -Warray-bounds on `std::string&& + char` here.
  for (const std::string_view line : {R"({"command":"move","pan_deg":30,"wait":true})" "\0" "junk"sv,
                                      "\0" R"({"command":"status"})"sv,
                                      R"({"command":"sta)" "\0" R"(tus"})"sv}) {
    auto r = ParseRequest(line, &id);
    ASSERT_FALSE(r) << "accepted a line with a NUL byte";
    EXPECT_EQ(r.error().code, Errc::kBadJson);
  }
}

TEST(Protocol, ANumberBeyondDoubleRangeIsABadArgumentNamedWithTheIdEchoed) {
  nlohmann::json id;
  auto r = ParseRequest(R"({"id": 12, "command": "move", "pan_deg": 1e999, "tilt_deg": 2})", &id);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kBadArgument);
  EXPECT_NE(r.error().message.find("'pan_deg'"), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find("1e999"), std::string::npos) << r.error().message;
  EXPECT_EQ(id, 12);
  // The id after the number, a negative overflow, one inside an array argument.
  r = ParseRequest(R"({"command": "move", "tilt_deg": -2E+400, "id": "x"})", &id);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kBadArgument);
  EXPECT_NE(r.error().message.find("'tilt_deg'"), std::string::npos) << r.error().message;
  EXPECT_EQ(id, "x");
  r = ParseRequest(R"({"id": 3, "command": "recalibrate", "zooms": [0.5, 1e999]})", &id);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("'zooms'"), std::string::npos) << r.error().message;
  // A string that merely looks like one is no number; an underflow is zero, not an error.
  EXPECT_TRUE(ParseRequest(R"({"command": "status", "note": "1e999"})", &id));
  auto tiny = ParseRequest(R"({"command": "move", "pan_deg": 1e-999})", &id);
  ASSERT_TRUE(tiny);
  EXPECT_EQ(**OptionalNumber(tiny->args, "pan_deg"), 0.0);
  // Bad grammar stays bad-json.
  EXPECT_EQ(ParseRequest(R"({"command": "move", "pan_deg": 1e999,})", &id).error().code, Errc::kBadJson);
}

}  // namespace
}  // namespace ptzcal::daemon
