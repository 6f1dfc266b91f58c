// V4L2 capture. See v4l2_capture.hpp.
#include "seamstream/drivers/v4l2_capture.hpp"

#include <fcntl.h>
#include <linux/videodev2.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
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
  std::uint32_t want = 0;
  std::size_t image_bytes = 0;
  if (!c->choose_format(cfg, &want, err) || !c->set_format(cfg, want, &image_bytes, err)) return nullptr;
  if ((cfg.roi.width != 0 || cfg.roi.height != 0) && !c->crop(cfg.roi, &image_bytes, err)) return nullptr;
  if (cfg.fps > 0.0) c->frame_rate(cfg.fps);
  if (cfg.exposure >= 0) {
    v4l2_control manual{V4L2_CID_EXPOSURE_AUTO, V4L2_EXPOSURE_MANUAL};
    (void)k.ioctl(k.ctx, c->fd_, VIDIOC_S_CTRL, &manual);  // where there is an auto mode to leave
    if (!c->control(V4L2_CID_EXPOSURE_ABSOLUTE, "exposure", cfg.exposure, err)) return nullptr;
  }
  if (cfg.gain >= 0 && !c->control(V4L2_CID_GAIN, "gain", cfg.gain, err)) return nullptr;
  if (!c->buffers(cfg.buffers, cfg.userptr, image_bytes, err)) return nullptr;
  if (!c->restart(err)) return nullptr;
  return c;
}

bool V4l2Capture::choose_format(const V4l2Config& cfg, std::uint32_t* want_out, std::string* err) {
  const V4l2Calls& k = k_;
  const std::string& dev = cfg.device;
  std::vector<std::uint32_t> offered;
  for (std::uint32_t i = 0;; ++i) {
    v4l2_fmtdesc d{};
    d.index = i;
    d.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (k.ioctl(k.ctx, fd_, VIDIOC_ENUM_FMT, &d) != 0) break;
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
    return false;
  }
  *want_out = want;
  return true;
}

bool V4l2Capture::set_format(const V4l2Config& cfg, std::uint32_t want, std::size_t* image_bytes, std::string* err) {
  const V4l2Calls& k = k_;
  const std::string& dev = cfg.device;
  v4l2_format f{};
  f.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (k.ioctl(k.ctx, fd_, VIDIOC_G_FMT, &f) != 0) {
    *err = dev + ": " + why("VIDIOC_G_FMT");
    return false;
  }
  f.fmt.pix.pixelformat = want;
  if (cfg.width) f.fmt.pix.width = cfg.width;
  if (cfg.height) f.fmt.pix.height = cfg.height;
  f.fmt.pix.field = V4L2_FIELD_NONE;
  if (k.ioctl(k.ctx, fd_, VIDIOC_S_FMT, &f) != 0) {
    *err = dev + ": the device refused " + fourcc_name(want) + " (" + why("VIDIOC_S_FMT") + ")";
    return false;
  }
  if (f.fmt.pix.pixelformat != want) {
    *err = dev + ": asked for " + fourcc_name(want) + ", the device chose " + fourcc_name(f.fmt.pix.pixelformat);
    return false;
  }
  width_ = f.fmt.pix.width;
  height_ = f.fmt.pix.height;
  row_bytes_ = f.fmt.pix.bytesperline;
  fourcc_ = want;
  dev_ = dev;
  const std::uint32_t bpp = (want == V4L2_PIX_FMT_GREY) ? 1u : 2u;  // YUYV: 2 bytes a pixel, luma first
  if (row_bytes_ < width_ * bpp) row_bytes_ = width_ * bpp;
  *image_bytes = std::max<std::size_t>(f.fmt.pix.sizeimage, std::size_t{row_bytes_} * height_);
  return true;
}

