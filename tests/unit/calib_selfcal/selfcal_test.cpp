#include "calib/selfcal/selfcal.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "calib/core/rotation.h"
#include "calib/geometry/hartley_experiment.h"
#include "calib/selfcal/synthetic_problem.h"
#include "tests/support/eigen_matchers.h"

namespace ptzcal::calib::selfcal {
namespace {

using ::testing::Contains;
using ::testing::HasSubstr;
using ::testing::Not;
using ptzcal::testing::EigenNear;

SyntheticProblem Make(const SyntheticProblemOptions& o) {
  auto p = MakeSyntheticProblem(o);
  if (!p) {
    ADD_FAILURE() << p.error().ToString();
    return {};
  }
  return *p;
}

io::ProblemResult Solve(const io::MatchProblem& p, Method m) {
  Options o;
  o.method = m;
  return SolveProblem(p, o);
}

// Every parameter the result observes equals the truth: intrinsics to `rel` relative (absolute
// `rel` x f for those whose true value is zero), orientations to `rel` (rad, matrix entries).
void ExpectRecovers(const io::ProblemResult& r, const io::ProblemResult& truth, double rel) {
  ASSERT_TRUE(r.ok) << r.error;
  ASSERT_EQ(r.frames.size(), truth.frames.size());
  for (size_t k = 0; k < r.frames.size(); ++k) {
    SCOPED_TRACE("frame " + truth.frames[k].id + " method " + r.method);
    const Intrinsics& a = r.frames[k].intrinsics;
    const Intrinsics& t = truth.frames[k].intrinsics;
    const double f = t.fx;
    EXPECT_NEAR(a.fx, t.fx, rel * f);
    EXPECT_NEAR(a.fy, t.fy, rel * f);
    EXPECT_NEAR(a.skew, t.skew, rel * f);
    EXPECT_NEAR(a.cx, t.cx, rel * f);
    EXPECT_NEAR(a.cy, t.cy, rel * f);
    EXPECT_NEAR(r.frames[k].focal_ratio, truth.frames[k].focal_ratio, rel);
    EXPECT_THAT(OrientationFromPanTiltRollDeg(r.frames[k].angles),
                EigenNear(OrientationFromPanTiltRollDeg(truth.frames[k].angles), rel));
  }
  EXPECT_LT(r.rms_px, 1e-6);
  EXPECT_TRUE(r.unobservable.empty());
}

SyntheticProblemOptions NoiseFree() {
  SyntheticProblemOptions o;
  o.noise_px = 0.0;
  return o;
}

// Kim-Hong's model: square pixels, principal point at the centre, eq 11 composition, varying zoom.
class KimHongMethodsTest : public ::testing::TestWithParam<Method> {};

TEST_P(KimHongMethodsTest, NoiseFreeRecoversTruth) {
  for (uint64_t seed = 1; seed <= 8; ++seed) {
    SyntheticProblemOptions o = NoiseFree();
    o.seed = seed;
    o.composition = Composition::kKimHong;
    o.num_frames = 2 + static_cast<int>(seed % 3);
    o.focal_px = 300.0 + 350.0 * static_cast<double>(seed);
    o.max_angle_deg = 2.0 + 3.0 * static_cast<double>(seed % 4);
    const SyntheticProblem s = Make(o);
    ExpectRecovers(Solve(s.problem, GetParam()), s.truth, 1e-9);
  }
}

std::vector<Method> KimHongMethods() {
  return {Method::kPanTiltClosedForm, Method::kVaryingFocalLinear, Method::kAuto};
}

INSTANTIATE_TEST_SUITE_P(Methods, KimHongMethodsTest, ::testing::ValuesIn(KimHongMethods()),
                         [](const auto& info) {
                           std::string n(ToString(info.param));
                           std::erase(n, '-');
                           return n;
                         });

TEST(SelfcalTest, PanTiltRefinedRecoversAPhysicalHeadExactly) {
  if (!IsAvailable(Method::kPanTiltRefined)) GTEST_SKIP() << "pan-tilt-refined not built";
  // The refinement models the physical head; the closed form it starts from (eq 11) does not, so
  // only the refinement can be exact here, at angles where the two compositions differ clearly.
  for (uint64_t seed = 1; seed <= 4; ++seed) {
    SyntheticProblemOptions o = NoiseFree();
    o.seed = seed;
    o.composition = Composition::kPhysical;
    o.max_angle_deg = 8.0;
    o.focal_px = 500.0 + 250.0 * static_cast<double>(seed);
    const SyntheticProblem s = Make(o);
    const io::ProblemResult cf = Solve(s.problem, Method::kPanTiltClosedForm);
    ASSERT_TRUE(cf.ok) << cf.error;
    EXPECT_GT(cf.rms_px, 1e-3);  // the closed form's model error is visible
    ExpectRecovers(Solve(s.problem, Method::kPanTiltRefined), s.truth, 1e-9);
  }
}

TEST(SelfcalTest, RotatingLinearRecoversAGeneralConstantK) {
  for (uint64_t seed = 1; seed <= 6; ++seed) {
    SyntheticProblemOptions o = NoiseFree();
    o.seed = seed;
    o.zoom_step = 0.0;
    o.num_frames = 3 + static_cast<int>(seed % 3);
    o.max_angle_deg = 10.0;
    o.principal_offset_px = {30.0, -20.0};
    o.skew = 3.0;
    o.aspect = 1.04;
    const SyntheticProblem s = Make(o);
    ExpectRecovers(Solve(s.problem, Method::kRotatingLinear), s.truth, 1e-9);
  }
}

TEST(SelfcalTest, TwoViewMethodsRecoverTheirModel) {
  SyntheticProblemOptions o = NoiseFree();
  o.zoom_step = 0.0;
  o.num_frames = 2;
  o.principal_offset_px = {25.0, 15.0};
  o.angles = {{6.0, 4.0, 0.0}};
  o.aspect = 1.05;  // zero skew, fx != fy
  const SyntheticProblem zero_skew = Make(o);
  ExpectRecovers(Solve(zero_skew.problem, Method::kTwoViewZeroSkew), zero_skew.truth, 1e-9);
  o.aspect = 1.0;
  const SyntheticProblem square = Make(o);
  ExpectRecovers(Solve(square.problem, Method::kTwoViewSquarePixels), square.truth, 1e-9);
}

TEST(SelfcalTest, BundleRecoversPhysicalHeadExactly) {
  if (!IsAvailable(Method::kRotatingBundle)) GTEST_SKIP() << "rotating-bundle not built";
  // The physical composition is not Kim-Hong's: the closed form is only a start here, and the
  // bundle must reach the truth (1e-8 relative).
  SyntheticProblemOptions o = NoiseFree();
  o.composition = Composition::kPhysical;
  o.max_angle_deg = 20.0;
  o.points_per_view = 60;
  const SyntheticProblem s = Make(o);
  const io::ProblemResult r = Solve(s.problem, Method::kRotatingBundle);
  ExpectRecovers(r, s.truth, 1e-8);
  EXPECT_EQ(r.method, "rotating-bundle");
  EXPECT_TRUE(r.termination.has_value());
}

TEST(SelfcalTest, RefinementsReportStddevAndTermination) {
  SyntheticProblemOptions o;
  o.noise_px = 0.5;
  o.seed = 11;
  o.max_angle_deg = 8.0;
  const SyntheticProblem s = Make(o);
  for (Method m : {Method::kPanTiltRefined, Method::kRotatingBundle}) {
    if (!IsAvailable(m)) continue;
    SCOPED_TRACE(std::string(ToString(m)));
    const io::ProblemResult r = Solve(s.problem, m);
    ASSERT_TRUE(r.ok) << r.error;
    EXPECT_EQ(r.method, ToString(m));
    ASSERT_TRUE(r.termination.has_value());
    ASSERT_TRUE(r.frames[0].stddev.has_value());
    ASSERT_TRUE(r.frames[0].stddev->fx.has_value());
    // A real standard deviation: positive, and far below f at 0.5 px.
    EXPECT_GT(*r.frames[0].stddev->fx, 0.0);
    EXPECT_LT(*r.frames[0].stddev->fx, 100.0);
    // The truth lies within 5 reported standard deviations.
    EXPECT_NEAR(r.frames[0].intrinsics.fx, 1000.0, 5.0 * *r.frames[0].stddev->fx);
  }
}

TEST(SelfcalTest, BundlePriorsOutvotedByTheImagesAreReported) {
  if (!IsAvailable(Method::kRotatingBundle)) GTEST_SKIP() << "rotating-bundle not built";
  SyntheticProblemOptions o;
  o.noise_px = 0.3;
  o.seed = 5;
  o.max_angle_deg = 8.0;
  SyntheticProblem s = Make(o);
  Options opts;
  opts.method = Method::kRotatingBundle;
  opts.prior_sigma_deg = 0.1;
  const io::ProblemResult agree = SolveProblem(s.problem, opts);
  ASSERT_TRUE(agree.ok) << agree.error;
  EXPECT_THAT(agree.warnings, Not(Contains(HasSubstr("outvoted"))));
  *s.problem.frames[2].pan_deg += 15.0;  // an encoder gone wrong on one frame
  const io::ProblemResult r = SolveProblem(s.problem, opts);
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_THAT(r.warnings, Contains(HasSubstr("outvoted")));
  // Frames without angles still work with priors asked for.
  for (io::MatchFrame& f : s.problem.frames) f.pan_deg = f.tilt_deg = std::nullopt;
  EXPECT_TRUE(SolveProblem(s.problem, opts).ok);
}

TEST(SelfcalTest, FramePairedSeveralTimesGetsOneEstimateAndChainedFramesWork) {
  SyntheticProblemOptions o = NoiseFree();
  o.composition = Composition::kKimHong;
  o.num_frames = 3;
  o.angles = {{3.0, 2.0, 0.0}, {5.0, -1.0, 0.0}};
  SyntheticProblem s = Make(o);
  io::MatchProblem& p = s.problem;
  // Split f0-f1 into two pairs, one of them written the other way round; replace f0-f2 by f1-f2.
  std::vector<Eigen::Vector4d> a = p.pairs[0].points, first(a.begin(), a.begin() + a.size() / 2),
                               second;
  for (size_t i = a.size() / 2; i < a.size(); ++i) second.emplace_back(a[i][2], a[i][3], a[i][0], a[i][1]);
  // f1-f2 rows from the truth's homographies: carry f0-f2 points into f1.
  const auto h_from_ref = [&](int k) {
    const io::FrameResult& f = s.truth.frames[k];
    return Eigen::Matrix3d(f.intrinsics.K() * OrientationFromPanTiltRollDeg(f.angles).transpose() *
                           s.truth.frames[0].intrinsics.K().inverse());
  };
  const Eigen::Matrix3d h1 = h_from_ref(1);
  std::vector<Eigen::Vector4d> f1_f2;
  for (const Eigen::Vector4d& x : p.pairs[1].points) {
    const Eigen::Vector2d x1 = (h1 * Eigen::Vector3d(x[0], x[1], 1.0)).hnormalized();
    f1_f2.emplace_back(x1.x(), x1.y(), x[2], x[3]);
  }
  p.pairs = {{"f0", "f1", first}, {"f1", "f0", second}, {"f1", "f2", f1_f2}};
  const io::ProblemResult r = Solve(p, Method::kPanTiltClosedForm);
  ExpectRecovers(r, s.truth, 1e-9);
  EXPECT_EQ(r.frames.size(), 3u);
}

TEST(SelfcalTest, IdenticalFramesGiveTheRatioWithFocalUnobservable) {
  for (double zoom : {0.0, 0.1}) {
    for (double noise : {0.0, 0.5}) {
      SCOPED_TRACE("zoom step " + std::to_string(zoom) + " noise " + std::to_string(noise));
      SyntheticProblemOptions o;
      o.num_frames = 2;
      o.angles = {{0.0, 0.0, 0.0}};
      o.zoom_step = zoom;
      o.noise_px = noise;
      o.seed = 7;
      const SyntheticProblem s = Make(o);
      std::vector<Method> methods = {Method::kPanTiltClosedForm, Method::kAuto};
      if (IsAvailable(Method::kRotatingBundle)) methods.push_back(Method::kRotatingBundle);
      for (Method m : methods) {
        SCOPED_TRACE(std::string(ToString(m)));
        const io::ProblemResult r = Solve(s.problem, m);
        ASSERT_TRUE(r.ok) << r.error;
        EXPECT_THAT(r.unobservable, Contains("focal"));
        ASSERT_EQ(r.frames.size(), 2u);
        // Noise-free to machine precision; at 0.5 px on ~100 points the ratio is good to ~1e-3.
        EXPECT_NEAR(r.frames[1].focal_ratio, 1.0 + zoom, noise == 0.0 ? 1e-9 : 2e-3);
        const auto j = nlohmann::json::parse(io::ResultsToJson({io::kResultsSchemaVersion, {r}}));
        EXPECT_TRUE(j["results"][0]["frames"][1]["fx"].is_null());
        EXPECT_TRUE(std::isfinite(r.rms_px));
      }
    }
  }
}

TEST(SelfcalTest, IdenticalFramesAreAnErrorForMethodsThatNeedRotation) {
  SyntheticProblemOptions o = NoiseFree();
  o.num_frames = 2;
  o.angles = {{0.0, 0.0, 0.0}};
  o.zoom_step = 0.0;
  const SyntheticProblem s = Make(o);
  for (Method m : {Method::kTwoViewZeroSkew, Method::kTwoViewSquarePixels}) {
    const io::ProblemResult r = Solve(s.problem, m);
    EXPECT_FALSE(r.ok);
    EXPECT_THAT(r.error, HasSubstr("degenerate motion"));
  }
}

TEST(SelfcalTest, RotationAboutXAloneLeavesFxUnobservableForTwoViewZeroSkew) {
  SyntheticProblemOptions o = NoiseFree();
  o.num_frames = 2;
  o.zoom_step = 0.0;
  o.angles = {{0.0, 8.0, 0.0}};  // tilt only: a rotation about the camera x axis
  const SyntheticProblem s = Make(o);
  const io::ProblemResult r = Solve(s.problem, Method::kTwoViewZeroSkew);
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_THAT(r.unobservable, Contains("fx"));
  EXPECT_THAT(r.unobservable, Not(Contains("fy")));
  EXPECT_NEAR(r.frames[0].intrinsics.fy, 1000.0, 1e-6);
  const auto j = nlohmann::json::parse(io::ResultsToJson({io::kResultsSchemaVersion, {r}}));
  EXPECT_TRUE(j["results"][0]["frames"][0]["fx"].is_null());
  EXPECT_FALSE(j["results"][0]["frames"][0]["fy"].is_null());
}

TEST(SelfcalTest, ThreePointsIsAnErrorAndOtherProblemsAreStillSolved) {
  SyntheticProblemOptions o = NoiseFree();
  o.composition = Composition::kKimHong;
  SyntheticProblem good = Make(o);
  SyntheticProblem bad = Make(o);
  bad.problem.id = "three";
  bad.problem.frames.resize(2);
  bad.problem.pairs.resize(1);
  bad.problem.pairs[0].points.resize(3);
  io::MatchesFile file;
  file.problems = {bad.problem, good.problem};
  for (Method m : {Method::kAuto, Method::kPanTiltClosedForm, Method::kTwoViewZeroSkew}) {
    Options opts;
    opts.method = m;
    const io::ResultsFile results = SolveAll(file, opts);
    ASSERT_EQ(results.results.size(), 2u);
    EXPECT_FALSE(results.results[0].ok);
    EXPECT_EQ(results.results[0].id, "three");
    EXPECT_THAT(results.results[0].error, HasSubstr("too few points"));
    EXPECT_THAT(results.results[0].error, HasSubstr("\"f1\""));
    if (m != Method::kTwoViewZeroSkew) {
      ExpectRecovers(results.results[1], good.truth, 1e-9);
    } else {
      EXPECT_FALSE(results.results[1].ok);  // 3 frames: the two-view methods refuse
      EXPECT_THAT(results.results[1].error, HasSubstr("exactly 2 frames"));
    }
  }
}

// With noise, rotating-linear is the weighted form over the file's pairs: the same K as the
// library's CalibrateRotatingWeighted on the same matches (Hartley Table 3 configuration), and a
// different one from Hartley's unweighted equations on the chained transforms.
TEST(SelfcalTest, RotatingLinearWeighsEveryPairByItsCovariance) {
  namespace hx = hartley_experiment;
  const hx::Configuration config = hx::MakeMultiView({}, 2);
  io::MatchProblem p;
  p.id = "table3";
  p.image_size = hx::kImageSize;
  for (const auto& v : config.views) p.frames.push_back({v.id, {}, {}});
  for (const auto& m : config.Matches(1.0)) {
    ASSERT_GE(m.points.size(), 8u);
    p.pairs.push_back({config.views[m.image_a].id, config.views[m.image_b].id, m.points});
  }
  ASSERT_EQ(p.pairs.size(), 3u);
  const io::ProblemResult r = Solve(p, Method::kRotatingLinear);
  ASSERT_TRUE(r.ok) << r.error;
  auto weighted = hx::RunRotatingWeighted(config, 1.0);
  auto section6 = hx::RunRotatingLinear(config, 1.0);
  ASSERT_TRUE(weighted && section6);
  EXPECT_NEAR(r.frames[0].intrinsics.fx, weighted->intrinsics.fx, 1e-9 * weighted->intrinsics.fx);
  EXPECT_NEAR(r.frames[0].intrinsics.cy, weighted->intrinsics.cy, 1e-9 * weighted->intrinsics.fx);
  EXPECT_GT(std::abs(weighted->intrinsics.fx - section6->intrinsics.fx), 1e-3);
}

TEST(SelfcalTest, RotatingLinearNeedsThreeFrames) {
  SyntheticProblemOptions o = NoiseFree();
  o.num_frames = 2;
  const io::ProblemResult r = Solve(Make(o).problem, Method::kRotatingLinear);
  EXPECT_FALSE(r.ok);
  EXPECT_THAT(r.error, HasSubstr("3 frames"));
}

TEST(SelfcalTest, TransferRmsIsTheRmsDistanceInBothDirections) {
  // Two identical cameras without rotation: the implied homography is the identity, so moving one
  // match by (3, 4) px gives errors of 5 px one way and 5 px back, and nothing elsewhere.
  io::MatchProblem p;
  p.id = "rms";
  p.image_size = {640, 480};
  p.frames = {{"a", {}, {}}, {"b", {}, {}}};
  std::vector<Eigen::Vector4d> pts;
  for (int i = 0; i < 16; ++i) pts.emplace_back(10.0 * i, 7.0 * i + 3.0, 10.0 * i, 7.0 * i + 3.0);
  pts[5] += Eigen::Vector4d(0, 0, 3, 4);
  p.pairs = {{"a", "b", pts}};
  io::ProblemResult r;
  r.ok = true;
  for (const char* id : {"a", "b"}) r.frames.push_back({id, {800, 800, 0, 320, 240}, {}, 1.0, {}, {}});
  auto rms = ResultTransferRms(p, r);
  ASSERT_TRUE(rms.has_value());
  EXPECT_NEAR(*rms, std::sqrt(2.0 * 25.0 / 32.0), 1e-12);
  r.frames.pop_back();
  EXPECT_FALSE(ResultTransferRms(p, r).has_value());
}

TEST(SelfcalTest, HardwareAnglesThatDisagreeAreReported) {
  SyntheticProblemOptions o = NoiseFree();
  o.composition = Composition::kKimHong;
  SyntheticProblem s = Make(o);
  const io::ProblemResult clean = Solve(s.problem, Method::kPanTiltClosedForm);
  EXPECT_TRUE(clean.warnings.empty());
  *s.problem.frames[1].pan_deg += 10.0;
  const io::ProblemResult r = Solve(s.problem, Method::kPanTiltClosedForm);
  ASSERT_TRUE(r.ok);
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_THAT(r.warnings[0], HasSubstr("frame \"f1\": hardware pan_deg"));
}

TEST(SelfcalTest, NoisyAutoIsUnbiasedWithinItsSpread) {
  // 0.5 px noise, 12 seeds: the mean reference focal length lies within 4 standard errors of the
  // truth (a bias test that a wrong centring, direction or combination of f0 would fail by far).
  const int kRuns = 12;
  std::vector<double> f0;
  for (int seed = 1; seed <= kRuns; ++seed) {
    SyntheticProblemOptions o;
    o.seed = static_cast<uint64_t>(seed);
    o.noise_px = 0.5;
    o.max_angle_deg = 8.0;
    const SyntheticProblem s = Make(o);
    const io::ProblemResult r = Solve(s.problem, Method::kAuto);
    ASSERT_TRUE(r.ok) << r.error;
    f0.push_back(r.frames[0].intrinsics.fx);
    EXPECT_GT(r.rms_px, 0.3);  // the noise shows in the residual
    EXPECT_LT(r.rms_px, 2.0);
  }
  double mean = 0.0, var = 0.0;
  for (double f : f0) mean += f / kRuns;
  for (double f : f0) var += (f - mean) * (f - mean) / (kRuns - 1);
  const double se = std::sqrt(var / kRuns);
  EXPECT_LT(std::abs(mean - 1000.0), 4.0 * se + 1e-9) << "mean " << mean << " se " << se;
  EXPECT_LT(std::sqrt(var), 50.0);  // a working estimator, not a random number
}

TEST(SelfcalTest, ParsesMethodsFixListsAndLosses) {
  for (Method m : AvailableMethods()) EXPECT_EQ(ParseMethod(ToString(m)), m);
  EXPECT_FALSE(ParseMethod("pan-tilt").has_value());
  auto f = ParseFixList("skew,principal-point");
  ASSERT_TRUE(f.has_value());
  EXPECT_TRUE(f->skew);
  EXPECT_TRUE(f->principal_point);
  EXPECT_FALSE(f->focal);
  auto none = ParseFixList("none");
  ASSERT_TRUE(none.has_value());
  EXPECT_FALSE(none->skew);
  auto bad = ParseFixList("skew,zoom");
  ASSERT_FALSE(bad.has_value());
  EXPECT_THAT(bad.error().message, HasSubstr("'zoom'"));
  auto h = ParseLoss("huber:2.5");
  ASSERT_TRUE(h.has_value());
  EXPECT_EQ(h->first, Loss::kHuber);
  EXPECT_EQ(h->second, 2.5);
  EXPECT_FALSE(ParseLoss("huber:-1").has_value());
  EXPECT_FALSE(ParseLoss("huber:abc").has_value());
  EXPECT_FALSE(ParseLoss("l1").has_value());
}

}  // namespace
}  // namespace ptzcal::calib::selfcal

