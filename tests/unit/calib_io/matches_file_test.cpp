#include "calib/io/matches_file.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>

namespace ptzcal::calib::io {
namespace {

using ::testing::HasSubstr;

MatchesFile SampleFile() {
  MatchesFile f;
  MatchProblem p;
  p.id = "p1";
  p.image_size = {500, 400};
  p.frames = {{"f0", std::nullopt, std::nullopt, std::nullopt}, {"f1", 0.5, -0.25, std::nullopt}, {"f2", 1.0 / 3.0, std::nullopt, 2.0}};
  p.pairs.push_back({"f0", "f1", {{1.0, 2.0, 3.0, 4.0}, {0.1, 1e-7, 499.999999999, 1.0 / 7.0}}});
  p.pairs.push_back({"f2", "f0", {{10.0, 20.0, 30.0, 40.0}}});
  f.problems.push_back(p);
  MatchProblem q = p;
  q.id = "second \"quoted\"";
  q.frames[1].pan_deg.reset();
  f.problems.push_back(q);
  return f;
}

TEST(MatchesFileTest, RoundTripIsExact) {
  const MatchesFile f = SampleFile();
  auto back = ParseMatches(MatchesToJson(f));
  ASSERT_TRUE(back.has_value()) << back.error().ToString();
  ASSERT_EQ(back->problems.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    const MatchProblem& a = f.problems[i];
    const MatchProblem& b = back->problems[i];
    EXPECT_EQ(a.id, b.id);
    EXPECT_EQ(a.image_size.width, b.image_size.width);
    EXPECT_EQ(a.image_size.height, b.image_size.height);
    ASSERT_EQ(a.frames.size(), b.frames.size());
    for (size_t k = 0; k < a.frames.size(); ++k) {
      EXPECT_EQ(a.frames[k].id, b.frames[k].id);
      EXPECT_EQ(a.frames[k].pan_deg, b.frames[k].pan_deg);
      EXPECT_EQ(a.frames[k].tilt_deg, b.frames[k].tilt_deg);
    }
    ASSERT_EQ(a.pairs.size(), b.pairs.size());
    for (size_t k = 0; k < a.pairs.size(); ++k) {
      EXPECT_EQ(a.pairs[k].from, b.pairs[k].from);
      EXPECT_EQ(a.pairs[k].to, b.pairs[k].to);
      ASSERT_EQ(a.pairs[k].points.size(), b.pairs[k].points.size());
      for (size_t n = 0; n < a.pairs[k].points.size(); ++n)
        EXPECT_EQ(a.pairs[k].points[n], b.pairs[k].points[n]);  // bit-exact: round-trip digits
    }
  }
  EXPECT_EQ(back->problems[0].FrameIndex("f2"), 2);
  EXPECT_EQ(back->problems[0].FrameIndex("nope"), -1);
}

TEST(MatchesFileTest, ReadsTheIssueExample) {
  const std::string text = R"({"problems": [{"id": "p1", "image_size": [500, 500],
    "frames": [{"id": "f0"}, {"id": "f1", "pan_deg": 0.5, "tilt_deg": 0.5}],
    "pairs": [{"from": "f0", "to": "f1", "points": [[1, 2, 3, 4], [5.5, 6, 7, 8]]}]}]})";
  auto f = ParseMatches(text);
  ASSERT_TRUE(f.has_value()) << f.error().ToString();
  ASSERT_EQ(f->problems.size(), 1u);
  EXPECT_EQ(f->problems[0].image_size.width, 500);
  EXPECT_FALSE(f->problems[0].frames[0].pan_deg.has_value());
  EXPECT_EQ(f->problems[0].frames[1].tilt_deg, 0.5);
  EXPECT_EQ(f->problems[0].pairs[0].points[1], Eigen::Vector4d(5.5, 6, 7, 8));
}

// Builds a one-problem file with `points` as the points of pair 0 and other fields replaceable.
std::string File(const std::string& points, const std::string& frames = R"([{"id": "f0"}, {"id": "f1"}])",
                 const std::string& size = "[500, 500]", const std::string& extra_pair = "") {
  return R"({"problems": [{"id": "ok", "image_size": [10, 10], "frames": [{"id": "a"}, {"id": "b"}],
             "pairs": [{"from": "a", "to": "b", "points": [[1, 2, 3, 4]]}]},
            {"id": "p1", "image_size": )" +
         size + R"(, "frames": )" + frames + R"(, "pairs": [{"from": "f0", "to": "f1", "points": )" +
         points + "}" + extra_pair + "]}]}";
}

struct MalformedCase {
  const char* name;
  std::string text;
  const char* message;  // must appear in the error
};

class MalformedMatchesTest : public ::testing::TestWithParam<MalformedCase> {};

TEST_P(MalformedMatchesTest, NamesProblemAndField) {
  auto f = ParseMatches(GetParam().text);
  ASSERT_FALSE(f.has_value());
  EXPECT_EQ(f.error().code, Errc::kParse);
  EXPECT_THAT(f.error().message, HasSubstr(GetParam().message));
}

