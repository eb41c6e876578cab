#include "calib/io/export.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <opencv2/core.hpp>
#include <vector>

namespace ptzcal::calib::io {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

CameraCalibrationExport Sample(DistortionModel model) {
  CameraCalibrationExport c;
  c.camera_name = "ptz \"front\"";
  c.image_size = {640, 480};
  c.intrinsics = {832.5, 832.53, 0.2045, 303.959, 206.585};
  c.distortion = Distortion::Identity(model, 0.6);
  if (model == DistortionModel::kPoly) c.distortion.coeffs = {-0.228601, 0.190353, 0.0};
  if (model == DistortionModel::kAnalytic) c.distortion.coeffs = {-0.0339, -0.1746, 0.0};
  if (model == DistortionModel::kPiecewise) c.distortion.coeffs = {0.9888, -0.0965, 0.9257};
  return c;
}

// OpenCV's YAML reader needs its "%YAML:1.0" directive to pick the format of an in-memory text;
// camera_info files have none (ROS does not write one), so it is prepended for ROS texts.
cv::FileStorage OpenRos(const std::string& text);

cv::FileStorage Open(const std::string& text) {
  return cv::FileStorage(text, cv::FileStorage::READ | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
}

cv::FileStorage OpenRos(const std::string& text) {
  EXPECT_NE(text.rfind("%YAML", 0), 0u);
  return Open("%YAML:1.0\n" + text);
}

TEST(ExportTest, OpenCvYamlLoadsWithFileStorage) {
  const CameraCalibrationExport c = Sample(DistortionModel::kPoly);
  const std::string yaml = ToOpenCvYaml(c);
  EXPECT_EQ(yaml.rfind("%YAML:1.0\n", 0), 0u);
  cv::FileStorage fs = Open(yaml);
  ASSERT_TRUE(fs.isOpened());
  cv::Mat k, d;
  fs["camera_matrix"] >> k;
  fs["distortion_coefficients"] >> d;
  ASSERT_EQ(k.rows, 3);
  ASSERT_EQ(k.cols, 3);
  ASSERT_EQ(k.type(), CV_64F);
  // OpenCV puts pixel centres at integers: its principal point is half a pixel up and left of ours.
  Eigen::Matrix3d expected = c.intrinsics.K();
  expected(0, 2) -= 0.5;
  expected(1, 2) -= 0.5;
  for (int r = 0; r < 3; ++r)
    for (int col = 0; col < 3; ++col) EXPECT_EQ(k.at<double>(r, col), expected(r, col)) << r << "," << col;
  ASSERT_EQ(d.total(), 5u);
  EXPECT_EQ(d.at<double>(0), -0.228601);
  EXPECT_EQ(d.at<double>(1), 0.190353);
  for (int i = 2; i < 5; ++i) EXPECT_EQ(d.at<double>(i), 0.0);
  EXPECT_EQ(static_cast<int>(fs["image_width"]), 640);
  EXPECT_EQ(static_cast<int>(fs["image_height"]), 480);
  EXPECT_EQ(static_cast<std::string>(fs["ptzcal_distortion_model"]), "poly");
  EXPECT_TRUE(fs["ptzcal_distortion_coefficients"].empty());  // poly is OpenCV's own
}

TEST(ExportTest, OpenCvYamlKeepsModelsOpenCvLacksBesideTheFit) {
  for (DistortionModel m : {DistortionModel::kAnalytic, DistortionModel::kPiecewise}) {
    const CameraCalibrationExport c = Sample(m);
    const std::string yaml = ToOpenCvYaml(c);
    EXPECT_THAT(yaml, HasSubstr("# OpenCV has no"));
    cv::FileStorage fs = Open(yaml);
    ASSERT_TRUE(fs.isOpened());
    EXPECT_EQ(static_cast<std::string>(fs["ptzcal_distortion_model"]), std::string(ToString(m)));
    cv::Mat own;
    fs["ptzcal_distortion_coefficients"] >> own;
    ASSERT_EQ(static_cast<int>(own.total()), NumDistortionCoeffs(m));
    for (int i = 0; i < NumDistortionCoeffs(m); ++i) {
      EXPECT_EQ(own.at<double>(i), c.distortion.coeffs[i]);
    }
    if (m == DistortionModel::kPiecewise) {
      EXPECT_EQ(static_cast<double>(fs["ptzcal_distortion_r2"]), 0.6);
    }
  }
}

TEST(ExportTest, FitIsExactWhenTheModelIsAPolynomialInRSquared) {
  // Analytic with k1 = 0 is 1 + k2 r^2: OpenCV's k1 = k2, k2 = k3 = 0 exactly. A fit that mixed up
  // the powers, the scaling or the radius range would not reproduce this.
  Distortion d;
  d.model = DistortionModel::kAnalytic;
  d.coeffs = {0.0, -0.125, 0.0};
  const OpenCvDistortion o = ToOpenCvDistortion(d, {800, 800, 0, 320, 240}, {640, 480});
  EXPECT_FALSE(o.exact);
  EXPECT_NEAR(o.k1, -0.125, 1e-10);
  EXPECT_NEAR(o.k2, 0.0, 1e-9);
  EXPECT_NEAR(o.k3, 0.0, 1e-9);
  EXPECT_LT(o.max_fit_error_px, 1e-8);
  // The piecewise identity (1, 0, 1) is f = 1: all zero.
  const OpenCvDistortion z =
      ToOpenCvDistortion(Distortion::Identity(DistortionModel::kPiecewise, 0.5), {800, 800, 0, 320, 240}, {640, 480});
  EXPECT_NEAR(z.k1, 0.0, 1e-12);
  EXPECT_NEAR(z.k2, 0.0, 1e-12);
  EXPECT_NEAR(z.k3, 0.0, 1e-12);
}

TEST(ExportTest, FitErrorReportIsAnUpperBoundOverTheImage) {
  const CameraCalibrationExport c = Sample(DistortionModel::kAnalytic);
  const OpenCvDistortion o = ToOpenCvDistortion(c.distortion, c.intrinsics, c.image_size);
  // Evaluate the fit independently on a pixel grid (undistorted radius through K^-1) and compare.
  const Eigen::Matrix3d k_inv = c.intrinsics.K().inverse();
  double worst = 0.0;
  for (int v = 0; v <= 480; v += 16) {
    for (int u = 0; u <= 640; u += 16) {
      const Eigen::Vector3d x = k_inv * Eigen::Vector3d(u, v, 1.0);
      const double r = std::hypot(x.x(), x.y());
      const double rr = r * r;
      const double fit = 1.0 + o.k1 * rr + o.k2 * rr * rr + o.k3 * rr * rr * rr;
      const double exact = 1.0 + c.distortion.coeffs[0] * r + c.distortion.coeffs[1] * rr;
      worst = std::max(worst, std::abs(r * (fit - exact)) * c.intrinsics.fx);
    }
  }
  EXPECT_LE(worst, o.max_fit_error_px * 1.01 + 1e-12);
  EXPECT_GT(o.max_fit_error_px, 0.0);  // the analytic model has an odd term a polynomial in r^2 lacks
}

TEST(ExportTest, RosCameraInfoHasTheFields) {
  const CameraCalibrationExport c = Sample(DistortionModel::kPoly);
  const std::string yaml = ToRosCameraInfo(c);
  cv::FileStorage fs = OpenRos(yaml);
  ASSERT_TRUE(fs.isOpened());
  EXPECT_EQ(static_cast<int>(fs["image_width"]), 640);
  EXPECT_EQ(static_cast<int>(fs["image_height"]), 480);
  EXPECT_EQ(static_cast<std::string>(fs["camera_name"]), "ptz \"front\"");
  EXPECT_EQ(static_cast<std::string>(fs["distortion_model"]), "plumb_bob");
  const auto read = [&fs](const char* name, int rows, int cols) {
    cv::FileNode n = fs[name];
    EXPECT_EQ(static_cast<int>(n["rows"]), rows) << name;
    EXPECT_EQ(static_cast<int>(n["cols"]), cols) << name;
    std::vector<double> data;
    n["data"] >> data;
    EXPECT_EQ(static_cast<int>(data.size()), rows * cols) << name;
    return data;
  };
  Intrinsics k = c.intrinsics;
  k.cx -= 0.5;  // ROS, like OpenCV, puts pixel centres at integers
  k.cy -= 0.5;
  EXPECT_EQ(read("camera_matrix", 3, 3), (std::vector<double>{k.fx, k.skew, k.cx, 0, k.fy, k.cy, 0, 0, 1}));
  EXPECT_EQ(read("distortion_coefficients", 1, 5), (std::vector<double>{-0.228601, 0.190353, 0, 0, 0}));
  EXPECT_EQ(read("rectification_matrix", 3, 3), (std::vector<double>{1, 0, 0, 0, 1, 0, 0, 0, 1}));
  EXPECT_EQ(read("projection_matrix", 3, 4),
            (std::vector<double>{k.fx, k.skew, k.cx, 0, 0, k.fy, k.cy, 0, 0, 0, 1, 0}));
  EXPECT_THAT(yaml, Not(HasSubstr("# ROS has no")));
}

TEST(ExportTest, NoDistortionIsZeroPlumbBob) {
  const CameraCalibrationExport c = Sample(DistortionModel::kNone);
  cv::FileStorage fs = OpenRos(ToRosCameraInfo(c));
  std::vector<double> d;
  fs["distortion_coefficients"]["data"] >> d;
  EXPECT_EQ(d, (std::vector<double>{0, 0, 0, 0, 0}));
}

}  // namespace
}  // namespace ptzcal::calib::io
