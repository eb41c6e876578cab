// Pixel formats a V4L2 capture device may deliver, and their conversion to the 8-bit grey image the
// calibration front end works on and to BGR (hardware-protocols.md section 5.4). YUYV, UYVY, NV12
// and GREY are converted directly; MJPEG is decoded with libjpeg, every frame checked.
#pragma once


#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>

#include "drivers/common/driver_error.h"
#include "drivers/common/image.h"

namespace ptzcal::drivers {

// The in-memory layout of one captured frame, as VIDIOC_S_FMT returned it.
struct PixelLayout {
  uint32_t fourcc = 0;
  int width = 0;
  int height = 0;
  uint32_t bytes_per_line = 0;  // 0 for compressed formats
};

// "YUYV" for V4L2_PIX_FMT_YUYV; unprintable bytes as '?'.
std::string FourccToString(uint32_t fourcc);
// "YUYV", "MJPG" (also "MJPEG"), "NV12", "GREY", "UYVY", "BGR3", "RGB3"; exactly four characters
// of any other code are accepted too. Empty when the text cannot be a fourcc.
std::optional<uint32_t> FourccFromString(std::string_view text);

// True for the formats ConvertFrame understands.
bool IsConvertible(uint32_t fourcc);

// How well a format suits calibration: higher is better. Uncompressed luma first (GREY, then the
// 4:2:2 and 4:2:0 formats, whose Y plane is exact), MJPEG last because compression moves edges.
// 0 for formats that cannot be converted.
int CalibrationRank(uint32_t fourcc);

// Bytes one frame needs at least (raw formats); 0 for compressed ones.
size_t MinimumFrameBytes(const PixelLayout& layout);

// Converts one frame. `grey` is always written (1 channel, width x height); `bgr` too when non-null
// (3 channels). The outputs own their memory, so the capture buffer can be queued again at once.
// By hand (the luma samples, BT.601 studio range for colour) and with libjpeg for MJPEG, so that
// capture maps no image library.
// kGarbledReply for a short frame or an MJPEG frame that does not decode; kNotSupported for a
// format IsConvertible() rejects.
Result<void> ConvertFrame(const PixelLayout& layout, std::span<const uint8_t> data, Image* grey,
                          Image* bgr);

}  // namespace ptzcal::drivers
