#include "calib/io/results_file.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

namespace ptzcal::calib::io {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

ResultsFile Sample() {
  ResultsFile file;
  ProblemResult ok;
  ok.id = "p1";
  ok.ok = true;
  ok.method = "pan-tilt-closed-form";
  ok.rms_px = 0.41;
  FrameResult f0{"f0", {1000.2, 1000.2, 0.0, 250.0, 250.0}, {0.0, 0.0, 0.0}, 1.0, std::nullopt, std::nullopt};
  FrameResult f1{"f1", {1100.25, 1100.25, 0.0, 250.0, 250.0}, {0.5, -0.25, 1.0 / 3.0}, 1.1, std::nullopt, std::nullopt};
  f1.stddev = IntrinsicsStddev{12.5, std::nullopt, std::nullopt, 0.25, 0.5};
  ok.frames = {f0, f1};
  ok.distortion = Distortion{DistortionModel::kPiecewise, {1.01, -0.02, 0.97}, 0.75};
  ok.termination = "CONVERGENCE: function tolerance reached";
  ok.warnings = {"priors outvoted"};
  file.results.push_back(ok);
  ProblemResult bad;
  bad.id = "p2";
  bad.ok = false;
  bad.error = "too few points: pair f0-f1 has 3 points, at least 4 are needed";
  file.results.push_back(bad);
  return file;
}

TEST(ResultsFileTest, WritesTheIssueSchema) {
  const auto j = nlohmann::json::parse(ResultsToJson(Sample()));
  EXPECT_EQ(j.at("schema_version"), kResultsSchemaVersion);
  const auto& r = j.at("results").at(0);
  EXPECT_EQ(r.at("id"), "p1");
  EXPECT_EQ(r.at("status"), "ok");
  EXPECT_EQ(r.at("method"), "pan-tilt-closed-form");
  EXPECT_EQ(r.at("rms_px"), 0.41);
  const auto& f = r.at("frames").at(1);
  for (const char* key : {"id", "fx", "fy", "skew", "cx", "cy", "pan_deg", "tilt_deg", "roll_deg"})
    EXPECT_TRUE(f.contains(key)) << key;
  EXPECT_EQ(f.at("fx"), 1100.25);
  EXPECT_EQ(f.at("stddev").size(), 3u);  // only the free parameters
  EXPECT_EQ(f.at("stddev").at("fx"), 12.5);
  EXPECT_FALSE(f.at("stddev").contains("fy"));
  EXPECT_TRUE(r.at("unobservable").is_array());
  EXPECT_EQ(r.at("distortion").at("model"), "piecewise");
  EXPECT_EQ(r.at("termination"), "CONVERGENCE: function tolerance reached");
  const auto& e = j.at("results").at(1);
  EXPECT_EQ(e.at("status"), "error");
  EXPECT_THAT(e.at("error").get<std::string>(), HasSubstr("too few points"));
  EXPECT_FALSE(e.contains("frames"));
}

TEST(ResultsFileTest, UnobservableParametersAreNullNotNumbers) {
  ResultsFile file = Sample();
  file.results[0].unobservable = {"rotation", "focal", "principal_point"};
  const auto j = nlohmann::json::parse(ResultsToJson(file));
  const auto& r = j.at("results").at(0);
  // Written in the documented order, whatever order the solver listed them in.
  EXPECT_EQ(r.at("unobservable"), nlohmann::json({"focal", "principal_point", "rotation"}));
  const auto& f = r.at("frames").at(1);
  EXPECT_TRUE(f.at("fx").is_null());
  EXPECT_TRUE(f.at("fy").is_null());
  EXPECT_TRUE(f.at("cx").is_null());
  EXPECT_TRUE(f.at("pan_deg").is_null());
  EXPECT_EQ(f.at("skew"), 0);
  EXPECT_EQ(f.at("focal_ratio"), 1.1);  // the ratio stays
}

TEST(ResultsFileTest, RoundTrip) {
  const ResultsFile a = Sample();
  auto b = ParseResults(ResultsToJson(a));
  ASSERT_TRUE(b.has_value()) << b.error().ToString();
  ASSERT_EQ(b->results.size(), 2u);
  const ProblemResult& r = b->results[0];
  EXPECT_TRUE(r.ok);
  EXPECT_EQ(r.method, a.results[0].method);
  EXPECT_EQ(r.rms_px, 0.41);
  ASSERT_EQ(r.frames.size(), 2u);
  EXPECT_EQ(r.frames[1].intrinsics.fx, 1100.25);
  EXPECT_EQ(r.frames[1].angles.roll_deg, 1.0 / 3.0);
  EXPECT_EQ(r.frames[1].focal_ratio, 1.1);
  ASSERT_TRUE(r.frames[1].stddev.has_value());
  EXPECT_EQ(r.frames[1].stddev->cy, 0.5);
  EXPECT_FALSE(r.frames[1].stddev->fy.has_value());
  ASSERT_TRUE(r.distortion.has_value());
  EXPECT_EQ(r.distortion->model, DistortionModel::kPiecewise);
  EXPECT_EQ(r.distortion->coeffs[2], 0.97);
  EXPECT_EQ(r.distortion->r2, 0.75);
  EXPECT_EQ(r.termination, a.results[0].termination);
  EXPECT_THAT(r.warnings, ElementsAre("priors outvoted"));
  EXPECT_FALSE(b->results[1].ok);
  EXPECT_EQ(b->results[1].error, a.results[1].error);
}

TEST(ResultsFileTest, RejectsUnknownUnobservableNameAndNewerSchema) {
  auto a = ParseResults(R"({"schema_version": 1, "results": [{"id": "p", "status": "ok", "method": "m",
      "rms_px": 0, "frames": [], "unobservable": ["zoom"]}]})");
  ASSERT_FALSE(a.has_value());
  EXPECT_THAT(a.error().message, HasSubstr(R"(results[0] "p": unobservable[0]: unknown name "zoom")"));
  auto b = ParseResults(R"({"schema_version": 99, "results": []})");
  ASSERT_FALSE(b.has_value());
  EXPECT_THAT(b.error().message, HasSubstr("schema_version"));
}

TEST(ResultsFileTest, EveryUnobservableNameIsKnown) {
  for (const char* n : {"focal", "fx", "fy", "skew", "principal_point", "distortion", "rotation"})
    EXPECT_TRUE(IsUnobservableName(n)) << n;
  EXPECT_FALSE(IsUnobservableName("ratio"));
}

}  // namespace
}  // namespace ptzcal::calib::io
