// drivers::Image and cv::Mat, for the code that processes pixels with OpenCV (the vision module,
// the mock camera's renderer module, the tools, the tests). Header-only: whoever includes it
// links OpenCV, the drivers do not.
#pragma once

#include <opencv2/core/mat.hpp>

#include <cstring>

#include "drivers/common/image.h"

namespace ptzcal::drivers {

// A cv::Mat header on the image's pixels (no copy; valid while the image lives unchanged).
inline cv::Mat AsMat(const Image& image) {
  if (image.empty()) return cv::Mat();
  return cv::Mat(image.height, image.width, CV_8UC(image.channels), const_cast<uint8_t*>(image.pixels.data()));
}

// A copy of an 8-bit Mat (CV_8UC1 or CV_8UC3, any step).
inline Image ImageFromMat(const cv::Mat& mat) {
  if (mat.empty()) return Image();
  Image image = Image::Make(mat.cols, mat.rows, mat.channels());
  for (int y = 0; y < mat.rows; ++y) std::memcpy(image.row(y), mat.ptr<uint8_t>(y), image.row_bytes());
  return image;
}

}  // namespace ptzcal::drivers
