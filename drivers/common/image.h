// The 8-bit image the drivers hand out (FrameSource::Grab): a plain, tightly packed buffer, so
// that the driver layer and the daemon's resident code need no image library; OpenCV is mapped
// only by what processes the pixels (image_cv.h wraps one as a cv::Mat without copying).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace ptzcal::drivers {

struct Image {
  int width = 0;
  int height = 0;
  int channels = 0;             // 1: grey; 3: B, G, R
  std::vector<uint8_t> pixels;  // row-major, width * channels bytes a row, no padding

  static Image Make(int width, int height, int channels) {
    Image image;
    image.width = width;
    image.height = height;
    image.channels = channels;
    image.pixels.assign(static_cast<size_t>(width) * height * channels, 0);
    return image;
  }
  bool empty() const { return pixels.empty(); }
  size_t row_bytes() const { return static_cast<size_t>(width) * channels; }
  uint8_t* row(int y) { return pixels.data() + static_cast<size_t>(y) * row_bytes(); }
  const uint8_t* row(int y) const { return pixels.data() + static_cast<size_t>(y) * row_bytes(); }
  uint8_t at(int y, int x, int channel = 0) const { return row(y)[static_cast<size_t>(x) * channels + channel]; }
};

}  // namespace ptzcal::drivers
