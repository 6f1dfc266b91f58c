// V4L2 capture. See v4l2_capture.hpp.
#include "seamstream/drivers/v4l2_capture.hpp"

#include <fcntl.h>
#include <linux/videodev2.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace seamstream::drivers {

namespace {
int k_open(void*, const char* p, int f) { return ::open(p, f); }
int k_close(void*, int fd) { return ::close(fd); }
int k_ioctl(void*, int fd, unsigned long r, void* a) {
  int e;
  do e = ::ioctl(fd, r, a);
  while (e < 0 && errno == EINTR);
  return e;
}
void* k_mmap(void*, void* a, std::size_t l, int p, int f, int fd, off_t o) { return ::mmap(a, l, p, f, fd, o); }
int k_munmap(void*, void* a, std::size_t l) { return ::munmap(a, l); }
int k_poll(void*, pollfd* f, nfds_t n, int t) { return ::poll(f, n, t); }

const std::uint32_t kPreferred[] = {V4L2_PIX_FMT_GREY, V4L2_PIX_FMT_Y16, V4L2_PIX_FMT_Y12, V4L2_PIX_FMT_Y10, V4L2_PIX_FMT_YUYV};

bool supported(std::uint32_t f) {
  for (std::uint32_t p : kPreferred)
    if (p == f) return true;
  return false;
}
std::string why(const char* what) { return std::string(what) + ": " + std::strerror(errno); }
}  // namespace

const V4l2Calls& real_v4l2_calls() {
  static const V4l2Calls k{k_open, k_close, k_ioctl, k_mmap, k_munmap, k_poll, nullptr};
  return k;
}

std::string fourcc_name(std::uint32_t f) {
  std::string s(4, ' ');
  for (int i = 0; i < 4; ++i) s[static_cast<std::size_t>(i)] = static_cast<char>((f >> (8 * i)) & 0xFF);
  return s;
}

std::uint32_t V4l2Capture::max_value() const {
  switch (fourcc_) {
    case V4L2_PIX_FMT_Y10: return 1023;
    case V4L2_PIX_FMT_Y12: return 4095;
    case V4L2_PIX_FMT_Y16: return 65535;
    default: return 255;
  }
}

