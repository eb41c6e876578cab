#include "drivers/v4l2/pixel_format.h"

#include <linux/videodev2.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cstring>
#include <vector>

namespace ptzcal::drivers {
namespace {

constexpr uint32_t kFourccJpeg = V4L2_PIX_FMT_JPEG;

bool IsJpeg(uint32_t fourcc) { return fourcc == V4L2_PIX_FMT_MJPEG || fourcc == kFourccJpeg; }

// A Mat header on the capture buffer (no copy); the caller converts out of it before requeueing.
cv::Mat Wrap(std::span<const uint8_t> data, int rows, int cols, int type, size_t step) {
  return cv::Mat(rows, cols, type, const_cast<uint8_t*>(data.data()), step);
}

// The Y samples of a packed 4:2:2 frame: every second byte, starting at `first`.
void ExtractLuma422(std::span<const uint8_t> data, const PixelLayout& layout, int first, cv::Mat* grey) {
  grey->create(layout.height, layout.width, CV_8UC1);
  for (int r = 0; r < layout.height; ++r) {
    const uint8_t* src = data.data() + static_cast<size_t>(r) * layout.bytes_per_line + first;
    uint8_t* dst = grey->ptr<uint8_t>(r);
    for (int c = 0; c < layout.width; ++c) dst[c] = src[2 * c];
  }
}

}  // namespace

std::string FourccToString(uint32_t fourcc) {
  std::string s(4, '?');
  for (int i = 0; i < 4; ++i) {
    const char c = static_cast<char>((fourcc >> (8 * i)) & 0xFF);
    if (c >= 0x20 && c < 0x7F) s[i] = c;
  }
  return s;
}

std::optional<uint32_t> FourccFromString(std::string_view text) {
  if (text == "MJPEG" || text == "mjpeg") return V4L2_PIX_FMT_MJPEG;
  if (text.size() != 4) return std::nullopt;
  uint32_t v = 0;
  for (int i = 0; i < 4; ++i) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    if (c < 0x20 || c >= 0x7F) return std::nullopt;
    v |= static_cast<uint32_t>(c) << (8 * i);
  }
  return v;
}

bool IsConvertible(uint32_t fourcc) { return CalibrationRank(fourcc) > 0; }

int CalibrationRank(uint32_t fourcc) {
  switch (fourcc) {
    case V4L2_PIX_FMT_GREY: return 6;
    case V4L2_PIX_FMT_YUYV: return 5;
    case V4L2_PIX_FMT_UYVY: return 4;
    case V4L2_PIX_FMT_NV12: return 3;
    case V4L2_PIX_FMT_BGR24:
    case V4L2_PIX_FMT_RGB24: return 2;
    case V4L2_PIX_FMT_MJPEG:
    case kFourccJpeg: return 1;
    default: return 0;
  }
}

size_t MinimumFrameBytes(const PixelLayout& layout) {
  const size_t w = static_cast<size_t>(layout.width);
  const size_t h = static_cast<size_t>(layout.height);
  const size_t bpl = layout.bytes_per_line;
  switch (layout.fourcc) {
    case V4L2_PIX_FMT_GREY: return bpl * (h - 1) + w;
    case V4L2_PIX_FMT_YUYV:
    case V4L2_PIX_FMT_UYVY: return bpl * (h - 1) + 2 * w;
    case V4L2_PIX_FMT_BGR24:
    case V4L2_PIX_FMT_RGB24: return bpl * (h - 1) + 3 * w;
    case V4L2_PIX_FMT_NV12: return bpl * h + bpl * (h / 2 - 1) + w;
    default: return 0;
  }
}

