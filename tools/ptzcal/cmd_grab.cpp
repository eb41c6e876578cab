// `ptzcal grab --device /dev/videoN [--format F] [--count N] -o DIR`: captures frames from a V4L2
// camera with V4l2Capture (drivers/v4l2/v4l2_capture.h) and writes them as 8-bit grey PNGs, plus
// grab.json describing the device, the negotiated format and every frame's sequence number and
// timestamp. For bring-up and for collecting calibration frames; docs/hardware.md has the flags.
#include <cerrno>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <span>
#include <string>
#include <tuple>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "drivers/v4l2/pixel_format.h"
#include "drivers/v4l2/v4l2_capture.h"
#include "drivers/common/image_cv.h"
#include "tools/ptzcal/command.h"

namespace ptzcal::tools {
namespace {

void PrintGrabUsage() {
  std::printf(
      "usage: ptzcal grab --device /dev/videoN [--format F] [--count N] -o DIR\n"
      "  --device PATH      V4L2 capture node (required)\n"
      "  --format F         pixel format: YUYV, MJPG, NV12, GREY, UYVY, BGR3, RGB3 (default: the best\n"
      "                     the device offers for calibration)\n"
      "  --width W --height H  frame size wanted (default: the largest offered)\n"
      "  --count N          frames to save (default 1)\n"
      "  --skip N           frames to discard first, while exposure settles (default 5)\n"
      "  --buffers N        mmap buffers (default 4)\n"
      "  --timeout-ms N     longest wait for one frame (default 2000)\n"
      "  --bgr              also save colour frames (frame_NNNNNN_bgr.png)\n"
      "  --list             print what the device offers and exit\n"
      "  -o DIR, --output DIR  output folder (created if missing)\n");
}

std::string JsonEscape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof(buf), "\\u%04x", c);
      out += buf;
    } else {
      out += c;
    }
  }
  return out;
}