std::unique_ptr<V4l2Capture> V4l2Capture::open(const V4l2Config& cfg, const V4l2Calls& calls, std::string* err) {
  auto c = std::unique_ptr<V4l2Capture>(new V4l2Capture());
  c->k_ = calls;
  const V4l2Calls& k = c->k_;
  const std::string& dev = cfg.device;
  c->fd_ = k.open(k.ctx, dev.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
  if (c->fd_ < 0) {
    *err = dev + ": " + (errno == ENOENT ? std::string("no such device (is the camera connected?)") : why("open"));
    return nullptr;
  }
  v4l2_capability cap{};
  if (k.ioctl(k.ctx, c->fd_, VIDIOC_QUERYCAP, &cap) != 0) {
    *err = dev + ": not a V4L2 device (" + why("VIDIOC_QUERYCAP") + ")";
    return nullptr;
  }
  const std::uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
  if (!(caps & V4L2_CAP_VIDEO_CAPTURE) || !(caps & V4L2_CAP_STREAMING)) {
    *err = dev + ": " + reinterpret_cast<const char*>(cap.card) + " cannot stream video capture";
    return nullptr;
  }
  // The format: the one asked for, or the first the device offers in our order of preference.
  std::vector<std::uint32_t> offered;
  for (std::uint32_t i = 0;; ++i) {
    v4l2_fmtdesc d{};
    d.index = i;
    d.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (k.ioctl(k.ctx, c->fd_, VIDIOC_ENUM_FMT, &d) != 0) break;
    offered.push_back(d.pixelformat);
  }
  std::uint32_t want = cfg.fourcc;
  if (want == 0)
    for (std::uint32_t p : kPreferred)
      for (std::uint32_t o : offered)
        if (want == 0 && o == p) want = p;
  bool ok = want != 0 && supported(want);
  bool listed = false;
  for (std::uint32_t o : offered) listed = listed || o == want;
  if (!ok || !listed) {
    std::string list;
    for (std::uint32_t o : offered) list += (list.empty() ? "" : ", ") + fourcc_name(o);
    *err = dev + ": no usable format (" + (want ? fourcc_name(want) + " asked; " : std::string()) + "the device offers " +
           (list.empty() ? std::string("none") : list) + "; seamstream takes GREY, Y10, Y12, Y16, YUYV)";
    return nullptr;
  }
  v4l2_format f{};
  f.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (k.ioctl(k.ctx, c->fd_, VIDIOC_G_FMT, &f) != 0) {
    *err = dev + ": " + why("VIDIOC_G_FMT");
    return nullptr;
  }
  f.fmt.pix.pixelformat = want;
  if (cfg.width) f.fmt.pix.width = cfg.width;
  if (cfg.height) f.fmt.pix.height = cfg.height;
  f.fmt.pix.field = V4L2_FIELD_NONE;
  if (k.ioctl(k.ctx, c->fd_, VIDIOC_S_FMT, &f) != 0) {
    *err = dev + ": the device refused " + fourcc_name(want) + " (" + why("VIDIOC_S_FMT") + ")";
    return nullptr;
  }
  if (f.fmt.pix.pixelformat != want) {
    *err = dev + ": asked for " + fourcc_name(want) + ", the device chose " + fourcc_name(f.fmt.pix.pixelformat);
    return nullptr;
  }
  c->width_ = f.fmt.pix.width;
  c->height_ = f.fmt.pix.height;
  c->row_bytes_ = f.fmt.pix.bytesperline;
  c->fourcc_ = want;
  const std::uint32_t bpp = (want == V4L2_PIX_FMT_GREY) ? 1u : 2u;  // YUYV: 2 bytes a pixel, luma first
  if (c->row_bytes_ < c->width_ * bpp) c->row_bytes_ = c->width_ * bpp;
  v4l2_requestbuffers rb{};
  rb.count = cfg.buffers;
  rb.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  rb.memory = V4L2_MEMORY_MMAP;
  if (k.ioctl(k.ctx, c->fd_, VIDIOC_REQBUFS, &rb) != 0 || rb.count == 0) {
    *err = dev + ": no MMAP buffers (" + why("VIDIOC_REQBUFS") + ")";
    return nullptr;
  }
  c->bufs_.resize(rb.count);
  for (std::uint32_t i = 0; i < rb.count; ++i) {
    v4l2_buffer b{};
    b.index = i;
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    if (k.ioctl(k.ctx, c->fd_, VIDIOC_QUERYBUF, &b) != 0) {
      *err = dev + ": " + why("VIDIOC_QUERYBUF");
      return nullptr;
    }
    void* a = k.mmap(k.ctx, nullptr, b.length, PROT_READ | PROT_WRITE, MAP_SHARED, c->fd_, static_cast<off_t>(b.m.offset));
    if (a == MAP_FAILED) {
      *err = dev + ": " + why("mmap");
      return nullptr;
    }
    c->bufs_[i] = Buffer{a, b.length};
  }
  if (!c->restart(err)) return nullptr;
  return c;
}

// Queues every buffer and starts streaming (again, after EIO).
bool V4l2Capture::restart(std::string* err) {
  const V4l2Calls& k = k_;
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (streaming_) (void)k.ioctl(k.ctx, fd_, VIDIOC_STREAMOFF, &type);
  streaming_ = false;
  for (std::uint32_t i = 0; i < bufs_.size(); ++i) {
    v4l2_buffer b{};
    b.index = i;
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    if (k.ioctl(k.ctx, fd_, VIDIOC_QBUF, &b) != 0) {
      *err = why("VIDIOC_QBUF");
      return false;
    }
  }
  if (k.ioctl(k.ctx, fd_, VIDIOC_STREAMON, &type) != 0) {
    *err = why("VIDIOC_STREAMON");
    return false;
  }
  streaming_ = true;
  have_seq_ = false;
  return true;
}

int V4l2Capture::next(int timeout_ms, V4l2FrameFn fn, void* ctx, std::string* err) {
  const V4l2Calls& k = k_;
  pollfd p{fd_, POLLIN, 0};
  const int pr = k.poll(k.ctx, &p, 1, timeout_ms);
  if (pr < 0) {
    if (errno == EINTR) return 0;
    *err = why("poll");
    return -1;
  }
  if (pr == 0) {
    ++st_.timeouts;
    return 0;
  }
  if (p.revents & (POLLERR | POLLHUP)) {
    *err = "the camera stopped streaming (unplugged?)";
    return -1;
  }
  v4l2_buffer b{};
  b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  b.memory = V4L2_MEMORY_MMAP;
  if (k.ioctl(k.ctx, fd_, VIDIOC_DQBUF, &b) != 0) {
    if (errno == EAGAIN) {
      ++st_.timeouts;
      return 0;
    }
    if (errno == EIO) {
      ++st_.restarts;
      return restart(err) ? 0 : -1;
    }
    *err = errno == ENODEV ? std::string("the camera was unplugged (ENODEV)") : why("VIDIOC_DQBUF");
    return -1;
  }
  if (have_seq_ && b.sequence != last_seq_ + 1) st_.dropped += static_cast<std::uint32_t>(b.sequence - last_seq_ - 1);
  have_seq_ = true;
  last_seq_ = b.sequence;
  int delivered = 0;
  if (b.flags & V4L2_BUF_FLAG_ERROR) {
    ++st_.error_flagged;
  } else if (b.index < bufs_.size()) {
    const bool yuyv = fourcc_ == V4L2_PIX_FMT_YUYV;
    const optics::Image img{static_cast<const std::uint8_t*>(bufs_[b.index].addr), width_, height_, row_bytes_,
                            static_cast<std::uint8_t>(fourcc_ == V4L2_PIX_FMT_GREY || yuyv ? 1 : 2),
                            static_cast<std::uint8_t>(yuyv ? 2 : 1)};
    const std::uint64_t ts = static_cast<std::uint64_t>(b.timestamp.tv_sec) * 1000000000ull +
                             static_cast<std::uint64_t>(b.timestamp.tv_usec) * 1000ull;
    if (fn) fn(ctx, img, b.sequence, ts);
    ++st_.frames;
    delivered = 1;
  }
  if (k.ioctl(k.ctx, fd_, VIDIOC_QBUF, &b) != 0) {
    *err = errno == ENODEV ? std::string("the camera was unplugged (ENODEV)") : why("VIDIOC_QBUF");
    return -1;
  }
  return delivered;
}

V4l2Capture::~V4l2Capture() {
  const V4l2Calls& k = k_;
  if (fd_ >= 0 && streaming_) {
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    (void)k.ioctl(k.ctx, fd_, VIDIOC_STREAMOFF, &type);
  }
  for (const Buffer& b : bufs_)
    if (b.addr) (void)k.munmap(k.ctx, b.addr, b.len);
  if (fd_ >= 0) (void)k.close(k.ctx, fd_);
}

}  // namespace seamstream::drivers