INSTANTIATE_TEST_SUITE_P(
    Cases, MalformedMatchesTest,
    ::testing::Values(
        MalformedCase{"StringForNumber", File(R"([[1, 2, 3, 4], [1, "2", 3, 4]])"),
                      R"(problems[1] "p1": pairs[0].points[1][1]: expected a number, got string)"},
        MalformedCase{"NaNLiteral", File(R"([[1, 2, 3, 4], [1, 2, NaN, 4]])"),
                      R"(problems[1] "p1": pairs[0].points[1][2]: expected a number, got NaN)"},
        MalformedCase{"MinusInfinityLiteral", File(R"([[1, 2, 3, -Infinity]])"),
                      R"(problems[1] "p1": pairs[0].points[0][3]: expected a number, got -Infinity)"},
        MalformedCase{"Overflow", File(R"([[1, 2, 3, -1e999]])"),
                      R"(problems[1] "p1": pairs[0].points[0][3]: expected a number, got -1e999 (out of the range)"},
        MalformedCase{"NullForNumber", File(R"([[1, null, 3, 4]])"),
                      R"(problems[1] "p1": pairs[0].points[0][1]: expected a number, got null)"},
        MalformedCase{"ShortRow", File(R"([[1, 2, 3]])"),
                      R"(problems[1] "p1": pairs[0].points[0]: expected [u0, v0, u1, v1], got an array of 3)"},
        MalformedCase{"PointsNotArray", File(R"("many")"),
                      R"(problems[1] "p1": pairs[0].points: expected an array, got string)"},
        MalformedCase{"StringAngle", File("[[1, 2, 3, 4]]", R"([{"id": "f0"}, {"id": "f1", "pan_deg": "0.5"}])"),
                      R"(problems[1] "p1": frames[1].pan_deg: expected a number, got string)"},
        MalformedCase{"NaNAngle", File("[[1, 2, 3, 4]]", R"([{"id": "f0"}, {"id": "f1", "tilt_deg": NaN}])"),
                      R"(problems[1] "p1": frames[1].tilt_deg: expected a number, got NaN)"},
        MalformedCase{"DuplicateFrame", File("[[1, 2, 3, 4]]", R"([{"id": "f0"}, {"id": "f1"}, {"id": "f1"}])"),
                      R"(problems[1] "p1": frames[2].id: duplicate frame id "f1")"},
        MalformedCase{"OneFrame", File("[[1, 2, 3, 4]]", R"([{"id": "f0"}])"),
                      R"(problems[1] "p1": frames: needs at least 2 frames, got 1)"},
        MalformedCase{"UnknownFrameInPair",
                      File("[[1, 2, 3, 4]]", R"([{"id": "f0"}, {"id": "f1"}])", "[500, 500]",
                           R"(, {"from": "f0", "to": "f9", "points": []})"),
                      R"(problems[1] "p1": pairs[1].to: no frame has the id "f9")"},
        MalformedCase{"SelfPair",
                      File("[[1, 2, 3, 4]]", R"([{"id": "f0"}, {"id": "f1"}])", "[500, 500]",
                           R"(, {"from": "f1", "to": "f1", "points": []})"),
                      R"(problems[1] "p1": pairs[1]: pairs a frame with itself)"},
        MalformedCase{"NegativeWidth", File("[[1, 2, 3, 4]]", R"([{"id": "f0"}, {"id": "f1"}])", "[-5, 500]"),
                      R"(problems[1] "p1": image_size[0]: expected a positive integer)"},
        MalformedCase{"FractionalHeight", File("[[1, 2, 3, 4]]", R"([{"id": "f0"}, {"id": "f1"}])", "[5, 1.5]"),
                      R"(problems[1] "p1": image_size[1]: expected a positive integer)"},
        MalformedCase{"SizeNotPair", File("[[1, 2, 3, 4]]", R"([{"id": "f0"}, {"id": "f1"}])", "[500]"),
                      R"(problems[1] "p1": image_size: expected [width, height], got an array of 1)"},
        MalformedCase{"UnknownField", File("[[1, 2, 3, 4]]", R"([{"id": "f0", "pan": 1}, {"id": "f1"}])"),
                      R"(problems[1] "p1": frames[0].pan: unknown field)"},
        MalformedCase{"MissingId", R"({"problems": [{"image_size": [1, 1], "frames": [], "pairs": []}]})",
                      R"(problems[0]: id: missing)"},
        MalformedCase{"NoProblems", R"({"problems": []})", "problems: is empty"},
        MalformedCase{"NotAnObject", R"([1, 2])", "(top level): expected an object, got array"},
        MalformedCase{"Syntax", "{\"problems\": [\n  {\"id\": \"p1\",,}]}", "JSON syntax error at line 2"}),
    [](const auto& info) { return std::string(info.param.name); });

TEST(MatchesFileTest, NaNInsideAStringIsJustText) {
  // The NaN-token protection must not touch strings: an id "NaN" is a valid id.
  const std::string text = R"({"problems": [{"id": "NaN", "image_size": [10, 10],
    "frames": [{"id": "Infinity"}, {"id": "b\"NaN"}],
    "pairs": [{"from": "Infinity", "to": "b\"NaN", "points": [[1, 2, 3, 4]]}]}]})";
  auto f = ParseMatches(text);
  ASSERT_TRUE(f.has_value()) << f.error().ToString();
  EXPECT_EQ(f->problems[0].id, "NaN");
  EXPECT_EQ(f->problems[0].frames[1].id, "b\"NaN");
}

TEST(MatchesFileTest, ReportsEveryErrorNotOnlyTheFirst) {
  auto f = ParseMatches(File(R"([[1, "x", 3, 4], [1, 2, 3, true]])"));
  ASSERT_FALSE(f.has_value());
  EXPECT_THAT(f.error().message, HasSubstr("points[0][1]: expected a number, got string"));
  EXPECT_THAT(f.error().message, HasSubstr("points[1][3]: expected a number, got boolean"));
}

TEST(MatchesFileTest, MissingFileIsAnIoError) {
  auto f = ReadMatchesFile("/nonexistent/dir/m.json");
  ASSERT_FALSE(f.has_value());
  EXPECT_EQ(f.error().code, Errc::kIo);
  EXPECT_THAT(f.error().message, HasSubstr("/nonexistent/dir/m.json"));
}

}  // namespace
}  // namespace ptzcal::calib::io