namespace ptzcal::calib::selfcal {
namespace {

// Frames no pair links to the reference are left out by name, with the reason, and the rest is
// solved: every input frame is in `frames` or in `left_out`, and a warning names each.
TEST(SelfcalHonestResults, FramesThatCannotBeLinkedAreLeftOutByName) {
  SyntheticProblemOptions o;
  o.num_frames = 4;
  o.noise_px = 0.3;
  o.seed = 12;
  SyntheticProblem s = Make(o);
  io::MatchProblem p = s.problem;
  // Two frames matched only with each other: an island the chain cannot reach.
  p.frames.push_back({"island_a", std::nullopt, std::nullopt});
  p.frames.push_back({"island_b", std::nullopt, std::nullopt});
  io::MatchPair island{"island_a", "island_b", {}};
  for (int i = 0; i < 20; ++i) island.points.emplace_back(10.0 + 25 * i, 30.0 + 11 * i, 14.0 + 25 * i, 29.0 + 11 * i);
  p.pairs.push_back(island);
  Options opts;
  opts.method = Method::kAuto;
  const io::ProblemResult r = SolveProblem(p, opts);
  ASSERT_TRUE(r.ok) << r.error;
  ASSERT_EQ(r.frames.size(), 4u);
  ASSERT_EQ(r.left_out.size(), 2u);
  EXPECT_EQ(r.left_out[0].id, "island_a");
  EXPECT_EQ(r.left_out[1].id, "island_b");
  for (const io::LeftOutFrame& l : r.left_out) {
    EXPECT_THAT(l.reason, HasSubstr("cannot be linked to the reference"));
    EXPECT_THAT(r.warnings, Contains(HasSubstr("\"" + l.id + "\" left out")));
  }
  // Still right on the frames it kept.
  EXPECT_NEAR(r.frames[0].intrinsics.fx, s.truth.frames[0].intrinsics.fx, 0.01 * s.truth.frames[0].intrinsics.fx);
  const nlohmann::json j = nlohmann::json::parse(io::ResultsToJson({1, {r}}));
  ASSERT_EQ(j["results"][0]["left_out"].size(), 2u);
  EXPECT_EQ(j["results"][0]["left_out"][1]["id"], "island_b");
  EXPECT_EQ(j["results"][0]["status"], "ok");
}

// A bundle stopped by its iteration limit says so: status not-converged, the solver's message.
TEST(SelfcalHonestResults, IterationLimitGivesNotConverged) {
  SyntheticProblemOptions o;
  o.num_frames = 5;
  o.noise_px = 0.5;
  o.seed = 4;
  const SyntheticProblem s = Make(o);
  Options opts;
  opts.method = Method::kRotatingBundle;
  opts.distortion = DistortionModel::kPoly;
  opts.max_iterations = 1;
  const io::ProblemResult r = SolveProblem(s.problem, opts);
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.Status(), "not-converged");
  ASSERT_TRUE(r.termination.has_value());
  EXPECT_THAT(*r.termination, HasSubstr("NO_CONVERGENCE"));
  EXPECT_FALSE(ExportFrame(r, r.frames[0].id, "c", s.problem.image_size, nullptr).has_value());
  opts.max_iterations = 100;
  const io::ProblemResult converged = SolveProblem(s.problem, opts);
  EXPECT_TRUE(converged.converged) << converged.termination.value_or("");
  EXPECT_EQ(converged.Status(), "ok");
}

// An unobservable parameter is null in JSON and never exported as a number: a camera matrix
// without its focal length is refused; a distortion that could not be estimated is exported as
// the model's identity with a warning in the file.
TEST(SelfcalHonestResults, UnobservableParametersAreNullAndNeverExportedAsNumbers) {
  io::ProblemResult r;
  r.id = "p";
  r.ok = true;
  r.method = "rotating-bundle";
  io::FrameResult f;
  f.id = "f0";
  f.intrinsics = Intrinsics::SquarePixels(900.0, 321.0, 242.0);
  r.frames = {f};
  r.distortion = Distortion::Identity(DistortionModel::kPoly);
  r.distortion->coeffs = {0.31, -0.2, 0.0};  // what a solver stopped at, not an estimate
  r.unobservable = {"distortion"};
  const nlohmann::json j = nlohmann::json::parse(io::ResultsToJson({1, {r}}));
  EXPECT_TRUE(j["results"][0]["distortion"]["coefficients"][0].is_null());
  EXPECT_TRUE(j["results"][0]["distortion"]["coefficients"][1].is_null());
  std::vector<std::string> warnings;
  auto e = ExportFrame(r, "f0", "p/f0", {640, 480}, &warnings);
  ASSERT_TRUE(e.has_value()) << e.error().message;
  EXPECT_EQ(e->distortion.coeffs[0], 0.0);
  EXPECT_EQ(e->distortion.coeffs[1], 0.0);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_THAT(warnings[0], HasSubstr("distortion is unobservable"));
  const std::string yaml = io::ToOpenCvYaml(*e);
  EXPECT_THAT(yaml, HasSubstr("# warning: the distortion is unobservable"));
  EXPECT_THAT(yaml, Not(HasSubstr("0.31")));
  r.unobservable = {"focal"};
  auto refused = ExportFrame(r, "f0", "p/f0", {640, 480}, nullptr);
  ASSERT_FALSE(refused.has_value());
  EXPECT_THAT(refused.error().message, HasSubstr("focal is unobservable"));
  const nlohmann::json jf = nlohmann::json::parse(io::ResultsToJson({1, {r}}));
  EXPECT_TRUE(jf["results"][0]["frames"][0]["fx"].is_null());
}

// A preliminary solve (the image path's first, whose solution only places the frames for the
// refinement of the matches): no covariance, every track handed on, and of many tracks only a
// subset solved, still placing the frames exactly on exact data.
// Constant zoom, the image path's model: auto, poly distortion, square pixels.
SyntheticProblemOptions ConstantZoom(double noise_px, int frames, double max_angle_deg, int points_per_view) {
  SyntheticProblemOptions o;
  o.noise_px = noise_px;
  o.num_frames = frames;
  o.zoom_step = 0.0;
  o.max_angle_deg = max_angle_deg;
  o.points_per_view = points_per_view;
  return o;
}
Options ImageModel() {
  Options o;
  o.method = Method::kAuto;
  o.distortion = DistortionModel::kPoly;
  o.square_pixels = true;
  return o;
}

TEST(SelfcalTest, PreliminarySolveSolvesASubsetOfManyTracksAndHandsOnAll) {
  if (!IsAvailable(Method::kRotatingBundle)) GTEST_SKIP() << "rotating-bundle not built";
  const SyntheticProblem s = Make(ConstantZoom(0.0, 5, 6.0, 1000));
  const Options full = ImageModel();
  Options preliminary = full;
  preliminary.preliminary = true;
  const Solution a = selfcal::Solve(s.problem, full);
  const Solution b = selfcal::Solve(s.problem, preliminary);
  ASSERT_TRUE(a.result.ok && b.result.ok) << a.result.error << b.result.error;
  ASSERT_TRUE(a.bundle && b.bundle);
  // Every track handed on, the same ones...
  ASSERT_EQ(b.observations.size(), a.observations.size());
  for (size_t i = 0; i < a.observations.size(); ++i) {
    EXPECT_EQ(b.observations[i].frame, a.observations[i].frame);
    EXPECT_EQ(b.observations[i].point, a.observations[i].point);
  }
  // ...of which the bundle solved fewer than half (about 800 of the tracks here).
  EXPECT_GT(a.bundle->rays.size(), 1600u);
  EXPECT_LT(2 * b.bundle->rays.size(), a.bundle->rays.size());
  // No covariance, and the frames placed as exactly as by the full solve.
  EXPECT_FALSE(b.result.frames[0].stddev.has_value());
  EXPECT_TRUE(a.result.frames[0].stddev.has_value());
  ExpectRecovers(b.result, s.truth, 1e-7);
}

// A bundle start from an earlier solve of the same frames is taken (the bundle needs fewer
// iterations from it) and ends where a cold solve ends; a start of other frames is ignored.
TEST(SelfcalTest, BundleStartIsTakenOnlyWhenItFitsAndChangesNothingButTheStart) {
  if (!IsAvailable(Method::kRotatingBundle)) GTEST_SKIP() << "rotating-bundle not built";
  SyntheticProblemOptions o = ConstantZoom(0.3, 4, 8.0, 200);
  o.seed = 5;
  const SyntheticProblem s = Make(o);
  Options cold = ImageModel();
  cold.function_tolerance = 1e-12;
  cold.parameter_tolerance = 1e-12;
  const Solution first = selfcal::Solve(s.problem, cold);
  ASSERT_TRUE(first.result.ok && first.bundle) << first.result.error;
  const std::optional<BundleStart> start = BundleStartOf(first);
  ASSERT_TRUE(start.has_value());
  ASSERT_EQ(start->frame_ids.size(), s.problem.frames.size());

  Options warm = cold;
  warm.bundle_start = start;
  const Solution again = selfcal::Solve(s.problem, warm);
  ASSERT_TRUE(again.result.ok && again.bundle) << again.result.error;
  EXPECT_LT(again.bundle->iterations, first.bundle->iterations);
  ASSERT_TRUE(first.result.frames[0].stddev && first.result.frames[0].stddev->fx);
  const double sd = *first.result.frames[0].stddev->fx;
  EXPECT_NEAR(again.result.frames[0].intrinsics.fx, first.result.frames[0].intrinsics.fx, 1e-4 * sd);
  EXPECT_NEAR(again.result.frames[0].intrinsics.cx, first.result.frames[0].intrinsics.cx, 1e-3);

  // Another set of frames (a renamed one): the start does not fit and the solve is the cold one.
  Options other = cold;
  other.bundle_start = start;
  other.bundle_start->frame_ids[1] = "not-a-frame";
  other.bundle_start->intrinsics[0].fx *= 3.0;
  const Solution ignored = selfcal::Solve(s.problem, other);
  ASSERT_TRUE(ignored.result.ok && ignored.bundle) << ignored.result.error;
  EXPECT_EQ(ignored.bundle->iterations, first.bundle->iterations);
  // The same solve, to rounding (Ceres sums in block-address order).
  EXPECT_NEAR(ignored.result.frames[0].intrinsics.fx, first.result.frames[0].intrinsics.fx, 1e-9 * 1000.0);
}

}  // namespace
}  // namespace ptzcal::calib::selfcal
