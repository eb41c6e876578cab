#include "drivers/v4l2/pixel_format.h"

#include <linux/videodev2.h>

#include <jpeglib.h>

#include <algorithm>
#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <vector>

namespace ptzcal::drivers {
namespace {

constexpr uint32_t kFourccJpeg = V4L2_PIX_FMT_JPEG;

bool IsJpeg(uint32_t fourcc) { return fourcc == V4L2_PIX_FMT_MJPEG || fourcc == kFourccJpeg; }

uint8_t Clamp8(int v) { return static_cast<uint8_t>(std::clamp(v, 0, 255)); }

// BT.601 studio range (Y in 16..235, Cb and Cr in 16..240 about 128) to B, G, R, in 16.16 fixed
// point: R = 1.164 (Y - 16) + 1.596 Cr', G = 1.164 (Y - 16) - 0.392 Cb' - 0.813 Cr',
// B = 1.164 (Y - 16) + 2.017 Cb'.
void YuvToBgr(int y, int cb, int cr, uint8_t* bgr) {
  const int c = 76284 * (y - 16);
  const int d = cb - 128;
  const int e = cr - 128;
  bgr[0] = Clamp8((c + 132186 * d + 32768) >> 16);
  bgr[1] = Clamp8((c - 25690 * d - 53281 * e + 32768) >> 16);
  bgr[2] = Clamp8((c + 104595 * e + 32768) >> 16);
}

// Rec. 601 luma of gamma-encoded R, G, B (0.299, 0.587, 0.114), rounded.
uint8_t LumaOf(int r, int g, int b) { return static_cast<uint8_t>((4899 * r + 9617 * g + 1868 * b + 8192) >> 14); }

// The Y samples of a packed 4:2:2 frame: every second byte, starting at `first`.
void ExtractLuma422(std::span<const uint8_t> data, const PixelLayout& layout, int first, Image* grey) {
  *grey = Image::Make(layout.width, layout.height, 1);
  for (int r = 0; r < layout.height; ++r) {
    const uint8_t* src = data.data() + static_cast<size_t>(r) * layout.bytes_per_line + first;
    uint8_t* dst = grey->row(r);
    for (int c = 0; c < layout.width; ++c) dst[c] = src[2 * c];
  }
}

void CopyPlane(std::span<const uint8_t> data, size_t bytes_per_line, Image* out) {
  for (int r = 0; r < out->height; ++r)
    std::memcpy(out->row(r), data.data() + static_cast<size_t>(r) * bytes_per_line, out->row_bytes());
}

// libjpeg reports a corrupt stream through error_exit, which must not return: back to the decoder.
struct JpegError {
  jpeg_error_mgr mgr;
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX];
};

void JpegErrorExit(j_common_ptr cinfo) {
  auto* err = reinterpret_cast<JpegError*>(cinfo->err);
  (*cinfo->err->format_message)(cinfo, err->message);
  std::longjmp(err->jump, 1);
}

void JpegSilence(j_common_ptr, int) {}

// Decodes a JPEG into `out` as grey (1 channel) or B, G, R (3). No C++ object with a destructor
// lives between setjmp and a longjmp.
Result<void> DecodeJpeg(std::span<const uint8_t> data, int channels, int expect_w, int expect_h, Image* out) {
  jpeg_decompress_struct cinfo;
  JpegError err;
  cinfo.err = jpeg_std_error(&err.mgr);
  err.mgr.error_exit = JpegErrorExit;
  err.mgr.emit_message = JpegSilence;
  err.message[0] = '\0';
  int width = 0;
  int height = 0;
  if (setjmp(err.jump) != 0) {
    jpeg_destroy_decompress(&cinfo);
    return MakeError(Errc::kGarbledReply, std::string("MJPEG frame does not decode: ") + err.message);
  }
  jpeg_create_decompress(&cinfo);
  jpeg_mem_src(&cinfo, data.data(), static_cast<unsigned long>(data.size()));
  jpeg_read_header(&cinfo, TRUE);
  width = static_cast<int>(cinfo.image_width);
  height = static_cast<int>(cinfo.image_height);
  if (width != expect_w || height != expect_h) {
    jpeg_destroy_decompress(&cinfo);
    return MakeError(Errc::kGarbledReply, "MJPEG frame is " + std::to_string(width) + "x" + std::to_string(height) +
                                              ", format says " + std::to_string(expect_w) + "x" +
                                              std::to_string(expect_h));
  }
  cinfo.out_color_space = channels == 1 ? JCS_GRAYSCALE : JCS_EXT_BGR;
  *out = Image::Make(width, height, channels);
  jpeg_start_decompress(&cinfo);
  while (cinfo.output_scanline < cinfo.output_height) {
    JSAMPROW row = out->row(static_cast<int>(cinfo.output_scanline));
    jpeg_read_scanlines(&cinfo, &row, 1);
  }
  jpeg_finish_decompress(&cinfo);
  jpeg_destroy_decompress(&cinfo);
  return {};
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

Result<void> ConvertFrame(const PixelLayout& layout, std::span<const uint8_t> data, Image* grey,
                          Image* bgr) {
  if (layout.width <= 0 || layout.height <= 0)
    return MakeError(Errc::kInvalidArgument, "frame size " + std::to_string(layout.width) + "x" +
                                                 std::to_string(layout.height) + " is empty");
  if (!IsConvertible(layout.fourcc))
    return MakeError(Errc::kNotSupported, "no conversion from pixel format " + FourccToString(layout.fourcc));

  if (IsJpeg(layout.fourcc)) {
    if (data.empty()) return MakeError(Errc::kGarbledReply, "empty MJPEG frame");
    if (bgr == nullptr) return DecodeJpeg(data, 1, layout.width, layout.height, grey);
    if (auto r = DecodeJpeg(data, 3, layout.width, layout.height, bgr); !r) return r;
    *grey = Image::Make(layout.width, layout.height, 1);
    for (int r = 0; r < layout.height; ++r) {
      const uint8_t* src = bgr->row(r);
      uint8_t* dst = grey->row(r);
      for (int c = 0; c < layout.width; ++c) dst[c] = LumaOf(src[3 * c + 2], src[3 * c + 1], src[3 * c]);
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
  if (bgr != nullptr && layout.fourcc != V4L2_PIX_FMT_BGR24) *bgr = Image::Make(w, h, 3);
  switch (layout.fourcc) {
    case V4L2_PIX_FMT_GREY:
      *grey = Image::Make(w, h, 1);
      CopyPlane(data, bpl, grey);
      if (bgr != nullptr)
        for (int r = 0; r < h; ++r)
          for (int c = 0; c < w; ++c) std::fill_n(bgr->row(r) + 3 * c, 3, grey->row(r)[c]);
      return {};
    case V4L2_PIX_FMT_YUYV:
    case V4L2_PIX_FMT_UYVY: {
      const bool yuyv = layout.fourcc == V4L2_PIX_FMT_YUYV;
      ExtractLuma422(data, layout, yuyv ? 0 : 1, grey);
      if (bgr != nullptr) {
        // Byte offsets within a 4-byte macropixel of two pixels: Y0, Cb, Y1, Cr.
        const int y0 = yuyv ? 0 : 1, cb = yuyv ? 1 : 0, y1 = yuyv ? 2 : 3, cr = yuyv ? 3 : 2;
        for (int r = 0; r < h; ++r) {
          const uint8_t* src = data.data() + static_cast<size_t>(r) * bpl;
          uint8_t* dst = bgr->row(r);
          for (int c = 0; c < w; c += 2) {
            const uint8_t* m = src + 2 * c;
            YuvToBgr(m[y0], m[cb], m[cr], dst + 3 * c);
            if (c + 1 < w) YuvToBgr(m[y1], m[cb], m[cr], dst + 3 * (c + 1));
          }
        }
      }
      return {};
    }
    case V4L2_PIX_FMT_BGR24:
    case V4L2_PIX_FMT_RGB24: {
      const bool is_bgr = layout.fourcc == V4L2_PIX_FMT_BGR24;
      *grey = Image::Make(w, h, 1);
      if (bgr != nullptr) *bgr = Image::Make(w, h, 3);
      for (int r = 0; r < h; ++r) {
        const uint8_t* src = data.data() + static_cast<size_t>(r) * bpl;
        for (int c = 0; c < w; ++c) {
          const uint8_t* p = src + 3 * c;
          const int red = is_bgr ? p[2] : p[0];
          const int blue = is_bgr ? p[0] : p[2];
          grey->row(r)[c] = LumaOf(red, p[1], blue);
          if (bgr != nullptr) {
            uint8_t* d = bgr->row(r) + 3 * c;
            d[0] = static_cast<uint8_t>(blue);
            d[1] = p[1];
            d[2] = static_cast<uint8_t>(red);
          }
        }
      }
      return {};
    }
    case V4L2_PIX_FMT_NV12: {
      *grey = Image::Make(w, h, 1);
      CopyPlane(data, bpl, grey);
      if (bgr != nullptr) {
        // The chroma plane follows h lines of luma: one Cb Cr pair per 2x2 block.
        const uint8_t* chroma = data.data() + static_cast<size_t>(h) * bpl;
        for (int r = 0; r < h; ++r) {
          const uint8_t* crow = chroma + static_cast<size_t>(r / 2) * bpl;
          for (int c = 0; c < w; ++c) {
            const uint8_t* pair = crow + 2 * (c / 2);
            YuvToBgr(grey->row(r)[c], pair[0], pair[1], bgr->row(r) + 3 * c);
          }
        }
      }
      return {};
    }
    default: break;
  }
  return MakeError(Errc::kNotSupported, "no conversion from pixel format " + FourccToString(layout.fourcc));
}

}  // namespace ptzcal::drivers
