#include "tests/support/v4l2/fake_v4l2_io.h"

#include <linux/videodev2.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <time.h>
#include <unistd.h>

#include <jpeglib.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>

namespace ptzcal::testing {
namespace {

constexpr size_t kPage = 4096;

int64_t NowNs() {
  timespec ts{};
  ::clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

void CopyString(uint8_t* dst, size_t n, const std::string& s) {
  std::memset(dst, 0, n);
  std::memcpy(dst, s.data(), std::min(n - 1, s.size()));
}

std::vector<FakeV4l2Format> DefaultFormats() {
  return {{V4L2_PIX_FMT_YUYV, {{640, 480}, {320, 240}}},
          {V4L2_PIX_FMT_MJPEG, {{1280, 720}, {640, 480}}},
          {V4L2_PIX_FMT_NV12, {{640, 480}}}};
}

uint8_t Round8(double v) { return static_cast<uint8_t>(std::clamp(std::lround(v), 0L, 255L)); }

// Full-range analogue YUV of B, G, R (what cv::COLOR_BGR2YUV computes): Y = 0.299 R + 0.587 G +
// 0.114 B, U = 0.492 (B - Y) + 128, V = 0.877 (R - Y) + 128.
void BgrToYuv(const uint8_t* bgr, uint8_t* yuv) {
  const double y = 0.299 * bgr[2] + 0.587 * bgr[1] + 0.114 * bgr[0];
  yuv[0] = Round8(y);
  yuv[1] = Round8(0.492 * (bgr[0] - y) + 128.0);
  yuv[2] = Round8(0.877 * (bgr[2] - y) + 128.0);
}

// A baseline JPEG of `image` (grey or BGR) at the given quality, with libjpeg.
std::vector<uint8_t> EncodeJpeg(const drivers::Image& image, int quality) {
  jpeg_compress_struct cinfo;
  jpeg_error_mgr err;
  cinfo.err = jpeg_std_error(&err);
  jpeg_create_compress(&cinfo);
  unsigned char* buffer = nullptr;
  unsigned long size = 0;
  jpeg_mem_dest(&cinfo, &buffer, &size);
  cinfo.image_width = static_cast<JDIMENSION>(image.width);
  cinfo.image_height = static_cast<JDIMENSION>(image.height);
  cinfo.input_components = image.channels;
  cinfo.in_color_space = image.channels == 1 ? JCS_GRAYSCALE : JCS_EXT_BGR;
  jpeg_set_defaults(&cinfo);
  jpeg_set_quality(&cinfo, quality, TRUE);
  jpeg_start_compress(&cinfo, TRUE);
  while (cinfo.next_scanline < cinfo.image_height) {
    JSAMPROW row = const_cast<uint8_t*>(image.row(static_cast<int>(cinfo.next_scanline)));
    jpeg_write_scanlines(&cinfo, &row, 1);
  }
  jpeg_finish_compress(&cinfo);
  std::vector<uint8_t> out(buffer, buffer + size);
  jpeg_destroy_compress(&cinfo);
  std::free(buffer);
  return out;
}

}  // namespace

drivers::Image FakeTestPattern(uint64_t sequence, int width, int height) {
  drivers::Image m = drivers::Image::Make(width, height, 1);
  for (int r = 0; r < height; ++r) {
    uint8_t* p = m.row(r);
    for (int c = 0; c < width; ++c) p[c] = static_cast<uint8_t>((c + 3 * r + sequence) & 0xFF);
  }
  return m;
}

FakeV4l2Io::FakeV4l2Io(FakeV4l2Options options) : options_(std::move(options)), generator_(FakeTestPattern) {
  if (options_.formats.empty()) options_.formats = DefaultFormats();
  if (options_.device_caps == 0) options_.device_caps = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING;
  for (const auto& c : options_.controls) control_values_[c.id] = c.default_value;
  const auto& f = options_.formats.front();
  FillFormatLocked(f.fourcc, f.sizes.empty() ? 640 : f.sizes.front().first, f.sizes.empty() ? 480 : f.sizes.front().second);
}

FakeV4l2Io::~FakeV4l2Io() {
  for (const auto& [fd, gen] : fds_) ::close(fd);
}

void FakeV4l2Io::FillFormatLocked(uint32_t fourcc, int width, int height) {
  fourcc_ = fourcc;
  width_ = width;
  height_ = height;
  const uint32_t w = static_cast<uint32_t>(width), h = static_cast<uint32_t>(height);
  switch (fourcc) {
    case V4L2_PIX_FMT_GREY: bytes_per_line_ = w; size_image_ = w * h; break;
    case V4L2_PIX_FMT_NV12: bytes_per_line_ = w; size_image_ = w * h * 3 / 2; break;
    case V4L2_PIX_FMT_BGR24:
    case V4L2_PIX_FMT_RGB24: bytes_per_line_ = 3 * w; size_image_ = 3 * w * h; break;
    case V4L2_PIX_FMT_MJPEG:
    case V4L2_PIX_FMT_JPEG: bytes_per_line_ = 0; size_image_ = w * h * 2; break;
    default: bytes_per_line_ = 2 * w; size_image_ = 2 * w * h; break;  // 4:2:2 and unknown
  }
}

bool FakeV4l2Io::FdAliveLocked(int fd) const {
  auto it = fds_.find(fd);
  return it != fds_.end() && it->second == generation_ && present_;
}

int FakeV4l2Io::Open(const std::string& path, int /*flags*/) {
  std::lock_guard lock(mu_);
  ++open_calls_;
  if (path != options_.path || !present_) return -ENOENT;
  const int fd = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  if (fd < 0) return -errno;
  fds_[fd] = generation_;
  return fd;
}

int FakeV4l2Io::Close(int fd) {
  std::lock_guard lock(mu_);
  auto it = fds_.find(fd);
  if (it == fds_.end()) return -EBADF;
  const bool alive = FdAliveLocked(fd);
  fds_.erase(it);
  if (alive && fd == owner_fd_) {
    // The last close of the queue owner releases the queue, as vb2 does.
    streaming_ = false;
    owner_fd_ = -1;
    buffers_.clear();
    queue_order_.clear();
    done_order_.clear();
  }
  ::close(fd);
  return 0;
}

int FakeV4l2Io::Ioctl(int fd, unsigned long request, void* arg) {
  std::lock_guard lock(mu_);
  return IoctlLocked(fd, request, arg);
}

void FakeV4l2Io::EncodeLocked(const drivers::Image& image, std::vector<uint8_t>* out, uint32_t* bytes) {
  const int w = width_, h = height_;
  const bool colour = image.channels == 3;
  drivers::Image grey = image;
  drivers::Image yuv;  // Y, U, V per pixel, for colour images only
  if (colour) {
    grey = drivers::Image::Make(w, h, 1);
    yuv = drivers::Image::Make(w, h, 3);
    for (int r = 0; r < h; ++r)
      for (int c = 0; c < w; ++c) {
        BgrToYuv(image.row(r) + 3 * c, yuv.row(r) + 3 * c);
        // Rec. 601 luma rounded as cv::COLOR_BGR2GRAY does.
        const uint8_t* p = image.row(r) + 3 * c;
        grey.row(r)[c] = static_cast<uint8_t>((4899 * p[2] + 9617 * p[1] + 1868 * p[0] + 8192) >> 14);
      }
  }
  uint8_t* d = out->data();
  switch (fourcc_) {
    case V4L2_PIX_FMT_GREY:
      for (int r = 0; r < h; ++r) std::memcpy(d + r * bytes_per_line_, grey.row(r), w);
      *bytes = size_image_;
      return;
    case V4L2_PIX_FMT_YUYV:
    case V4L2_PIX_FMT_UYVY: {
      const bool yuyv = fourcc_ == V4L2_PIX_FMT_YUYV;
      for (int r = 0; r < h; ++r) {
        uint8_t* row = d + r * bytes_per_line_;
        for (int c = 0; c < w; c += 2) {
          uint8_t u = 128, v = 128;
          if (colour) {
            const uint8_t* a = yuv.row(r) + 3 * c;
            const uint8_t* b = yuv.row(r) + 3 * std::min(c + 1, w - 1);
            u = static_cast<uint8_t>((a[1] + b[1] + 1) / 2);
            v = static_cast<uint8_t>((a[2] + b[2] + 1) / 2);
          }
          const uint8_t y0 = grey.row(r)[c], y1 = grey.row(r)[std::min(c + 1, w - 1)];
          uint8_t* px = row + 2 * c;
          if (yuyv) {
            px[0] = y0; px[1] = u; px[2] = y1; px[3] = v;
          } else {
            px[0] = u; px[1] = y0; px[2] = v; px[3] = y1;
          }
        }
      }
      *bytes = size_image_;
      return;
    }
    case V4L2_PIX_FMT_NV12: {
      for (int r = 0; r < h; ++r) std::memcpy(d + r * bytes_per_line_, grey.row(r), w);
      for (int r = 0; r < h / 2; ++r) {
        uint8_t* row = d + (h + r) * bytes_per_line_;
        for (int c = 0; c < w / 2; ++c) {
          row[2 * c] = colour ? yuv.row(2 * r)[3 * (2 * c) + 1] : 128;
          row[2 * c + 1] = colour ? yuv.row(2 * r)[3 * (2 * c) + 2] : 128;
        }
      }
      *bytes = size_image_;
      return;
    }
    case V4L2_PIX_FMT_BGR24: {
      for (int r = 0; r < h; ++r) {
        uint8_t* row = d + r * bytes_per_line_;
        if (colour) {
          std::memcpy(row, image.row(r), 3 * w);
        } else {
          for (int c = 0; c < w; ++c) std::fill_n(row + 3 * c, 3, grey.row(r)[c]);
        }
      }
      *bytes = size_image_;
      return;
    }
    case V4L2_PIX_FMT_MJPEG:
    case V4L2_PIX_FMT_JPEG: {
      const std::vector<uint8_t> jpeg = EncodeJpeg(image, 95);
      const size_t n = std::min(jpeg.size(), out->size());
      std::memcpy(d, jpeg.data(), n);
      *bytes = static_cast<uint32_t>(n);
      return;
    }
    default:
      std::memset(d, 0, out->size());
      *bytes = size_image_;
      return;
  }
}

bool FakeV4l2Io::ProduceFrameLocked() {
  if (!streaming_ || stalled_ || queue_order_.empty()) return false;
  // Frames that arrive while the application holds every buffer are lost; the count goes on.
  sequence_ += static_cast<uint32_t>(drop_next_);
  drop_next_ = 0;
  const uint32_t index = queue_order_.front();
  queue_order_.erase(queue_order_.begin());
  BufferSlot& b = buffers_[index];
  drivers::Image image = generator_(sequence_, width_, height_);
  if (image.height != height_ || image.width != width_ || (image.channels != 1 && image.channels != 3) ||
      image.pixels.size() != image.row_bytes() * static_cast<size_t>(image.height))
    image = drivers::Image::Make(width_, height_, 1);
  uint32_t bytes = 0;
  EncodeLocked(image, b.memory.get(), &bytes);
  b.bytesused = bytes_used_override_ != 0 ? std::min(bytes_used_override_, size_image_) : bytes;
  b.sequence = sequence_++;
  b.flags = V4L2_BUF_FLAG_MAPPED | V4L2_BUF_FLAG_DONE | V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC | V4L2_BUF_FLAG_TSTAMP_SRC_SOE;
  if (corrupt_next_) {
    b.flags |= V4L2_BUF_FLAG_ERROR;
    corrupt_next_ = false;
  }
  b.timestamp_ns = NowNs();
  b.queued = false;
  b.done = true;
  done_order_.push_back(index);
  ++produced_;
  return true;
}

int FakeV4l2Io::IoctlLocked(int fd, unsigned long request, void* arg) {
  if (fds_.find(fd) == fds_.end()) return -EBADF;
  if (!FdAliveLocked(fd)) return -ENODEV;
  const size_t aligned = (size_image_ + kPage - 1) / kPage * kPage;
  switch (request) {
    case VIDIOC_QUERYCAP: {
      auto* cap = static_cast<v4l2_capability*>(arg);
      std::memset(cap, 0, sizeof(*cap));
      CopyString(cap->driver, sizeof(cap->driver), options_.driver);
      CopyString(cap->card, sizeof(cap->card), options_.card);
      CopyString(cap->bus_info, sizeof(cap->bus_info), options_.bus_info);
      cap->version = (6u << 16) | (1u << 8);
      cap->device_caps = options_.device_caps;
      cap->capabilities = options_.device_caps | V4L2_CAP_DEVICE_CAPS;
      return 0;
    }
    case VIDIOC_ENUM_FMT: {
      auto* d = static_cast<v4l2_fmtdesc*>(arg);
      if (d->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || d->index >= options_.formats.size()) return -EINVAL;
      const uint32_t f = options_.formats[d->index].fourcc;
      d->pixelformat = f;
      d->flags = (f == V4L2_PIX_FMT_MJPEG || f == V4L2_PIX_FMT_JPEG) ? V4L2_FMT_FLAG_COMPRESSED : 0;
      std::string name(4, ' ');
      for (int i = 0; i < 4; ++i) name[i] = static_cast<char>((f >> (8 * i)) & 0xFF);
      CopyString(d->description, sizeof(d->description), "Fake " + name);
      return 0;
    }
    case VIDIOC_ENUM_FRAMESIZES: {
      auto* fs = static_cast<v4l2_frmsizeenum*>(arg);
      for (const auto& f : options_.formats) {
        if (f.fourcc != fs->pixel_format) continue;
        if (fs->index >= f.sizes.size()) return -EINVAL;
        fs->type = V4L2_FRMSIZE_TYPE_DISCRETE;
        fs->discrete.width = static_cast<uint32_t>(f.sizes[fs->index].first);
        fs->discrete.height = static_cast<uint32_t>(f.sizes[fs->index].second);
        return 0;
      }
      return -EINVAL;
    }
    case VIDIOC_G_FMT:
    case VIDIOC_S_FMT: {
      auto* fmt = static_cast<v4l2_format*>(arg);
      if (fmt->type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return -EINVAL;
      if (request == VIDIOC_S_FMT) {
        if (!buffers_.empty() || streaming_) return -EBUSY;
        const FakeV4l2Format* found = nullptr;
        for (const auto& f : options_.formats)
          if (f.fourcc == fmt->fmt.pix.pixelformat) found = &f;
        if (std::find(options_.s_fmt_refuses.begin(), options_.s_fmt_refuses.end(), fmt->fmt.pix.pixelformat) !=
            options_.s_fmt_refuses.end())
          found = nullptr;
        if (found == nullptr) {
          if (options_.s_fmt_einval) return -EINVAL;
          found = &options_.formats.front();
        }
        std::pair<int, int> best = found->sizes.empty() ? std::pair{640, 480} : found->sizes.front();
        int64_t best_d = -1;
        for (const auto& s : found->sizes) {
          const int64_t dd = std::abs(int64_t(s.first) - fmt->fmt.pix.width) + std::abs(int64_t(s.second) - fmt->fmt.pix.height);
          if (best_d < 0 || dd < best_d) {
            best_d = dd;
            best = s;
          }
        }
        FillFormatLocked(found->fourcc, best.first, best.second);
      }
      std::memset(&fmt->fmt.pix, 0, sizeof(fmt->fmt.pix));
      fmt->fmt.pix.pixelformat = fourcc_;
      fmt->fmt.pix.width = static_cast<uint32_t>(width_);
      fmt->fmt.pix.height = static_cast<uint32_t>(height_);
      fmt->fmt.pix.bytesperline = bytes_per_line_;
      fmt->fmt.pix.sizeimage = size_image_;
      fmt->fmt.pix.field = V4L2_FIELD_NONE;
      fmt->fmt.pix.colorspace = V4L2_COLORSPACE_SRGB;
      return 0;
    }
    case VIDIOC_REQBUFS: {
      auto* req = static_cast<v4l2_requestbuffers*>(arg);
      if (req->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || req->memory != V4L2_MEMORY_MMAP) return -EINVAL;
      if (streaming_) return -EBUSY;
      if (owner_fd_ >= 0 && owner_fd_ != fd && !buffers_.empty()) return -EBUSY;
      for (const auto& b : buffers_)
        for (const auto& [addr, m] : mappings_)
          if (m.memory == b.memory) return -EBUSY;  // vb2: buffers still mapped
      buffers_.clear();
      queue_order_.clear();
      done_order_.clear();
      if (req->count == 0) {
        owner_fd_ = -1;
        return 0;
      }
      const uint32_t n = std::min(req->count, options_.max_buffers);
      for (uint32_t i = 0; i < n; ++i) {
        BufferSlot s;
        s.memory = std::make_shared<std::vector<uint8_t>>(aligned, 0);
        buffers_.push_back(std::move(s));
      }
      req->count = n;
      owner_fd_ = fd;
      return 0;
    }
    case VIDIOC_QUERYBUF:
    case VIDIOC_QBUF: {
      auto* b = static_cast<v4l2_buffer*>(arg);
      if (b->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || b->memory != V4L2_MEMORY_MMAP || b->index >= buffers_.size())
        return -EINVAL;
      BufferSlot& s = buffers_[b->index];
      if (request == VIDIOC_QBUF) {
        if (fd != owner_fd_) return -EBUSY;
        if (s.queued || s.done) return -EINVAL;
        s.queued = true;
        queue_order_.push_back(b->index);
      }
      b->length = size_image_;
      b->m.offset = static_cast<uint32_t>(b->index * aligned);
      b->flags = V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC | (s.queued ? V4L2_BUF_FLAG_QUEUED : 0) | (s.done ? V4L2_BUF_FLAG_DONE : 0);
      for (const auto& [addr, m] : mappings_)
        if (m.memory == s.memory) b->flags |= V4L2_BUF_FLAG_MAPPED;
      return 0;
    }
    case VIDIOC_DQBUF: {
      ++dqbuf_calls_;
      auto* b = static_cast<v4l2_buffer*>(arg);
      if (b->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || b->memory != V4L2_MEMORY_MMAP) return -EINVAL;
      if (!streaming_ || fd != owner_fd_) return -EINVAL;
      if (done_order_.empty()) ProduceFrameLocked();
      if (done_order_.empty()) return -EAGAIN;
      const uint32_t index = done_order_.front();
      done_order_.erase(done_order_.begin());
      BufferSlot& s = buffers_[index];
      s.done = false;
      b->index = index;
      b->bytesused = s.bytesused;
      b->flags = s.flags & ~V4L2_BUF_FLAG_DONE;
      b->field = V4L2_FIELD_NONE;
      b->sequence = s.sequence;
      b->timestamp.tv_sec = s.timestamp_ns / 1'000'000'000;
      b->timestamp.tv_usec = (s.timestamp_ns % 1'000'000'000) / 1000;
      b->length = size_image_;
      b->m.offset = static_cast<uint32_t>(index * aligned);
      return 0;
    }
    case VIDIOC_STREAMON:
    case VIDIOC_STREAMOFF: {
      const int type = *static_cast<int*>(arg);
      if (type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return -EINVAL;
      if (owner_fd_ >= 0 && fd != owner_fd_) return -EBUSY;
      if (request == VIDIOC_STREAMON) {
        if (buffers_.empty()) return -EINVAL;
        if (!streaming_) {
          streaming_ = true;
          sequence_ = 0;
        }
        return 0;
      }
      streaming_ = false;
      for (auto& s : buffers_) s.queued = s.done = false;
      queue_order_.clear();
      done_order_.clear();
      return 0;
    }
    case VIDIOC_QUERYCTRL: {
      auto* q = static_cast<v4l2_queryctrl*>(arg);
      const FakeV4l2Control* found = nullptr;
      if ((q->id & V4L2_CTRL_FLAG_NEXT_CTRL) != 0) {
        const uint32_t after = q->id & ~(V4L2_CTRL_FLAG_NEXT_CTRL | V4L2_CTRL_FLAG_NEXT_COMPOUND);
        for (const auto& c : options_.controls)
          if (c.id > after && (found == nullptr || c.id < found->id)) found = &c;
      } else {
        for (const auto& c : options_.controls)
          if (c.id == q->id) found = &c;
      }
      if (found == nullptr) return -EINVAL;
      std::memset(q, 0, sizeof(*q));
      q->id = found->id;
      q->type = V4L2_CTRL_TYPE_INTEGER;
      CopyString(q->name, sizeof(q->name), "Fake control");
      q->minimum = found->minimum;
      q->maximum = found->maximum;
      q->step = found->step;
      q->default_value = found->default_value;
      q->flags = found->flags;
      return 0;
    }
    case VIDIOC_G_CTRL:
    case VIDIOC_S_CTRL: {
      auto* c = static_cast<v4l2_control*>(arg);
      const FakeV4l2Control* found = nullptr;
      for (const auto& k : options_.controls)
        if (k.id == c->id) found = &k;
      if (found == nullptr) return -EINVAL;
      if (request == VIDIOC_G_CTRL) {
        if ((found->flags & V4L2_CTRL_FLAG_WRITE_ONLY) != 0) return -EACCES;
        c->value = control_values_[c->id];
        return 0;
      }
      if ((found->flags & V4L2_CTRL_FLAG_READ_ONLY) != 0) return -EACCES;
      // uvcvideo clamps to the range and rounds to the step.
      int64_t v = std::clamp<int64_t>(c->value, found->minimum, found->maximum);
      const int64_t step = found->step > 0 ? found->step : 1;
      v = found->minimum + (v - found->minimum + step / 2) / step * step;
      if (v > found->maximum) v -= step;
      c->value = static_cast<int32_t>(v);
      if ((found->flags & V4L2_CTRL_FLAG_WRITE_ONLY) == 0) control_values_[c->id] = c->value;
      control_writes_.emplace_back(c->id, c->value);
      return 0;
    }
    default:
      return -ENOTTY;
  }
}

int FakeV4l2Io::Mmap(int fd, size_t length, off_t offset, void** addr) {
  std::lock_guard lock(mu_);
  if (fds_.find(fd) == fds_.end()) return -EBADF;
  if (!FdAliveLocked(fd)) return -ENODEV;
  const size_t aligned = (size_image_ + kPage - 1) / kPage * kPage;
  if (aligned == 0 || static_cast<size_t>(offset) % aligned != 0) return -EINVAL;
  const size_t index = static_cast<size_t>(offset) / aligned;
  if (index >= buffers_.size() || length == 0 || length > aligned) return -EINVAL;
  void* p = buffers_[index].memory->data();
  if (mappings_.count(p) != 0) return -EINVAL;  // one mapping per buffer is all the drivers need
  mappings_[p] = Mapping{buffers_[index].memory, length};
  *addr = p;
  return 0;
}

int FakeV4l2Io::Munmap(void* addr, size_t length) {
  std::lock_guard lock(mu_);
  auto it = mappings_.find(addr);
  if (it == mappings_.end() || it->second.length != length) return -EINVAL;
  mappings_.erase(it);
  return 0;
}

int FakeV4l2Io::Poll(int fd, short events, int timeout_ms, short* revents) {
  auto ready = [&]() -> short {
    if (fds_.find(fd) == fds_.end()) return POLLNVAL;
    if (!FdAliveLocked(fd)) return POLLERR | POLLHUP;
    if (!streaming_ || fd != owner_fd_) return POLLERR;  // vb2: polling a queue that is not streaming
    if (!done_order_.empty() || (!stalled_ && !queue_order_.empty())) return POLLIN | POLLRDNORM;
    return 0;
  };
  {
    std::lock_guard lock(mu_);
    const short r = ready() & static_cast<short>(events | POLLERR | POLLHUP | POLLNVAL);
    if (r != 0) {
      *revents = r;
      return 1;
    }
  }
  // Nothing ready: wait for real, bounded by the timeout (Unplug wakes the wait).
  pollfd pfd{fd, POLLIN, 0};
  const int p = ::poll(&pfd, 1, timeout_ms);
  if (p < 0) return -errno;
  std::lock_guard lock(mu_);
  const short r = ready() & static_cast<short>(events | POLLERR | POLLHUP | POLLNVAL);
  *revents = r;
  return r != 0 ? 1 : 0;
}

void FakeV4l2Io::SetFrameGenerator(FakeFrameGenerator generator) {
  std::lock_guard lock(mu_);
  generator_ = std::move(generator);
}
void FakeV4l2Io::DropFrames(int n) {
  std::lock_guard lock(mu_);
  drop_next_ += n;
}
void FakeV4l2Io::CorruptNextFrame() {
  std::lock_guard lock(mu_);
  corrupt_next_ = true;
}
void FakeV4l2Io::SetStalled(bool stalled) {
  std::lock_guard lock(mu_);
  stalled_ = stalled;
}
void FakeV4l2Io::SetFrameBytesUsed(uint32_t bytes) {
  std::lock_guard lock(mu_);
  bytes_used_override_ = bytes;
}

void FakeV4l2Io::Unplug() {
  std::lock_guard lock(mu_);
  present_ = false;
  for (const auto& [fd, gen] : fds_) {
    if (gen != generation_) continue;
    const uint64_t one = 1;
    (void)!::write(fd, &one, sizeof(one));  // wakes a Poll in progress
  }
  ++generation_;
  streaming_ = false;
  owner_fd_ = -1;
  buffers_.clear();  // the memory lives on in mappings_ until munmap, as the kernel keeps it
  queue_order_.clear();
  done_order_.clear();
}

void FakeV4l2Io::Replug() {
  std::lock_guard lock(mu_);
  present_ = true;
  ++generation_;
  const auto& f = options_.formats.front();
  FillFormatLocked(f.fourcc, f.sizes.empty() ? 640 : f.sizes.front().first, f.sizes.empty() ? 480 : f.sizes.front().second);
  sequence_ = 0;
}

int FakeV4l2Io::OpenFds() const {
  std::lock_guard lock(mu_);
  return static_cast<int>(fds_.size());
}
size_t FakeV4l2Io::MappedBuffers() const {
  std::lock_guard lock(mu_);
  return mappings_.size();
}
size_t FakeV4l2Io::AllocatedBuffers() const {
  std::lock_guard lock(mu_);
  return buffers_.size();
}
bool FakeV4l2Io::Streaming() const {
  std::lock_guard lock(mu_);
  return streaming_;
}
uint64_t FakeV4l2Io::FramesProduced() const {
  std::lock_guard lock(mu_);
  return produced_;
}
uint32_t FakeV4l2Io::CurrentFourcc() const {
  std::lock_guard lock(mu_);
  return fourcc_;
}
int32_t FakeV4l2Io::ControlValue(uint32_t id) const {
  std::lock_guard lock(mu_);
  auto it = control_values_.find(id);
  return it == control_values_.end() ? 0 : it->second;
}
std::vector<std::pair<uint32_t, int32_t>> FakeV4l2Io::ControlWrites() const {
  std::lock_guard lock(mu_);
  return control_writes_;
}
int FakeV4l2Io::OpenCalls() const {
  std::lock_guard lock(mu_);
  return open_calls_;
}
int FakeV4l2Io::DqbufCalls() const {
  std::lock_guard lock(mu_);
  return dqbuf_calls_;
}

}  // namespace ptzcal::testing