int RunGrab(std::span<const std::string> args) {
  ArgParser parser({"bgr", "list", "help"},
                   {"device", "format", "count", "skip", "buffers", "timeout-ms", "width", "height", "output"});
  if (auto e = parser.Parse(args)) {
    std::fprintf(stderr, "ptzcal grab: %s\n", e->c_str());
    return kExitUsage;
  }
  if (parser.Has("help")) {
    PrintGrabUsage();
    return kExitOk;
  }
  std::optional<std::string> out_dir = parser.Get("output");
  const auto& pos = parser.Positionals();
  for (size_t i = 0; i < pos.size(); ++i) {
    if (pos[i] == "-o" && i + 1 < pos.size()) {
      out_dir = pos[++i];
    } else {
      std::fprintf(stderr, "ptzcal grab: unexpected argument '%s'\n", pos[i].c_str());
      return kExitUsage;
    }
  }
  auto device = parser.Get("device");
  if (!device) {
    std::fprintf(stderr, "ptzcal grab: --device /dev/videoN is required\n");
    return kExitUsage;
  }
  drivers::V4l2CaptureOptions o;
  o.device = *device;
  if (auto f = parser.Get("format")) {
    o.fourcc = drivers::FourccFromString(*f);
    if (!o.fourcc) {
      std::fprintf(stderr, "ptzcal grab: --format '%s' is not a fourcc (YUYV, MJPG, NV12, GREY, ...)\n", f->c_str());
      return kExitUsage;
    }
  }
  long count = 1, skip = 5, buffers = 4, timeout_ms = 2000, width = 0, height = 0;
  for (auto [name, value, lo, hi] : {std::tuple{"count", &count, 1L, 1000000L}, std::tuple{"skip", &skip, 0L, 100000L},
                                     std::tuple{"buffers", &buffers, 1L, 32L}, std::tuple{"timeout-ms", &timeout_ms, 1L, 600000L},
                                     std::tuple{"width", &width, 0L, 65535L}, std::tuple{"height", &height, 0L, 65535L}}) {
    if (auto e = parser.GetInt(name, value)) {
      std::fprintf(stderr, "ptzcal grab: %s\n", e->c_str());
      return kExitUsage;
    }
    if (*value < lo || *value > hi) {
      std::fprintf(stderr, "ptzcal grab: --%s must be %ld..%ld\n", name, lo, hi);
      return kExitUsage;
    }
  }
  o.width = static_cast<int>(width);
  o.height = static_cast<int>(height);
  o.buffer_count = static_cast<int>(buffers);
  o.produce_bgr = parser.Has("bgr");
  const bool list_only = parser.Has("list");
  if (!out_dir && !list_only) {
    std::fprintf(stderr, "ptzcal grab: -o DIR is required\n");
    return kExitUsage;
  }

  drivers::V4l2Capture cap(o);
  if (auto r = cap.Open(); !r) {
    std::fprintf(stderr, "ptzcal grab: %s\n", r.error().ToString().c_str());
    return kExitFailure;
  }
  std::printf("%s: %s (%s)\n", device->c_str(), cap.Card().c_str(), cap.BusInfo().c_str());
  for (const auto& f : cap.OfferedFormats()) {
    std::printf("  %s %-28s", drivers::FourccToString(f.fourcc).c_str(), f.description.c_str());
    for (const auto& [w, h] : f.sizes) std::printf(" %dx%d", w, h);
    std::printf("\n");
  }
  std::printf("using %s %dx%d\n", drivers::FourccToString(cap.PixelFormat()).c_str(), cap.Width(), cap.Height());
  if (list_only) return kExitOk;

  std::error_code ec;
  std::filesystem::create_directories(*out_dir, ec);
  if (ec) {
    std::fprintf(stderr, "ptzcal grab: cannot create %s: %s\n", out_dir->c_str(), ec.message().c_str());
    return kExitFailure;
  }
  if (auto r = cap.Start(); !r) {
    std::fprintf(stderr, "ptzcal grab: %s\n", r.error().ToString().c_str());
    return kExitFailure;
  }
  struct Saved {
    std::string file;
    uint64_t sequence;
    int64_t timestamp_ns;
  };
  std::vector<Saved> saved;
  for (long i = 0; i < skip + count; ++i) {
    auto frame = cap.Grab(static_cast<int>(timeout_ms));
    if (!frame) {
      std::fprintf(stderr, "ptzcal grab: frame %ld: %s\n", i, frame.error().ToString().c_str());
      return kExitFailure;
    }
    if (i < skip) continue;
    char name[64];
    std::snprintf(name, sizeof(name), "frame_%06ld.png", i - skip);
    const std::string path = (std::filesystem::path(*out_dir) / name).string();
    if (!cv::imwrite(path, drivers::AsMat(frame->grey))) {
      std::fprintf(stderr, "ptzcal grab: cannot write %s\n", path.c_str());
      return kExitFailure;
    }
    if (o.produce_bgr) {
      std::snprintf(name, sizeof(name), "frame_%06ld_bgr.png", i - skip);
      if (!cv::imwrite((std::filesystem::path(*out_dir) / name).string(), drivers::AsMat(frame->bgr))) {
        std::fprintf(stderr, "ptzcal grab: cannot write the colour frame\n");
        return kExitFailure;
      }
    }
    saved.push_back({std::filesystem::path(path).filename().string(), frame->sequence, frame->timestamp_ns});
  }
  (void)cap.Stop();
  const auto stats = cap.Stats();

  // grab.json, written to a temporary file and renamed, so a reader never sees half of it.
  const auto json_path = std::filesystem::path(*out_dir) / "grab.json";
  const auto tmp_path = std::filesystem::path(*out_dir) / "grab.json.tmp";
  {
    std::ofstream js(tmp_path);
    js << "{\n  \"device\": \"" << JsonEscape(*device) << "\",\n  \"card\": \"" << JsonEscape(cap.Card())
       << "\",\n  \"bus_info\": \"" << JsonEscape(cap.BusInfo()) << "\",\n  \"format\": \""
       << JsonEscape(drivers::FourccToString(cap.PixelFormat())) << "\",\n  \"width\": " << cap.Width()
       << ",\n  \"height\": " << cap.Height() << ",\n  \"frames_captured\": " << stats.frames
       << ",\n  \"dropped\": " << stats.dropped << ",\n  \"frames\": [";
    for (size_t i = 0; i < saved.size(); ++i)
      js << (i ? "," : "") << "\n    {\"file\": \"" << JsonEscape(saved[i].file) << "\", \"sequence\": " << saved[i].sequence
         << ", \"timestamp_ns\": " << saved[i].timestamp_ns << "}";
    js << "\n  ]\n}\n";
    js.flush();
    if (!js) {
      std::fprintf(stderr, "ptzcal grab: cannot write %s\n", tmp_path.c_str());
      return kExitFailure;
    }
  }
  std::filesystem::rename(tmp_path, json_path, ec);
  if (ec) {
    std::fprintf(stderr, "ptzcal grab: cannot rename %s: %s\n", tmp_path.c_str(), ec.message().c_str());
    return kExitFailure;
  }
  std::printf("saved %zu frames to %s (%llu dropped while capturing)\n", saved.size(), out_dir->c_str(),
              static_cast<unsigned long long>(stats.dropped));
  return kExitOk;
}

RegisterCommand register_grab("grab", "capture frames from a V4L2 camera to PNG files", RunGrab);

}  // namespace
}  // namespace ptzcal::tools
