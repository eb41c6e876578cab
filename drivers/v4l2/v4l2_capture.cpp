#include "drivers/v4l2/v4l2_capture.h"

#include <fcntl.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <limits>
#include <span>
#include <thread>

namespace ptzcal::drivers {
namespace {

using Clock = std::chrono::steady_clock;

int64_t MonotonicNowNs() {
  timespec ts{};
  ::clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

bool IsGoneErrno(int err) { return err == ENODEV || err == ENXIO || err == ENOENT; }

std::string SizeText(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

}  // namespace

V4l2Capture::V4l2Capture(V4l2CaptureOptions options, V4l2Io* io)
    : options_(std::move(options)), io_(io != nullptr ? io : &SystemV4l2Io()) {}

V4l2Capture::~V4l2Capture() { Close(); }

std::string V4l2Capture::Name() const { return "v4l2[" + options_.device + "]"; }

Result<void> V4l2Capture::Open() {
  if (state_ == State::kOpen || state_ == State::kStreaming) return {};
  if (options_.buffer_count < 1 || options_.buffer_count > static_cast<int>(VIDEO_MAX_FRAME))
    return MakeError(Errc::kInvalidArgument, "buffer count " + std::to_string(options_.buffer_count) +
                                                 " is outside 1.." + std::to_string(VIDEO_MAX_FRAME));
  if (options_.width < 0 || options_.height < 0)
    return MakeError(Errc::kInvalidArgument, "negative frame size requested");
  auto opened = OpenDevice();
  if (!opened) {
    Teardown();
    state_ = State::kClosed;
    return opened;
  }
  state_ = State::kOpen;
  return {};
}

Result<void> V4l2Capture::OpenDevice() {
  // Non-blocking: a blocking DQBUF on an unplugged camera has been seen never to return.
  const int fd = io_->Open(options_.device, O_RDWR | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    const Errc code = IsGoneErrno(-fd) ? Errc::kDeviceGone : Errc::kIo;
    return MakeError(code, "cannot open " + options_.device, -fd);
  }
  fd_ = fd;

  v4l2_capability cap{};
  if (int r = io_->Ioctl(fd_, VIDIOC_QUERYCAP, &cap); r < 0)
    return MakeError(IsGoneErrno(-r) ? Errc::kDeviceGone : Errc::kNotSupported,
                     options_.device + " is not a V4L2 device (VIDIOC_QUERYCAP failed)", -r);
  card_ = std::string(reinterpret_cast<const char*>(cap.card), strnlen(reinterpret_cast<const char*>(cap.card), sizeof(cap.card)));
  bus_info_ = std::string(reinterpret_cast<const char*>(cap.bus_info),
                          strnlen(reinterpret_cast<const char*>(cap.bus_info), sizeof(cap.bus_info)));
  const uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) != 0 ? cap.device_caps : cap.capabilities;
  if ((caps & V4L2_CAP_VIDEO_CAPTURE) == 0) {
    std::string why = options_.device + " (" + card_ + ") is not a single-planar video capture node";
    if ((caps & V4L2_CAP_META_CAPTURE) != 0) why += "; it is a metadata node, try the camera's other /dev/video node";
    if ((caps & V4L2_CAP_VIDEO_CAPTURE_MPLANE) != 0) why += "; multi-planar capture is not supported";
    return MakeError(Errc::kNotSupported, why);
  }
  if ((caps & V4L2_CAP_STREAMING) == 0)
    return MakeError(Errc::kNotSupported, options_.device + " (" + card_ + ") does not support streaming I/O");

  if (auto r = EnumerateFormats(); !r) return r;
  return NegotiateFormat();
}

Result<void> V4l2Capture::EnumerateFormats() {
  formats_.clear();
  for (uint32_t index = 0; index < 256; ++index) {
    v4l2_fmtdesc desc{};
    desc.index = index;
    desc.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    const int r = io_->Ioctl(fd_, VIDIOC_ENUM_FMT, &desc);
    if (r == -EINVAL) break;  // the end of the list
    if (r < 0)
      return MakeError(IsGoneErrno(-r) ? Errc::kDeviceGone : Errc::kIo, "VIDIOC_ENUM_FMT failed", -r);
    V4l2FormatInfo info;
    info.fourcc = desc.pixelformat;
    info.description = std::string(reinterpret_cast<const char*>(desc.description),
                                   strnlen(reinterpret_cast<const char*>(desc.description), sizeof(desc.description)));
    for (uint32_t si = 0; si < 256; ++si) {
      v4l2_frmsizeenum fs{};
      fs.index = si;
      fs.pixel_format = desc.pixelformat;
      if (io_->Ioctl(fd_, VIDIOC_ENUM_FRAMESIZES, &fs) < 0) break;
      if (fs.type == V4L2_FRMSIZE_TYPE_DISCRETE) {
        info.sizes.emplace_back(static_cast<int>(fs.discrete.width), static_cast<int>(fs.discrete.height));
      } else {
        info.sizes.emplace_back(static_cast<int>(fs.stepwise.max_width), static_cast<int>(fs.stepwise.max_height));
        break;
      }
    }
    formats_.push_back(std::move(info));
  }
  if (formats_.empty())
    return MakeError(Errc::kNotSupported, options_.device + " lists no capture pixel format");
  return {};
}

std::string V4l2Capture::OfferedText() const {
  std::string s;
  for (const auto& f : formats_) {
    if (!s.empty()) s += ", ";
    s += FourccToString(f.fourcc);
    if (!IsConvertible(f.fourcc)) s += " (not convertible)";
    for (const auto& [w, h] : f.sizes) {
      s += ' ';
      s += SizeText(w, h);
    }
  }
  return s;
}

Result<void> V4l2Capture::NegotiateFormat() {
  const V4l2FormatInfo* chosen = nullptr;
  std::pair<int, int> size{0, 0};
  const bool want_size = options_.width > 0 && options_.height > 0;
  auto pick_size = [&](const V4l2FormatInfo& f) {
    std::pair<int, int> best{0, 0};
    int64_t best_score = std::numeric_limits<int64_t>::max();
    for (const auto& s : f.sizes) {
      // Nearest to the wanted size, or the largest when none was asked for.
      const int64_t score = want_size ? std::abs(static_cast<int64_t>(s.first) - options_.width) +
                                            std::abs(static_cast<int64_t>(s.second) - options_.height)
                                      : -static_cast<int64_t>(s.first) * s.second;
      if (score < best_score) {
        best_score = score;
        best = s;
      }
    }
    return best;
  };

  if (options_.fourcc) {
    for (const auto& f : formats_)
      if (f.fourcc == *options_.fourcc) chosen = &f;
    if (chosen == nullptr)
      return MakeError(Errc::kNotSupported, options_.device + " does not offer pixel format " +
                                                FourccToString(*options_.fourcc) + "; it offers " + OfferedText());
    if (!IsConvertible(chosen->fourcc))
      return MakeError(Errc::kNotSupported, "pixel format " + FourccToString(chosen->fourcc) +
                                                " cannot be converted to grey; " + options_.device +
                                                " offers " + OfferedText());
    size = pick_size(*chosen);
  } else {
    // The largest frames first (resolution matters most to calibration), then the format rank.
    int64_t best_area = -1;
    int best_rank = 0;
    for (const auto& f : formats_) {
      const int rank = CalibrationRank(f.fourcc);
      if (rank == 0) continue;
      const auto s = pick_size(f);
      const int64_t area = want_size ? -(std::abs(static_cast<int64_t>(s.first) - options_.width) +
                                         std::abs(static_cast<int64_t>(s.second) - options_.height))
                                     : static_cast<int64_t>(s.first) * s.second;
      if (area > best_area || (area == best_area && rank > best_rank)) {
        best_area = area;
        best_rank = rank;
        chosen = &f;
        size = s;
      }
    }
    if (chosen == nullptr)
      return MakeError(Errc::kNotSupported,
                       options_.device + " offers no pixel format this driver converts: " + OfferedText());
  }
  if (size.first == 0) size = {options_.width > 0 ? options_.width : 640, options_.height > 0 ? options_.height : 480};

  v4l2_format fmt{};
  fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  fmt.fmt.pix.pixelformat = chosen->fourcc;
  fmt.fmt.pix.width = static_cast<uint32_t>(size.first);
  fmt.fmt.pix.height = static_cast<uint32_t>(size.second);
  fmt.fmt.pix.field = V4L2_FIELD_NONE;
  if (int r = io_->Ioctl(fd_, VIDIOC_S_FMT, &fmt); r < 0) {
    if (r == -EINVAL)
      return MakeError(Errc::kNotSupported, options_.device + " refused " + FourccToString(chosen->fourcc) + " " +
                                                SizeText(size.first, size.second) + "; it offers " + OfferedText(),
                       -r);
    return MakeError(IsGoneErrno(-r) ? Errc::kDeviceGone : Errc::kIo, "VIDIOC_S_FMT failed", -r);
  }
  // S_FMT is a negotiation: what the driver answered is what we use.
  if (fmt.fmt.pix.pixelformat != chosen->fourcc)
    return MakeError(Errc::kNotSupported, options_.device + " answered " + FourccToString(fmt.fmt.pix.pixelformat) +
                                              " when asked for " + FourccToString(chosen->fourcc) +
                                              "; it offers " + OfferedText());
  layout_.fourcc = fmt.fmt.pix.pixelformat;
  layout_.width = static_cast<int>(fmt.fmt.pix.width);
  layout_.height = static_cast<int>(fmt.fmt.pix.height);
  layout_.bytes_per_line = fmt.fmt.pix.bytesperline;
  size_image_ = fmt.fmt.pix.sizeimage;
  if (layout_.width <= 0 || layout_.height <= 0)
    return MakeError(Errc::kGarbledReply, "VIDIOC_S_FMT returned an empty frame size");
  if (layout_.bytes_per_line == 0 && CalibrationRank(layout_.fourcc) > 1) {
    // Some drivers leave bytesperline 0 for packed formats; derive it.
    const uint32_t bpp = layout_.fourcc == V4L2_PIX_FMT_GREY || layout_.fourcc == V4L2_PIX_FMT_NV12 ? 1
                         : (layout_.fourcc == V4L2_PIX_FMT_BGR24 || layout_.fourcc == V4L2_PIX_FMT_RGB24) ? 3 : 2;
    layout_.bytes_per_line = bpp * static_cast<uint32_t>(layout_.width);
  }
  return {};
}

Result<void> V4l2Capture::Start() {
  if (state_ == State::kStreaming) return {};
  if (state_ != State::kOpen) return MakeError(Errc::kNotOpen, Name() + " is not open");
  auto r = StartStreaming();
  if (!r) {
    ReleaseBuffers();
    if (r.error().code == Errc::kDeviceGone) {
      Teardown();
      state_ = State::kGone;
      want_streaming_ = true;
    }
    return r;
  }
  want_streaming_ = true;
  state_ = State::kStreaming;
  return {};
}

Result<void> V4l2Capture::StartStreaming() {
  v4l2_requestbuffers req{};
  req.count = static_cast<uint32_t>(options_.buffer_count);
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_MMAP;
  if (int r = io_->Ioctl(fd_, VIDIOC_REQBUFS, &req); r < 0)
    return MakeError(IsGoneErrno(-r) ? Errc::kDeviceGone : Errc::kIo, "VIDIOC_REQBUFS failed", -r);
  if (req.count < static_cast<uint32_t>(options_.buffer_count)) {
    buffers_.resize(req.count);  // so that ReleaseBuffers frees them
    return MakeError(Errc::kNotSupported, options_.device + " granted " + std::to_string(req.count) +
                                              " buffers of the " + std::to_string(options_.buffer_count) +
                                              " requested");
  }
  buffers_.assign(req.count, Buffer{});
  for (uint32_t i = 0; i < req.count; ++i) {
    v4l2_buffer buf{};
    buf.index = i;
    buf.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    buf.memory = V4L2_MEMORY_MMAP;
    if (int r = io_->Ioctl(fd_, VIDIOC_QUERYBUF, &buf); r < 0)
      return MakeError(IsGoneErrno(-r) ? Errc::kDeviceGone : Errc::kIo, "VIDIOC_QUERYBUF " + std::to_string(i) + " failed", -r);
    void* addr = nullptr;
    if (int r = io_->Mmap(fd_, buf.length, static_cast<off_t>(buf.m.offset), &addr); r < 0)
      return MakeError(IsGoneErrno(-r) ? Errc::kDeviceGone : Errc::kIo, "mmap of buffer " + std::to_string(i) + " failed", -r);
    buffers_[i].addr = addr;
    buffers_[i].length = buf.length;
  }
  for (uint32_t i = 0; i < req.count; ++i)
    if (auto r = QueueBuffer(i); !r) return r;
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (int r = io_->Ioctl(fd_, VIDIOC_STREAMON, &type); r < 0)
    return MakeError(IsGoneErrno(-r) ? Errc::kDeviceGone : Errc::kIo, "VIDIOC_STREAMON failed", -r);
  last_sequence_.reset();
  return {};
}

Result<void> V4l2Capture::QueueBuffer(uint32_t index) {
  v4l2_buffer buf{};
  buf.index = index;
  buf.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  buf.memory = V4L2_MEMORY_MMAP;
  if (int r = io_->Ioctl(fd_, VIDIOC_QBUF, &buf); r < 0)
    return MakeError(IsGoneErrno(-r) ? Errc::kDeviceGone : Errc::kIo, "VIDIOC_QBUF " + std::to_string(index) + " failed", -r);
  buffers_[index].queued = true;
  return {};
}

Result<void> V4l2Capture::Stop() {
  if (state_ == State::kGone) {
    want_streaming_ = false;
    return {};
  }
  if (state_ != State::kStreaming) return {};
  want_streaming_ = false;
  ReleaseBuffers();
  state_ = State::kOpen;
  return {};
}

void V4l2Capture::ReleaseBuffers() {
  if (fd_ >= 0 && !buffers_.empty()) {
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    (void)io_->Ioctl(fd_, VIDIOC_STREAMOFF, &type);  // fails with ENODEV after an unplug: fine
  }
  for (auto& b : buffers_)
    if (b.addr != nullptr) (void)io_->Munmap(b.addr, b.length);
  if (fd_ >= 0 && !buffers_.empty()) {
    v4l2_requestbuffers req{};
    req.count = 0;
    req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    req.memory = V4L2_MEMORY_MMAP;
    (void)io_->Ioctl(fd_, VIDIOC_REQBUFS, &req);
  }
  buffers_.clear();
}

void V4l2Capture::Teardown() {
  ReleaseBuffers();
  if (fd_ >= 0) (void)io_->Close(fd_);
  fd_ = -1;
}

void V4l2Capture::Close() {
  Teardown();
  want_streaming_ = false;
  state_ = State::kClosed;
}

Result<void> V4l2Capture::Reopen() {
  const bool stream = want_streaming_;
  Teardown();
  state_ = State::kGone;
  if (auto r = OpenDevice(); !r) {
    Teardown();
    return r;
  }
  state_ = State::kOpen;
  if (stream) {
    if (auto r = Start(); !r) return r;
  }
  ++stats_.reopened;
  return {};
}

Result<Frame> V4l2Capture::GoneError(const std::string& what, int err) {
  // ZoneMinder's lesson: the old mappings belong to the dead fd; tear everything down and reopen.
  Teardown();
  state_ = State::kGone;
  return MakeError(Errc::kDeviceGone, Name() + ": " + what + "; device torn down, will reopen", err);
}

Result<Frame> V4l2Capture::Grab(int timeout_ms) {
  if (timeout_ms < 0) return MakeError(Errc::kInvalidArgument, "negative timeout");
  const auto deadline = Clock::now() + std::chrono::milliseconds(timeout_ms);
  if (state_ == State::kGone) {
    // Re-scan for the node every reopen_interval_ms until it is back or the time is up.
    const bool stream = want_streaming_;
    for (;;) {
      auto r = Reopen();
      if (r) break;
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
      if (r.error().code != Errc::kDeviceGone || left <= 0)
        return MakeError(r.error().code, Name() + " is gone; reopen failed: " + r.error().message, r.error().sys_errno);
      std::this_thread::sleep_for(std::chrono::milliseconds(std::min<int64_t>(left, std::max(1, options_.reopen_interval_ms))));
    }
    if (!stream) return MakeError(Errc::kNotOpen, Name() + " reopened but is not streaming");
  }
  if (state_ != State::kStreaming) return MakeError(Errc::kNotOpen, Name() + " is not streaming");
  for (;;) {
    v4l2_buffer buf{};
    buf.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    buf.memory = V4L2_MEMORY_MMAP;
    const int r = io_->Ioctl(fd_, VIDIOC_DQBUF, &buf);
    if (r < 0) {
      if (r == -EAGAIN) {
        const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
        if (left <= 0)
          return MakeError(Errc::kTimeout, Name() + ": no frame within " + std::to_string(timeout_ms) + " ms");
        short revents = 0;
        const int p = io_->Poll(fd_, POLLIN, static_cast<int>(left), &revents);
        if (p == -EINTR) continue;
        if (p < 0) return MakeError(Errc::kIo, Name() + ": poll failed", -p);
        if (p == 0)
          return MakeError(Errc::kTimeout, Name() + ": no frame within " + std::to_string(timeout_ms) + " ms");
        if ((revents & (POLLERR | POLLHUP)) != 0 && (revents & POLLIN) == 0) {
          // Dequeue once more: it says why (ENODEV after an unplug).
          v4l2_buffer probe{};
          probe.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
          probe.memory = V4L2_MEMORY_MMAP;
          const int q = io_->Ioctl(fd_, VIDIOC_DQBUF, &probe);
          if (q == 0) {
            buf = probe;
          } else if (IsGoneErrno(-q) || (revents & POLLHUP) != 0) {
            return GoneError("poll reported hang-up", q < 0 ? -q : ENODEV);
          } else if (q == -EAGAIN) {
            return MakeError(Errc::kIo, Name() + ": poll reported an error but nothing to dequeue");
          } else {
            return MakeError(Errc::kIo, Name() + ": VIDIOC_DQBUF failed", -q);
          }
        } else {
          continue;
        }
      } else if (r == -EINTR) {
        continue;
      } else if (IsGoneErrno(-r)) {
        return GoneError("VIDIOC_DQBUF: device unplugged", -r);
      } else {
        return MakeError(Errc::kIo, Name() + ": VIDIOC_DQBUF failed", -r);
      }
    }

    if (buf.index >= buffers_.size() || !buffers_[buf.index].queued) continue;  // never queued: ignore
    buffers_[buf.index].queued = false;
    if ((buf.flags & V4L2_BUF_FLAG_ERROR) != 0) {
      ++corrupt_frames_;
      if (auto q = QueueBuffer(buf.index); !q) {
        if (q.error().code == Errc::kDeviceGone) return GoneError("VIDIOC_QBUF: device unplugged", q.error().sys_errno);
        return std::unexpected(q.error());
      }
      continue;
    }

    Frame frame;
    frame.sequence = buf.sequence;
    if (last_sequence_ && buf.sequence > *last_sequence_ + 1) stats_.dropped += buf.sequence - *last_sequence_ - 1;
    last_sequence_ = buf.sequence;
    const bool monotonic = (buf.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC;
    const int64_t ts = static_cast<int64_t>(buf.timestamp.tv_sec) * 1'000'000'000 +
                       static_cast<int64_t>(buf.timestamp.tv_usec) * 1000;
    frame.timestamp_ns = monotonic && ts != 0 ? ts : MonotonicNowNs();

    const size_t used = std::min<size_t>(buf.bytesused, buffers_[buf.index].length);
    auto converted = ConvertFrame(layout_, std::span<const uint8_t>(static_cast<const uint8_t*>(buffers_[buf.index].addr), used),
                                  &frame.grey, options_.produce_bgr ? &frame.bgr : nullptr);
    if (auto q = QueueBuffer(buf.index); !q) {
      if (q.error().code == Errc::kDeviceGone) return GoneError("VIDIOC_QBUF: device unplugged", q.error().sys_errno);
      return std::unexpected(q.error());
    }
    if (!converted) {
      // Some webcams regularly send corrupt MJPEG frames: drop it and take the next.
      ++corrupt_frames_;
      if (Clock::now() >= deadline)
        return MakeError(converted.error().code, Name() + ": " + converted.error().message);
      continue;
    }
    ++stats_.frames;
    return frame;
  }
}

}  // namespace ptzcal::drivers