// The device's crop rectangle where it has one (it may adjust it: the one it keeps is said), else
// the region cut from every frame in software. A region outside the frame is an error.
// The device's crop rectangle where it has one (it may adjust it: the one it keeps is said), else
// the region cut from every frame in software. A device that scales its crop to the old frame size
// (the format did not shrink to the rectangle) has its crop put back, and the region is cut in
// software: pixel coordinates stay the sensor's. A region outside the frame is an error.
bool V4l2Capture::crop(const V4l2Roi& roi, std::size_t* image_bytes, std::string* err) {
  const V4l2Calls& k = k_;
  if (roi.width == 0 || roi.height == 0 || roi.x + roi.width > width_ || roi.y + roi.height > height_ ||
      roi.x + roi.width < roi.x || roi.y + roi.height < roi.y) {
    *err = dev_ + ": the region " + std::to_string(roi.x) + "," + std::to_string(roi.y) + "," + std::to_string(roi.width) +
           "," + std::to_string(roi.height) + " is not inside the " + std::to_string(width_) + "x" +
           std::to_string(height_) + " frame";
    return false;
  }
  const std::uint32_t bpp = (fourcc_ == V4L2_PIX_FMT_GREY) ? 1u : 2u;
  v4l2_selection sel{};
  sel.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  sel.target = V4L2_SEL_TGT_CROP;
  sel.r = v4l2_rect{static_cast<std::int32_t>(roi.x), static_cast<std::int32_t>(roi.y), roi.width, roi.height};
  std::string why_not;
  if (k.ioctl(k.ctx, fd_, VIDIOC_S_SELECTION, &sel) == 0 && sel.r.left >= 0 && sel.r.top >= 0) {
    v4l2_format g{};
    g.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (k.ioctl(k.ctx, fd_, VIDIOC_G_FMT, &g) != 0) {
      *err = dev_ + ": " + why("VIDIOC_G_FMT");
      return false;
    }
    if (g.fmt.pix.width == sel.r.width && g.fmt.pix.height == sel.r.height) {  // the format shrank with the crop
      setup_.crop = "device";
      setup_.origin_x = static_cast<std::uint32_t>(sel.r.left);
      setup_.origin_y = static_cast<std::uint32_t>(sel.r.top);
      if (setup_.origin_x != roi.x || setup_.origin_y != roi.y || sel.r.width != roi.width || sel.r.height != roi.height)
        setup_.notes.push_back("the device adjusted the crop to " + std::to_string(sel.r.left) + "," +
                               std::to_string(sel.r.top) + "," + std::to_string(sel.r.width) + "," +
                               std::to_string(sel.r.height));
      width_ = g.fmt.pix.width;
      height_ = g.fmt.pix.height;
      row_bytes_ = std::max(g.fmt.pix.bytesperline, width_ * bpp);
      *image_bytes = std::max<std::size_t>(g.fmt.pix.sizeimage, std::size_t{row_bytes_} * height_);
      return true;
    }
    // It scales the crop to the frame: put its default crop back and cut the region ourselves.
    v4l2_selection def{};
    def.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    def.target = V4L2_SEL_TGT_CROP_DEFAULT;
    if (k.ioctl(k.ctx, fd_, VIDIOC_G_SELECTION, &def) == 0) {
      def.target = V4L2_SEL_TGT_CROP;
      (void)k.ioctl(k.ctx, fd_, VIDIOC_S_SELECTION, &def);
    }
    why_not = "the device scales its crop to " + std::to_string(g.fmt.pix.width) + "x" + std::to_string(g.fmt.pix.height);
  } else {
    why_not = "the device cannot crop (VIDIOC_S_SELECTION: " + std::string(std::strerror(errno)) + ")";
  }
  setup_.crop = "software";
  setup_.origin_x = roi.x;
  setup_.origin_y = roi.y;
  sw_offset_ = std::size_t{roi.y} * row_bytes_ + std::size_t{roi.x} * bpp;
  width_ = roi.width;
  height_ = roi.height;
  setup_.notes.push_back(why_not + ": the region is cut from each frame in software");
  return true;
}

// The frame interval, where the device lets it be set; what it chose is read back.
void V4l2Capture::frame_rate(double fps) {
  const V4l2Calls& k = k_;
  v4l2_streamparm parm{};
  parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (k.ioctl(k.ctx, fd_, VIDIOC_G_PARM, &parm) != 0 || !(parm.parm.capture.capability & V4L2_CAP_TIMEPERFRAME)) {
    setup_.notes.push_back("the device has no frame interval to set: --source ...&fps= ignored");
    return;
  }
  parm.parm.capture.timeperframe = v4l2_fract{1000, static_cast<std::uint32_t>(std::lround(fps * 1000.0))};
  if (k.ioctl(k.ctx, fd_, VIDIOC_S_PARM, &parm) != 0) {
    setup_.notes.push_back(why("VIDIOC_S_PARM") + ": the frame rate is the device's");
    return;
  }
  const v4l2_fract t = parm.parm.capture.timeperframe;
  setup_.fps = t.numerator != 0 ? static_cast<double>(t.denominator) / static_cast<double>(t.numerator) : 0.0;
  if (std::fabs(setup_.fps - fps) > 0.01 * fps)
    setup_.notes.push_back("asked for " + std::to_string(fps) + " frames/s, the device runs " + std::to_string(setup_.fps));
}