Result<void> ConvertFrame(const PixelLayout& layout, std::span<const uint8_t> data, cv::Mat* grey,
                          cv::Mat* bgr) {
  if (layout.width <= 0 || layout.height <= 0)
    return MakeError(Errc::kInvalidArgument, "frame size " + std::to_string(layout.width) + "x" +
                                                 std::to_string(layout.height) + " is empty");
  if (!IsConvertible(layout.fourcc))
    return MakeError(Errc::kNotSupported, "no conversion from pixel format " + FourccToString(layout.fourcc));

  if (IsJpeg(layout.fourcc)) {
    if (data.empty()) return MakeError(Errc::kGarbledReply, "empty MJPEG frame");
    const cv::Mat encoded(1, static_cast<int>(data.size()), CV_8UC1, const_cast<uint8_t*>(data.data()));
    cv::Mat decoded = cv::imdecode(encoded, bgr != nullptr ? cv::IMREAD_COLOR : cv::IMREAD_GRAYSCALE);
    if (decoded.empty()) return MakeError(Errc::kGarbledReply, "MJPEG frame does not decode");
    if (decoded.cols != layout.width || decoded.rows != layout.height)
      return MakeError(Errc::kGarbledReply, "MJPEG frame is " + std::to_string(decoded.cols) + "x" +
                                                std::to_string(decoded.rows) + ", format says " +
                                                std::to_string(layout.width) + "x" +
                                                std::to_string(layout.height));
    if (bgr != nullptr) {
      cv::cvtColor(decoded, *grey, cv::COLOR_BGR2GRAY);
      *bgr = std::move(decoded);
    } else {
      *grey = std::move(decoded);
    }
    return {};
  }

  const size_t need = MinimumFrameBytes(layout);
  if (layout.bytes_per_line == 0 || data.size() < need)
    return MakeError(Errc::kGarbledReply, "short frame: " + std::to_string(data.size()) + " bytes, " +
                                              FourccToString(layout.fourcc) + " " +
                                              std::to_string(layout.width) + "x" +
                                              std::to_string(layout.height) + " needs " +
                                              std::to_string(need));
  const int w = layout.width;
  const int h = layout.height;
  const size_t bpl = layout.bytes_per_line;
  switch (layout.fourcc) {
    case V4L2_PIX_FMT_GREY:
      Wrap(data, h, w, CV_8UC1, bpl).copyTo(*grey);
      if (bgr != nullptr) cv::cvtColor(*grey, *bgr, cv::COLOR_GRAY2BGR);
      return {};
    case V4L2_PIX_FMT_YUYV:
    case V4L2_PIX_FMT_UYVY: {
      const bool yuyv = layout.fourcc == V4L2_PIX_FMT_YUYV;
      ExtractLuma422(data, layout, yuyv ? 0 : 1, grey);
      if (bgr != nullptr)
        cv::cvtColor(Wrap(data, h, w, CV_8UC2, bpl), *bgr, yuyv ? cv::COLOR_YUV2BGR_YUYV : cv::COLOR_YUV2BGR_UYVY);
      return {};
    }
    case V4L2_PIX_FMT_BGR24:
    case V4L2_PIX_FMT_RGB24: {
      const cv::Mat src = Wrap(data, h, w, CV_8UC3, bpl);
      const bool is_bgr = layout.fourcc == V4L2_PIX_FMT_BGR24;
      cv::cvtColor(src, *grey, is_bgr ? cv::COLOR_BGR2GRAY : cv::COLOR_RGB2GRAY);
      if (bgr != nullptr) {
        if (is_bgr) src.copyTo(*bgr);
        else cv::cvtColor(src, *bgr, cv::COLOR_RGB2BGR);
      }
      return {};
    }
    case V4L2_PIX_FMT_NV12: {
      Wrap(data, h, w, CV_8UC1, bpl).copyTo(*grey);
      if (bgr != nullptr) {
        // OpenCV wants the two planes contiguous with stride == width.
        cv::Mat packed(h + h / 2, w, CV_8UC1);
        for (int r = 0; r < h + h / 2; ++r) std::memcpy(packed.ptr<uint8_t>(r), data.data() + r * bpl, w);
        cv::cvtColor(packed, *bgr, cv::COLOR_YUV2BGR_NV12);
      }
      return {};
    }
    default: break;
  }
  return MakeError(Errc::kNotSupported, "no conversion from pixel format " + FourccToString(layout.fourcc));
}

}  // namespace ptzcal::drivers
