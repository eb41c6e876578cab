// End-to-end tests of `ptzcal selfcal` and `ptzcal synth`: the real binary, run as a child process
// with a bounded wait, its exit code and outputs checked.
#include <fcntl.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "calib/imagecal/synthetic_sets.h"
#include "daemon/ptzcald/frame_solver.h"
#include "daemon/ptzcald/vision_features.h"
#include "daemon/ptzcald/zoom_bootstrap.h"
#include "drivers/common/image_cv.h"

namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using nlohmann::json;

struct RunResult {
  int exit_code = -1;  // -1: killed after the timeout
  std::string out, err;
};

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

class CliSelfcalTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string tmpl = (fs::temp_directory_path() / "ptzcal_cli_XXXXXX").string();
    ASSERT_NE(::mkdtemp(tmpl.data()), nullptr);
    dir_ = tmpl;
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Runs ptzcal with args; stdout/stderr go to files. The wait is bounded (30 s, then SIGKILL).
  RunResult Run(const std::vector<std::string>& args) {
    const fs::path out = dir_ / "stdout", err = dir_ / "stderr";
    std::vector<std::string> argv_s = {PTZCAL_EXE};
    argv_s.insert(argv_s.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (std::string& a : argv_s) argv.push_back(a.data());
    argv.push_back(nullptr);
    const pid_t pid = ::fork();
    if (pid == 0) {
      const int o = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      const int e = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      const int n = ::open("/dev/null", O_RDONLY);
      if (o < 0 || e < 0 || n < 0) ::_exit(126);
      ::dup2(o, 1);
      ::dup2(e, 2);
      ::dup2(n, 0);
      ::execv(argv[0], argv.data());
      ::_exit(127);
    }
    RunResult r;
    if (pid < 0) return r;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    int status = 0;
    while (true) {
      const pid_t w = ::waitpid(pid, &status, WNOHANG);
      if (w == pid) break;
      if (std::chrono::steady_clock::now() > deadline) {
        ::kill(pid, SIGKILL);
        ::waitpid(pid, &status, 0);
        ADD_FAILURE() << "ptzcal did not finish within 30 s";
        return r;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    r.out = Slurp(out);
    r.err = Slurp(err);
    return r;
  }

  std::string Write(const std::string& name, const std::string& text) {
    const fs::path p = dir_ / name;
    std::ofstream(p) << text;
    return p.string();
  }

  std::string Path(const std::string& name) const { return (dir_ / name).string(); }

  fs::path dir_;
};

// A two-problem file whose second problem has `bad_value` at pairs[0].points[1][1].
std::string MalformedFile(const std::string& bad_value) {
  return R"({"problems": [
    {"id": "first", "image_size": [100, 100], "frames": [{"id": "a"}, {"id": "b"}],
     "pairs": [{"from": "a", "to": "b", "points": [[1, 2, 3, 4]]}]},
    {"id": "p1", "image_size": [500, 500], "frames": [{"id": "f0"}, {"id": "f1", "pan_deg": 0.5}],
     "pairs": [{"from": "f0", "to": "f1", "points": [[1, 2, 3, 4], [5, )" +
         bad_value + R"(, 7, 8]]}]}]})";
}

TEST_F(CliSelfcalTest, SynthThenSelfcalRecoversTheTruthNoiseFree) {
  const RunResult s = Run({"synth", "--output", Path("m.json"), "--truth", Path("t.json"), "--noise-px", "0",
                           "--composition", "kim-hong", "--frames", "4", "--seed", "3"});
  ASSERT_EQ(s.exit_code, 0) << s.err;
  const RunResult r = Run({"selfcal", "--matches", Path("m.json"), "--method", "pan-tilt-closed-form"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json result = json::parse(r.out);
  const json truth = json::parse(Slurp(Path("t.json")));
  EXPECT_EQ(result.at("schema_version"), 1);
  const json& res = result.at("results").at(0);
  EXPECT_EQ(res.at("status"), "ok");
  EXPECT_EQ(res.at("method"), "pan-tilt-closed-form");
  EXPECT_LT(res.at("rms_px").get<double>(), 1e-6);
  const json& tf = truth.at("results").at(0).at("frames");
  ASSERT_EQ(res.at("frames").size(), 4u);
  for (size_t k = 0; k < 4; ++k) {
    const json& f = res.at("frames").at(k);
    EXPECT_EQ(f.at("id"), tf.at(k).at("id"));
    for (const char* key : {"fx", "fy", "cx", "cy"})
      EXPECT_NEAR(f.at(key).get<double>(), tf.at(k).at(key).get<double>(), 1e-9 * 1000) << key << k;
    for (const char* key : {"pan_deg", "tilt_deg", "roll_deg"})
      EXPECT_NEAR(f.at(key).get<double>(), tf.at(k).at(key).get<double>(), 1e-7) << key << k;
  }
}

TEST_F(CliSelfcalTest, DefaultDemoRunsAndIsClose) {
  // What scripts/demo does: default synth, default selfcal.
  ASSERT_EQ(Run({"synth", "--output", Path("m.json"), "--truth", Path("t.json")}).exit_code, 0);
  const RunResult r = Run({"selfcal", "--matches", Path("m.json")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json res = json::parse(r.out).at("results").at(0);
  EXPECT_EQ(res.at("status"), "ok");
  // 0.5 px noise on 100 points at 5 deg: a few percent on f is the closed form's accuracy.
  EXPECT_NEAR(res.at("frames").at(0).at("fx").get<double>(), 1000.0, 50.0);
  EXPECT_NEAR(res.at("frames").at(1).at("focal_ratio").get<double>(), 1.1, 0.01);
}

TEST_F(CliSelfcalTest, StringWhereANumberBelongsIsExitTwoNamingProblemAndField) {
  const RunResult r = Run({"selfcal", "--matches", Write("bad.json", MalformedFile("\"6\""))});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr(R"(problems[1] "p1": pairs[0].points[1][1]: expected a number, got string)"));
  EXPECT_TRUE(r.out.empty());
}

TEST_F(CliSelfcalTest, NaNWhereANumberBelongsIsExitTwoNamingProblemAndField) {
  const RunResult r = Run({"selfcal", "--matches", Write("nan.json", MalformedFile("NaN"))});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr(R"(problems[1] "p1": pairs[0].points[1][1]: expected a number, got NaN)"));
}

TEST_F(CliSelfcalTest, BadCommandLinesAreExitTwo) {
  const std::string m = Write("m.json", MalformedFile("6"));
  EXPECT_EQ(Run({"selfcal"}).exit_code, 2);
  EXPECT_EQ(Run({"selfcal", "--matches", m, "--method", "magic"}).exit_code, 2);
  EXPECT_EQ(Run({"selfcal", "--matches", m, "--bogus"}).exit_code, 2);
  EXPECT_EQ(Run({"selfcal", "--matches", m, "--format", "xml"}).exit_code, 2);
  EXPECT_EQ(Run({"selfcal", "--matches", Path("missing.json")}).exit_code, 2);
  EXPECT_EQ(Run({"selfcal", "--matches", m, "--method", "pan-tilt-closed-form", "--distortion", "poly"}).exit_code, 2);
  EXPECT_EQ(Run({"selfcal", "--matches", m, "--prior-sigma-deg", "0"}).exit_code, 2);
  EXPECT_EQ(Run({"selfcal", "--matches", m, "--method", "pan-tilt-refined", "--loss", "huber:1"}).exit_code, 2);
  EXPECT_EQ(Run({"selfcal", "--matches", m, "--fix", "zoom"}).exit_code, 2);
  EXPECT_EQ(Run({"selfcal", "--matches", m, "--loss", "huber:-2"}).exit_code, 2);
  EXPECT_EQ(Run({"synth"}).exit_code, 2);
  EXPECT_EQ(Run({"synth", "--output", Path("x.json"), "--frames", "1"}).exit_code, 2);
  EXPECT_EQ(Run({"synth", "--output", Path("x.json"), "--angles", "1:x"}).exit_code, 2);
  const RunResult help = Run({"selfcal", "--help"});
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_THAT(help.out, HasSubstr("--matches FILE"));
  EXPECT_EQ(Run({"synth", "--help"}).exit_code, 0);
}

TEST_F(CliSelfcalTest, AFailedProblemIsReportedAndTheOthersSolvedExitOne) {
  ASSERT_EQ(Run({"synth", "--output", Path("m.json"), "--noise-px", "0", "--id", "good"}).exit_code, 0);
  json file = json::parse(Slurp(Path("m.json")));
  json bad = file["problems"][0];
  bad["id"] = "three-points";
  bad["frames"] = {bad["frames"][0], bad["frames"][1]};
  bad["pairs"] = {bad["pairs"][0]};
  bad["pairs"][0]["points"] = {bad["pairs"][0]["points"][0], bad["pairs"][0]["points"][1],
                               bad["pairs"][0]["points"][2]};
  file["problems"].insert(file["problems"].begin(), bad);
  const RunResult r = Run({"selfcal", "--matches", Write("two.json", file.dump()), "--output", Path("r.json")});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(r.out.empty());  // --output: nothing on stdout
  EXPECT_THAT(r.err, HasSubstr("three-points"));
  const json res = json::parse(Slurp(Path("r.json"))).at("results");
  ASSERT_EQ(res.size(), 2u);
  EXPECT_EQ(res[0].at("status"), "error");
  EXPECT_THAT(res[0].at("error").get<std::string>(), HasSubstr("too few points"));
  EXPECT_EQ(res[1].at("status"), "ok");
  EXPECT_EQ(res[1].at("id"), "good");
}

TEST_F(CliSelfcalTest, OpenCvYamlAndRosCameraInfoOfTheResult) {
  ASSERT_EQ(Run({"synth", "--output", Path("m.json"), "--noise-px", "0", "--composition", "kim-hong"}).exit_code, 0);
  const RunResult j = Run({"selfcal", "--matches", Path("m.json"), "--method", "pan-tilt-closed-form"});
  ASSERT_EQ(j.exit_code, 0) << j.err;
  const json f1 = json::parse(j.out)["results"][0]["frames"][1];
  const RunResult y = Run({"selfcal", "--matches", Path("m.json"), "--method", "pan-tilt-closed-form",
                           "--format", "opencv-yaml", "--frame", "f1", "--output", Path("cam.yml")});
  ASSERT_EQ(y.exit_code, 0) << y.err;
  cv::FileStorage fs(Path("cam.yml"), cv::FileStorage::READ);
  ASSERT_TRUE(fs.isOpened());
  cv::Mat k;
  fs["camera_matrix"] >> k;
  ASSERT_EQ(k.rows, 3);
  EXPECT_EQ(k.at<double>(0, 0), f1["fx"].get<double>());
  EXPECT_EQ(k.at<double>(1, 1), f1["fy"].get<double>());
  // OpenCV puts pixel centres at integers, ptzcal at half-integers.
  EXPECT_DOUBLE_EQ(k.at<double>(0, 2), f1["cx"].get<double>() - 0.5);
  EXPECT_DOUBLE_EQ(k.at<double>(1, 2), f1["cy"].get<double>() - 0.5);
  EXPECT_EQ(static_cast<int>(fs["image_width"]), 640);
  const RunResult ros = Run({"selfcal", "--matches", Path("m.json"), "--method", "pan-tilt-closed-form",
                             "--format", "ros-camera-info"});
  ASSERT_EQ(ros.exit_code, 0) << ros.err;
  EXPECT_THAT(ros.out, HasSubstr("distortion_model: plumb_bob"));
  EXPECT_THAT(ros.out, HasSubstr("camera_name: \"synthetic/f0\""));
  EXPECT_EQ(Run({"selfcal", "--matches", Path("m.json"), "--format", "opencv-yaml", "--frame", "nope"}).exit_code, 2);
}

TEST_F(CliSelfcalTest, PureZoomCannotBeExportedAsACameraMatrix) {
  ASSERT_EQ(Run({"synth", "--output", Path("m.json"), "--noise-px", "0", "--angles", "0:0"}).exit_code, 0);
  const RunResult j = Run({"selfcal", "--matches", Path("m.json")});
  ASSERT_EQ(j.exit_code, 0) << j.err;
  const json res = json::parse(j.out)["results"][0];
  EXPECT_EQ(res["unobservable"], json({"focal"}));
  EXPECT_TRUE(res["frames"][1]["fx"].is_null());
  EXPECT_NEAR(res["frames"][1]["focal_ratio"].get<double>(), 1.1, 1e-9);
  const RunResult y = Run({"selfcal", "--matches", Path("m.json"), "--format", "opencv-yaml"});
  EXPECT_EQ(y.exit_code, 1);
  EXPECT_THAT(y.err, HasSubstr("focal is unobservable"));
}

}  // namespace

namespace {

// Five frames of a rotating camera with the angles a head would report; what matters here is that
// the CLI's and the daemon's code paths are one.
std::vector<ptzcal::calib::ImageFrame> RenderHeadFrames() {
  using namespace ptzcal::calib;
  SyntheticSetOptions so;
  SyntheticZoomSetting s;
  s.intrinsics = Intrinsics::SquarePixels(700.0, 326.0, 236.0);
  s.distortion = Distortion::Identity(DistortionModel::kPoly);
  s.distortion.coeffs[0] = -0.08;
  s.offsets_fov = {{0.0, 0.0}, {0.4, 0.0}, {-0.4, 0.0}, {0.0, 0.35}, {0.0, -0.35}};
  so.settings = {s};
  so.noise_sigma = 1.0;
  so.seed = 5;
  auto set = RenderSyntheticSet(so);
  EXPECT_TRUE(set.has_value());
  std::vector<ImageFrame> frames = set ? set->frames : std::vector<ImageFrame>{};
  for (size_t i = 0; i < frames.size(); ++i) {
    // The head reports its angles with a small error, as a real one does.
    frames[i].pan_deg = set->truth[i].angles.pan_deg + 0.05 * (static_cast<double>(i % 3) - 1.0);
    frames[i].tilt_deg = set->truth[i].angles.tilt_deg - 0.04 * (static_cast<double>(i % 2));
  }
  return frames;
}

}  // namespace

// Given the same frames, angles and options, `ptzcal selfcal IMAGE...` and the daemon's frame
// solver give the same calibration: they are one pipeline.
TEST_F(CliSelfcalTest, ImagePathAndDaemonFrameSolverGiveTheSameCalibration) {
  using namespace ptzcal;
  const std::vector<calib::ImageFrame> frames = RenderHeadFrames();
  ASSERT_EQ(frames.size(), 5u);
  std::vector<std::string> args = {"selfcal"};
  std::string csv = "image,pan_deg,tilt_deg,zoom\n";
  daemon::ZoomSolveInput input;
  input.image_size = {frames[0].grey.cols, frames[0].grey.rows};
  for (size_t i = 0; i < frames.size(); ++i) {
    const std::string name = Path("pose" + std::to_string(i) + ".png");
    ASSERT_TRUE(cv::imwrite(name, frames[i].grey));
    args.push_back(name);
    char row[200];
    std::snprintf(row, sizeof(row), "%s,%.17g,%.17g,\n", name.c_str(), *frames[i].pan_deg, *frames[i].tilt_deg);
    csv += row;
    daemon::CalibrationFrame f;
    f.grey = drivers::ImageFromMat(cv::imread(name, cv::IMREAD_GRAYSCALE));  // what the CLI reads
    f.pan_deg = *frames[i].pan_deg;
    f.tilt_deg = *frames[i].tilt_deg;
    input.frames.push_back(f);
  }
  daemon::RecalibrationSection plan;
  plan.distortion = "poly";
  plan.prior_sigma_deg = 0.5;
  plan.principal_point_sigma_px = 12.0;
  for (const char* a : {"--angles", "", "--prior-sigma-deg", "0.5", "--estimate-encoder-scale", "--distortion", "poly",
                        "--principal-point-sigma-px", "12", "--quiet"})
    args.push_back(a);
  args[args.size() - 9] = Write("angles.csv", csv);
  const RunResult cli = Run(args);
  ASSERT_EQ(cli.exit_code, 0) << cli.err;
  EXPECT_EQ(cli.err, "");  // --quiet
  const json res = json::parse(cli.out).at("results").at(0);
  ASSERT_EQ(res.at("status"), "ok");

  std::atomic<bool> cancel{false};
  auto z = daemon::MakeFrameSolver()(input, plan, cancel, nullptr);
  ASSERT_TRUE(z.has_value()) << z.error().message;
  const json& f0 = res.at("frames").at(0);
  const auto same = [](double a, double b) { return std::abs(a - b) <= 1e-9 * std::max(1.0, std::abs(b)); };
  EXPECT_PRED2(same, f0.at("fx").get<double>(), z->intrinsics.fx);
  EXPECT_PRED2(same, f0.at("fy").get<double>(), z->intrinsics.fy);
  EXPECT_PRED2(same, f0.at("cx").get<double>(), z->intrinsics.cx);
  EXPECT_PRED2(same, f0.at("cy").get<double>(), z->intrinsics.cy);
  EXPECT_PRED2(same, res.at("distortion").at("coefficients").at(0).get<double>(), z->distortion.coeffs[0]);
  EXPECT_PRED2(same, res.at("distortion").at("coefficients").at(1).get<double>(), z->distortion.coeffs[1]);
  EXPECT_PRED2(same, f0.at("stddev").at("fx").get<double>(), z->stddev.fx);
  EXPECT_PRED2(same, f0.at("stddev").at("cx").get<double>(), z->stddev.cx);
  EXPECT_EQ(static_cast<int>(res.at("frames").size()), z->frames);
  // And right: the hidden camera within a few of the reported deviations.
  EXPECT_NEAR(z->intrinsics.fx, 700.0, std::max(1.0, 4 * z->stddev.fx));

  // The recalibration job hands the solver features it detected while the head moved on
  // (BootstrapFeatures): the same calibration.
  for (daemon::CalibrationFrame& f : input.frames) {
    auto feats = daemon::BootstrapFeatures(drivers::AsMat(f.grey));
    ASSERT_TRUE(feats.has_value());
    f.features = std::make_shared<const daemon::VisionFeatures>(daemon::VisionFeatures{std::move(*feats)});
  }
  auto zf = daemon::MakeFrameSolver()(input, plan, cancel, nullptr);
  ASSERT_TRUE(zf.has_value()) << zf.error().message;
  EXPECT_PRED2(same, zf->intrinsics.fx, z->intrinsics.fx);
  EXPECT_PRED2(same, zf->intrinsics.cx, z->intrinsics.cx);
  EXPECT_PRED2(same, zf->intrinsics.cy, z->intrinsics.cy);
  EXPECT_PRED2(same, zf->distortion.coeffs[0], z->distortion.coeffs[0]);
  EXPECT_PRED2(same, zf->stddev.fx, z->stddev.fx);
}

// A solver stopped by its iteration limit is "not-converged", exit 1, the solver's message on
// stderr and in the result; it is not exported.
TEST_F(CliSelfcalTest, NotConvergedIsItsOwnStatusAndExitOne) {
  ASSERT_EQ(Run({"synth", "--output", Path("m.json"), "--noise-px", "0.5", "--seed", "8"}).exit_code, 0);
  const RunResult r = Run({"selfcal", "--matches", Path("m.json"), "--distortion", "poly", "--max-iterations", "1"});
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_THAT(r.err, HasSubstr("not converged"));
  const json res = json::parse(r.out).at("results").at(0);
  EXPECT_EQ(res.at("status"), "not-converged");
  EXPECT_THAT(res.at("termination").get<std::string>(), HasSubstr("NO_CONVERGENCE"));
  const RunResult y = Run({"selfcal", "--matches", Path("m.json"), "--distortion", "poly", "--max-iterations", "1",
                           "--format", "opencv-yaml"});
  EXPECT_EQ(y.exit_code, 1);
  EXPECT_EQ(y.out, "");
}
