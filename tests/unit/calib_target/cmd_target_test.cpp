// End-to-end checks of `ptzcal target`: the binary is run on the project's copy of Zhang's data
// and on malformed input, and its JSON output and exit codes are checked.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

namespace {

const std::string kZhang = std::string(PTZCAL_TEST_DATA_DIR) + "/zhang/";

std::string ZhangArgs() {
  std::string s = " --model-points " + kZhang + "Model.txt --image-points";
  for (int i = 1; i <= 5; ++i) s += " " + kZhang + "data" + std::to_string(i) + ".txt";
  return s;
}

// Per test, so that ctest -j cannot mix the files of two tests.
std::string TempPath(const std::string& name) {
  return std::string(PTZCAL_BINARY_DIR) + "/cmd_target_test_" +
         ::testing::UnitTest::GetInstance()->current_test_info()->name() + "_" + name;
}

std::string Slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Runs the CLI with stdout and stderr captured to files; returns the exit code.
int RunCli(const std::string& args, std::string* out, std::string* err) {
  const std::string out_path = TempPath("stdout"), err_path = TempPath("stderr");
  const std::string cmd = std::string(PTZCAL_CLI) + " target" + args + " >" + out_path + " 2>" + err_path;
  const int status = std::system(cmd.c_str());
  *out = Slurp(out_path);
  *err = Slurp(err_path);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(TargetCli, PiecewiseJsonOnZhangsData) {
  std::string out, err;
  ASSERT_EQ(RunCli(ZhangArgs() + " --distortion piecewise", &out, &err), 0) << err;
  const auto j = nlohmann::json::parse(out);
  EXPECT_EQ(j.at("schema_version"), 1);
  EXPECT_NEAR(j.at("J").get<double>(), 144.8874, 1e-4 * 144.8874);
  EXPECT_EQ(j.at("distortion").at("model"), "piecewise");
  ASSERT_EQ(j.at("distortion").at("coefficients").size(), 3u);
  EXPECT_NEAR(j.at("distortion").at("coefficients")[0].get<double>(), 0.9908, 1e-3);
  EXPECT_TRUE(j.at("distortion").at("r2").is_number());
  EXPECT_EQ(j.at("distortion").at("stddev").size(), 3u);
  for (const char* k : {"fx", "fy", "skew", "cx", "cy"}) {
    EXPECT_TRUE(j.at("intrinsics").at(k).is_number()) << k;
    EXPECT_GT(j.at("stddev").at(k).get<double>(), 0.0) << k;
  }
  EXPECT_NEAR(j.at("intrinsics").at("fx").get<double>(), 831.7068, 0.05);
  EXPECT_EQ(j.at("images").size(), 5u);
}

TEST(TargetCli, DefaultModelIsPolyAndOutputFileIsWritten) {
  const std::string path = TempPath("out.json");
  std::remove(path.c_str());
  std::string out, err;
  ASSERT_EQ(RunCli(ZhangArgs() + " --output " + path, &out, &err), 0) << err;
  EXPECT_TRUE(out.empty());
  const auto j = nlohmann::json::parse(Slurp(path));
  EXPECT_EQ(j.at("distortion").at("model"), "poly");
  EXPECT_NEAR(j.at("J").get<double>(), 144.8802, 1e-4 * 144.8802);
  EXPECT_TRUE(j.at("distortion").at("r2").is_null());
}

TEST(TargetCli, OpenCvYamlHasTheCameraMatrix) {
  std::string out, err;
  ASSERT_EQ(RunCli(ZhangArgs() + " --format opencv-yaml --image-size 640x480", &out, &err), 0) << err;
  EXPECT_NE(out.find("camera_matrix"), std::string::npos) << out;
  EXPECT_NE(out.find("image_width: 640"), std::string::npos) << out;
}

TEST(TargetCli, MalformedFileNamesFileAndLineWithExitCode2) {
  const std::string bad = TempPath("bad.txt");
  {
    std::ofstream f(bad);
    f << "1 2 3 4\n5 6 seven 8\n";
  }
  std::string out, err;
  EXPECT_EQ(RunCli(" --model-points " + kZhang + "Model.txt --image-points " + bad + " " + kZhang +
                    "data2.txt " + kZhang + "data3.txt",
                &out, &err),
            2);
  EXPECT_NE(err.find(bad + ":2:"), std::string::npos) << err;
  EXPECT_NE(err.find("seven"), std::string::npos) << err;
}

TEST(TargetCli, UsageErrorsExitWith2) {
  std::string out, err;
  EXPECT_EQ(RunCli(ZhangArgs() + " --distortion fisheye", &out, &err), 2);
  EXPECT_NE(err.find("fisheye"), std::string::npos) << err;
  EXPECT_EQ(RunCli(ZhangArgs() + " --format xml", &out, &err), 2);
  EXPECT_EQ(RunCli(" --image-points " + kZhang + "data1.txt", &out, &err), 2);
  EXPECT_EQ(RunCli(" --model-points " + kZhang + "Model.txt --image-points " + kZhang + "data1.txt",
                &out, &err),
            2);  // one image
  EXPECT_EQ(RunCli(" --model-points " + kZhang + "nope.txt --image-points " + kZhang + "data1.txt", &out,
                &err),
            2);
  EXPECT_NE(err.find("nope.txt"), std::string::npos) << err;
}

}  // namespace