// A control the user set: absent is said and skipped (not every camera has it); a value outside
// the device's range is an error naming the range.
bool V4l2Capture::control(std::uint32_t id, const char* name, std::int32_t value, std::string* err) {
  const V4l2Calls& k = k_;
  v4l2_queryctrl q{};
  q.id = id;
  if (k.ioctl(k.ctx, fd_, VIDIOC_QUERYCTRL, &q) != 0 || (q.flags & V4L2_CTRL_FLAG_DISABLED)) {
    setup_.notes.push_back(std::string("the device has no ") + name + " control: " + name + "= ignored");
    return true;
  }
  if (value < q.minimum || value > q.maximum) {
    *err = dev_ + ": " + name + " " + std::to_string(value) + " is outside the device's range " +
           std::to_string(q.minimum) + ".." + std::to_string(q.maximum);
    return false;
  }
  v4l2_control c{id, value};
  if (k.ioctl(k.ctx, fd_, VIDIOC_S_CTRL, &c) != 0) {
    *err = dev_ + ": setting " + name + ": " + why("VIDIOC_S_CTRL");
    return false;
  }
  return true;
}

// The buffers, all at open: USERPTR ones allocated here (page-aligned) where asked and accepted,
// else the driver's, mapped.
bool V4l2Capture::buffers(std::uint32_t count, bool userptr, std::size_t image_bytes, std::string* err) {
  const V4l2Calls& k = k_;
  v4l2_requestbuffers rb{};
  rb.count = count;
  rb.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (userptr) {
    rb.memory = V4L2_MEMORY_USERPTR;
    if (k.ioctl(k.ctx, fd_, VIDIOC_REQBUFS, &rb) == 0 && rb.count != 0) {
      memory_ = V4L2_MEMORY_USERPTR;
      setup_.memory = "userptr";
      const std::size_t page = 4096, len = (image_bytes + page - 1) / page * page;
      bufs_.resize(rb.count);
      for (Buffer& b : bufs_) {
        b = Buffer{std::aligned_alloc(page, len), len, true};
        if (b.addr == nullptr) {
          *err = dev_ + ": no memory for the USERPTR buffers";
          return false;
        }
      }
      return true;
    }
    setup_.notes.push_back("the device takes no USERPTR buffers (" + why("VIDIOC_REQBUFS") + "): MMAP instead");
    rb = v4l2_requestbuffers{};
    rb.count = count;
    rb.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  }
  rb.memory = V4L2_MEMORY_MMAP;
  if (k.ioctl(k.ctx, fd_, VIDIOC_REQBUFS, &rb) != 0 || rb.count == 0) {
    *err = dev_ + ": no MMAP buffers (" + why("VIDIOC_REQBUFS") + ")";
    return false;
  }
  bufs_.resize(rb.count);
  for (std::uint32_t i = 0; i < rb.count; ++i) {
    v4l2_buffer b{};
    b.index = i;
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    if (k.ioctl(k.ctx, fd_, VIDIOC_QUERYBUF, &b) != 0) {
      *err = dev_ + ": " + why("VIDIOC_QUERYBUF");
      return false;
    }
    void* a = k.mmap(k.ctx, nullptr, b.length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_, static_cast<off_t>(b.m.offset));
    if (a == MAP_FAILED) {
      *err = dev_ + ": " + why("mmap");
      return false;
    }
    bufs_[i] = Buffer{a, b.length, false};
  }
  return true;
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
    b.memory = memory_;
    if (memory_ == V4L2_MEMORY_USERPTR) {
      b.m.userptr = reinterpret_cast<unsigned long>(bufs_[i].addr);
      b.length = static_cast<std::uint32_t>(bufs_[i].len);
    }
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
  b.memory = memory_;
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
    const optics::Image img{static_cast<const std::uint8_t*>(bufs_[b.index].addr) + sw_offset_, width_, height_, row_bytes_,
                            static_cast<std::uint8_t>(fourcc_ == V4L2_PIX_FMT_GREY || yuyv ? 1 : 2),
                            static_cast<std::uint8_t>(yuyv ? 2 : 1)};
    const std::uint64_t ts = static_cast<std::uint64_t>(b.timestamp.tv_sec) * 1000000000ull +
                             static_cast<std::uint64_t>(b.timestamp.tv_usec) * 1000ull;
    if (fn) fn(ctx, img, b.sequence, ts);
    ++st_.frames;
    delivered = 1;
  }
  if (memory_ == V4L2_MEMORY_USERPTR && b.index < bufs_.size()) {  // back in as it went in
    b.m.userptr = reinterpret_cast<unsigned long>(bufs_[b.index].addr);
    b.length = static_cast<std::uint32_t>(bufs_[b.index].len);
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
  if (fd_ >= 0) (void)k.close(k.ctx, fd_);  // the driver lets go of USERPTR memory
  for (const Buffer& b : bufs_) {
    if (b.addr == nullptr) continue;
    if (b.owned) std::free(b.addr);
    else (void)k.munmap(k.ctx, b.addr, b.len);
  }
}

}  // namespace seamstream::drivers
