#include "calib/target/point_file.h"

#include <gtest/gtest.h>

#include <string>

namespace ptzcal::calib {
namespace {

const std::string kZhangDir = std::string(PTZCAL_TEST_DATA_DIR) + "/zhang/";

// tests/data/zhang/README.md: 64 lines of four corners; the first model line is
// "0 -0.5 0.5 -0.5 0.5 0 0 0" (CRLF), the first image pair is (63.43921044061905, 405.57679766845445).
TEST(TargetPointFile, ReadsZhangsFiles) {
  const auto model = ReadPointPairsFile(kZhangDir + "Model.txt");
  ASSERT_TRUE(model.has_value()) << model.error().ToString();
  ASSERT_EQ(model->size(), 256u);
  EXPECT_EQ((*model)[0], Eigen::Vector2d(0.0, -0.5));
  EXPECT_EQ((*model)[1], Eigen::Vector2d(0.5, -0.5));
  EXPECT_EQ((*model)[2], Eigen::Vector2d(0.5, 0.0));
  EXPECT_EQ((*model)[3], Eigen::Vector2d(0.0, 0.0));
  EXPECT_EQ((*model)[4], Eigen::Vector2d(0.888889, -0.5));
  for (int i = 1; i <= 5; ++i) {
    const auto im = ReadPointPairsFile(kZhangDir + "data" + std::to_string(i) + ".txt");
    ASSERT_TRUE(im.has_value()) << im.error().ToString();
    EXPECT_EQ(im->size(), 256u);
  }
  const auto first = ReadPointPairsFile(kZhangDir + "data1.txt");
  EXPECT_EQ((*first)[0], Eigen::Vector2d(63.43921044061905, 405.57679766845445));
}

TEST(TargetPointFile, AcceptsCrlfTabsAndBlankLines) {
  const auto p = ParsePointPairs("1 2\t3 4\r\n\r\n  +5 -6e-1  \n", "mem");
  ASSERT_TRUE(p.has_value()) << p.error().ToString();
  ASSERT_EQ(p->size(), 3u);
  EXPECT_EQ((*p)[2], Eigen::Vector2d(5.0, -0.6));
}

TEST(TargetPointFile, MalformedTokenNamesFileAndLine) {
  const auto p = ParsePointPairs("1 2 3 4\n5 6 x7 8\n", "data9.txt");
  ASSERT_FALSE(p.has_value());
  EXPECT_EQ(p.error().code, Errc::kParse);
  EXPECT_NE(p.error().message.find("data9.txt:2:"), std::string::npos) << p.error().message;
  EXPECT_NE(p.error().message.find("x7"), std::string::npos) << p.error().message;
}

TEST(TargetPointFile, OddCountNanAndEmptyAreErrors) {
  const auto odd = ParsePointPairs("1 2\n3 4 5\n", "f");
  ASSERT_FALSE(odd.has_value());
  EXPECT_EQ(odd.error().code, Errc::kParse);
  EXPECT_NE(odd.error().message.find("f:2:"), std::string::npos) << odd.error().message;
  const auto nan = ParsePointPairs("1 nan\n", "g");
  ASSERT_FALSE(nan.has_value());
  EXPECT_NE(nan.error().message.find("g:1:"), std::string::npos) << nan.error().message;
  const auto empty = ParsePointPairs(" \n\n", "h");
  ASSERT_FALSE(empty.has_value());
  EXPECT_EQ(empty.error().code, Errc::kParse);
}

TEST(TargetPointFile, MissingFileIsAnIoError) {
  const auto p = ReadPointPairsFile(kZhangDir + "no_such_file.txt");
  ASSERT_FALSE(p.has_value());
  EXPECT_EQ(p.error().code, Errc::kIo);
  EXPECT_NE(p.error().message.find("no_such_file.txt"), std::string::npos);
}

}  // namespace
}  // namespace ptzcal::calib
