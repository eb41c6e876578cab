// The exports through the consumer's own library: rays projected by cv::projectPoints with the
// camera read back from the exported file by cv::FileStorage land where the renderer puts them.
// OpenCV numbers pixels by their centres (the top-left pixel's centre is (0, 0)), so a pixel
// position read off a rendered image as a column/row index is OpenCV's coordinate directly.
#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include <cmath>
#include <vector>

#include "calib/core/distortion.h"
#include "calib/io/export.h"
#include "calib/vision/frame_renderer.h"

namespace ptzcal::calib::io {
namespace {

struct FileCamera {
  cv::Mat k, d;
};

FileCamera ReadOpenCvYaml(const std::string& text) {
  cv::FileStorage fs(text, cv::FileStorage::READ | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
  EXPECT_TRUE(fs.isOpened());
  FileCamera c;
  fs["camera_matrix"] >> c.k;
  fs["distortion_coefficients"] >> c.d;
  return c;
}

FileCamera ReadRosCameraInfo(const std::string& text) {
  cv::FileStorage fs("%YAML:1.0\n" + text, cv::FileStorage::READ | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
  EXPECT_TRUE(fs.isOpened());
  std::vector<double> k, d, p;
  fs["camera_matrix"]["data"] >> k;
  fs["distortion_coefficients"]["data"] >> d;
  fs["projection_matrix"]["data"] >> p;
  EXPECT_EQ(k.size(), 9u);
  EXPECT_EQ(p.size(), 12u);
  // P = [K | 0] for a monocular camera: its principal point is K's.
  if (p.size() == 12u && k.size() == 9u) {
    EXPECT_EQ(p[2], k[2]);
    EXPECT_EQ(p[6], k[5]);
  }
  FileCamera c;
  c.k = cv::Mat(k, true).reshape(1, 3);
  c.d = cv::Mat(d, true);
  return c;
}

cv::Point2d Project(const FileCamera& c, const Eigen::Vector3d& ray_in_cam) {
  std::vector<cv::Point3d> in{{ray_in_cam.x(), ray_in_cam.y(), ray_in_cam.z()}};
  std::vector<cv::Point2d> out;
  cv::projectPoints(in, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), c.k, c.d, out);
  return out[0];
}

// The weighted centroid of an image, in column/row index coordinates.
cv::Point2d Centroid(const cv::Mat& grey) {
  double sw = 0, sx = 0, sy = 0;
  for (int r = 0; r < grey.rows; ++r)
    for (int col = 0; col < grey.cols; ++col) {
      const double w = grey.at<float>(r, col);
      sw += w;
      sx += w * col;
      sy += w * r;
    }
  return {sx / sw, sy / sw};
}

// A small bright disc at infinity on a black panorama, seen by a camera with its principal point
// off centre: its centroid in the rendered image is where OpenCV, reading the exported file,
// projects the disc's direction.
TEST(ExportOpenCvRoundTrip, RenderedDiscCentroidIsWhereProjectPointsPutsItsRay) {
  vision::SceneOptions scene;
  scene.panorama = cv::Mat(256, 512, CV_8UC1, cv::Scalar(0));
  const Intrinsics k = Intrinsics::SquarePixels(450.0, 165.7, 114.3);
  const std::vector<Eigen::Vector3d> directions = {{0.0, 0.0, 1.0}, {0.08, -0.05, 1.0}, {-0.1, 0.07, 1.0}};
  for (const Eigen::Vector3d& dir : directions) {
    vision::MovingObject disc;
    disc.direction = dir;
    disc.angular_velocity_rad = Eigen::Vector3d::Zero();
    disc.radius_rad = 0.008;
    disc.texture = cv::Mat(64, 64, CV_8UC1, cv::Scalar(255));
    scene.movers = {disc};
    auto renderer = vision::FrameRenderer::Create(scene);
    ASSERT_TRUE(renderer.has_value()) << renderer.error().message;
    vision::FrameSpec spec;
    spec.image_size = {320, 240};
    spec.intrinsics = k;
    spec.supersample = 4;
    spec.keep_radiance = true;
    auto frame = renderer->Render(spec);
    ASSERT_TRUE(frame.has_value()) << frame.error().message;
    const cv::Point2d rendered = Centroid(frame->radiance);

    CameraCalibrationExport e;
    e.image_size = spec.image_size;
    e.intrinsics = k;
    for (const FileCamera& cam : {ReadOpenCvYaml(ToOpenCvYaml(e)), ReadRosCameraInfo(ToRosCameraInfo(e))}) {
      const cv::Point2d projected = Project(cam, dir);
      EXPECT_NEAR(projected.x, rendered.x, 0.01) << dir.transpose();
      EXPECT_NEAR(projected.y, rendered.y, 0.01) << dir.transpose();
    }
  }
}

// With distortion: the renderer samples pixel (col, row) at ptzcal's (col + 0.5, row + 0.5) and
// finds its ray through the inverse of the forward model below; the pixel a ray lands on is the
// forward model's position, which as an index is half a pixel less.
TEST(ExportOpenCvRoundTrip, DistortedRaysProjectToTheRenderersPixelsToAHundredthOfAPixel) {
  CameraCalibrationExport e;
  e.image_size = {1620, 1080};
  e.intrinsics = {1400.0, 1400.0, 0.0, 822.4, 531.9};
  e.distortion = Distortion::Identity(DistortionModel::kPoly);
  e.distortion.coeffs = {-0.15, 0.04, 0.0};
  const FileCamera yaml = ReadOpenCvYaml(ToOpenCvYaml(e));
  const FileCamera ros = ReadRosCameraInfo(ToRosCameraInfo(e));
  for (double x = -0.5; x <= 0.5; x += 0.125) {
    for (double y = -0.35; y <= 0.35; y += 0.175) {
      double xd = 0, yd = 0;
      DistortNormalized(e.distortion.model, e.distortion.coeffs.data(), e.distortion.r2, x, y, &xd, &yd);
      const double col = e.intrinsics.fx * xd + e.intrinsics.cx - 0.5;
      const double row = e.intrinsics.fy * yd + e.intrinsics.cy - 0.5;
      for (const FileCamera* cam : {&yaml, &ros}) {
        const cv::Point2d p = Project(*cam, {x, y, 1.0});
        EXPECT_NEAR(p.x, col, 0.01) << x << " " << y;
        EXPECT_NEAR(p.y, row, 0.01) << x << " " << y;
      }
    }
  }
}

}  // namespace
}  // namespace ptzcal::calib::io
