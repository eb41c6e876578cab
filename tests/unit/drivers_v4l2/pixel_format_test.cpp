// Pixel conversion: expected values come from the format definitions (videodev2.h layouts, the
// BT.601 studio-range equations), never from the conversion code.
#include "drivers/v4l2/pixel_format.h"

#include <gtest/gtest.h>
#include <linux/videodev2.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <vector>

#include "drivers/common/image_cv.h"

namespace ptzcal::drivers {
namespace {

TEST(DriversV4l2FourccTest, MatchesTheKernelConstants) {
  // Values from the fourcc table of hardware-protocols.md section 5.2 (little-endian ASCII).
  EXPECT_EQ(FourccFromString("YUYV"), 0x56595559u);
  EXPECT_EQ(FourccFromString("MJPG"), 0x47504A4Du);
  EXPECT_EQ(FourccFromString("MJPEG"), 0x47504A4Du);
  EXPECT_EQ(FourccFromString("NV12"), 0x3231564Eu);
  EXPECT_EQ(FourccFromString("GREY"), 0x59455247u);
  EXPECT_EQ(FourccToString(0x56595559u), "YUYV");
  EXPECT_EQ(FourccToString(0x00000001u), "????");
  EXPECT_FALSE(FourccFromString("YUV"));
  EXPECT_FALSE(FourccFromString("YU\x01V"));
}

TEST(DriversV4l2FourccTest, CalibrationRankPrefersUncompressedLuma) {
  EXPECT_GT(CalibrationRank(V4L2_PIX_FMT_GREY), CalibrationRank(V4L2_PIX_FMT_YUYV));
  EXPECT_GT(CalibrationRank(V4L2_PIX_FMT_YUYV), CalibrationRank(V4L2_PIX_FMT_NV12));
  EXPECT_GT(CalibrationRank(V4L2_PIX_FMT_NV12), CalibrationRank(V4L2_PIX_FMT_MJPEG));
  EXPECT_GT(CalibrationRank(V4L2_PIX_FMT_MJPEG), 0);
  EXPECT_EQ(CalibrationRank(V4L2_PIX_FMT_H264), 0);
  EXPECT_FALSE(IsConvertible(V4L2_PIX_FMT_H264));
}

// A 4x2 YUYV frame with 4 bytes of padding per line: Y0 U Y1 V per pixel pair.
TEST(DriversV4l2ConvertTest, YuyvGreyIsTheLumaSamples) {
  const PixelLayout layout{V4L2_PIX_FMT_YUYV, 4, 2, 12};
  const std::vector<uint8_t> data = {10, 128, 20, 128, 30, 90, 40, 240, 0xEE, 0xEE, 0xEE, 0xEE,
                                     50, 1,   60, 2,   70, 3,  80, 4,   0xEE, 0xEE, 0xEE, 0xEE};
  Image grey;
  ASSERT_TRUE(ConvertFrame(layout, data, &grey, nullptr));
  ASSERT_EQ(grey.channels, 1);
  ASSERT_EQ(grey.width, 4);
  ASSERT_EQ(grey.height, 2);
  const uint8_t expected[2][4] = {{10, 20, 30, 40}, {50, 60, 70, 80}};
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 4; ++c) EXPECT_EQ(grey.at(r, c), expected[r][c]) << r << "," << c;
}

TEST(DriversV4l2ConvertTest, UyvyGreyIsTheLumaSamples) {
  const PixelLayout layout{V4L2_PIX_FMT_UYVY, 2, 1, 4};
  const std::vector<uint8_t> data = {128, 33, 128, 44};
  Image grey;
  ASSERT_TRUE(ConvertFrame(layout, data, &grey, nullptr));
  EXPECT_EQ(grey.at(0, 0), 33);
  EXPECT_EQ(grey.at(0, 1), 44);
}

// BT.601 studio range: pure red (255, 0, 0) is Y = 81, Cb = 90, Cr = 240; Y = 235 with neutral
// chroma is white, Y = 16 black.
TEST(DriversV4l2ConvertTest, YuyvBgrFollowsBt601) {
  const PixelLayout layout{V4L2_PIX_FMT_YUYV, 4, 1, 8};
  const std::vector<uint8_t> data = {81, 90, 81, 240, 235, 128, 16, 128};
  Image grey, bgr;
  ASSERT_TRUE(ConvertFrame(layout, data, &grey, &bgr));
  ASSERT_EQ(bgr.channels, 3);
  const auto red = AsMat(bgr).at<cv::Vec3b>(0, 0);
  EXPECT_NEAR(red[0], 0, 3);
  EXPECT_NEAR(red[1], 0, 3);
  EXPECT_NEAR(red[2], 255, 3);
  const auto white = AsMat(bgr).at<cv::Vec3b>(0, 2);
  const auto black = AsMat(bgr).at<cv::Vec3b>(0, 3);
  for (int ch = 0; ch < 3; ++ch) {
    EXPECT_NEAR(white[ch], 255, 2);
    EXPECT_NEAR(black[ch], 0, 2);
  }
}

TEST(DriversV4l2ConvertTest, Nv12WithPaddedLines) {
  // 4x2, bytesperline 6: Y plane of 2 lines, then 1 line of interleaved Cb Cr for 2x2 blocks.
  const PixelLayout layout{V4L2_PIX_FMT_NV12, 4, 2, 6};
  const std::vector<uint8_t> data = {81, 81, 235, 235, 0, 0,  //
                                     81, 81, 235, 235, 0, 0,  //
                                     90, 240, 128, 128, 0, 0};
  Image grey, bgr;
  ASSERT_TRUE(ConvertFrame(layout, data, &grey, &bgr));
  EXPECT_EQ(grey.at(1, 0), 81);
  EXPECT_EQ(grey.at(1, 3), 235);
  const auto red = AsMat(bgr).at<cv::Vec3b>(1, 1);
  EXPECT_NEAR(red[2], 255, 3);
  EXPECT_NEAR(red[1], 0, 3);
  EXPECT_NEAR(red[0], 0, 3);
  const auto white = AsMat(bgr).at<cv::Vec3b>(0, 3);
  EXPECT_NEAR(white[0], 255, 2);
}

TEST(DriversV4l2ConvertTest, GreyWithPaddingAndBgrReplicated) {
  const PixelLayout layout{V4L2_PIX_FMT_GREY, 2, 2, 3};
  const std::vector<uint8_t> data = {1, 2, 99, 3, 4};
  Image grey, bgr;
  ASSERT_TRUE(ConvertFrame(layout, data, &grey, &bgr));
  EXPECT_EQ(grey.at(1, 1), 4);
  EXPECT_EQ(AsMat(bgr).at<cv::Vec3b>(1, 0), cv::Vec3b(3, 3, 3));
}

TEST(DriversV4l2ConvertTest, MjpegDecodesToTheEncodedImage) {
  cv::Mat image(48, 64, CV_8UC3);
  for (int r = 0; r < image.rows; ++r)
    for (int c = 0; c < image.cols; ++c) image.at<cv::Vec3b>(r, c) = cv::Vec3b(uint8_t(2 * c), uint8_t(3 * r), 100);
  std::vector<uint8_t> jpeg;
  ASSERT_TRUE(cv::imencode(".jpg", image, jpeg, {cv::IMWRITE_JPEG_QUALITY, 100}));
  const PixelLayout layout{V4L2_PIX_FMT_MJPEG, 64, 48, 0};
  Image grey, bgr;
  ASSERT_TRUE(ConvertFrame(layout, jpeg, &grey, &bgr));
  cv::Mat diff;
  cv::absdiff(AsMat(bgr), image, diff);
  EXPECT_LT(cv::mean(diff)[0] + cv::mean(diff)[1] + cv::mean(diff)[2], 6.0);
  cv::Mat expected_grey;
  cv::cvtColor(image, expected_grey, cv::COLOR_BGR2GRAY);
  cv::absdiff(AsMat(grey), expected_grey, diff);
  EXPECT_LT(cv::mean(diff)[0], 2.0);

  Image grey_only;
  ASSERT_TRUE(ConvertFrame(layout, jpeg, &grey_only, nullptr));
  EXPECT_EQ(grey_only.channels, 1);
}

TEST(DriversV4l2ConvertTest, BadFramesGiveErrorsNotGarbage) {
  Image grey;
  const std::vector<uint8_t> junk(100, 0x55);
  auto r = ConvertFrame({V4L2_PIX_FMT_MJPEG, 64, 48, 0}, junk, &grey, nullptr);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kGarbledReply);
  r = ConvertFrame({V4L2_PIX_FMT_MJPEG, 64, 48, 0}, {}, &grey, nullptr);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kGarbledReply);

  // A JPEG of another size than negotiated.
  std::vector<uint8_t> jpeg;
  cv::imencode(".jpg", cv::Mat(10, 10, CV_8UC1, cv::Scalar(7)), jpeg);
  r = ConvertFrame({V4L2_PIX_FMT_MJPEG, 64, 48, 0}, jpeg, &grey, nullptr);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kGarbledReply);

  r = ConvertFrame({V4L2_PIX_FMT_YUYV, 640, 480, 1280}, junk, &grey, nullptr);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kGarbledReply);
  EXPECT_NE(r.error().message.find("short frame"), std::string::npos);

  r = ConvertFrame({V4L2_PIX_FMT_H264, 64, 48, 0}, junk, &grey, nullptr);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kNotSupported);

  r = ConvertFrame({V4L2_PIX_FMT_GREY, 0, 48, 0}, junk, &grey, nullptr);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kInvalidArgument);
}

}  // namespace
}  // namespace ptzcal::drivers
