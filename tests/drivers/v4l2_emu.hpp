// An emulated V4L2 camera behind the capture's system-call seam (drivers::V4l2Calls): the ioctls a
// streaming capture uses, answered from frames the test provides, with real memory mapping (the
// buffers live in a memfd, so the capture's mmap is the kernel's), and a fault script per frame.
// Written from the V4L2 API documentation (Documentation/userspace-api/media/v4l/), not from a
// driver: QUERYCAP, ENUM_FMT, G_FMT/S_FMT, REQBUFS, QUERYBUF, QBUF, DQBUF, STREAMON/OFF, and where
// the camera is given them: S_SELECTION (crop), G_PARM/S_PARM (frame interval), QUERYCTRL/S_CTRL
// (exposure, gain), USERPTR buffers.
#pragma once

#include <fcntl.h>
#include <linux/videodev2.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <deque>
#include <string>
#include <vector>

#include "seamstream/drivers/v4l2_capture.hpp"

namespace emu {

enum class Fault { kNone, kErrorFlag, kGap, kEagain, kEio, kEnodev };

struct Camera {
  std::string path = "/dev/video-emu";
  std::vector<std::uint32_t> formats = {V4L2_PIX_FMT_GREY};
  std::uint32_t width = 0, height = 0, fourcc = 0;
  std::vector<std::vector<std::uint8_t>> frames;  // 8-bit grey frames, width x height
  std::vector<Fault> faults;                      // by DQBUF count; missing: kNone
  // What the camera offers beyond the basics.
  bool can_crop = false, scales_crop = false, has_frame_interval = false, takes_userptr = false;
  bool has_exposure = false, has_gain = false;
  // Row layout: drivers may pad each row ("bytesperline ... width times bytes per pixel or a larger
  // value required by the hardware"); an old one may leave bytesperline 0 for tightly packed rows.
  std::uint32_t row_pad = 0;
  bool reports_no_stride = false;
  v4l2_rect crop{0, 0, 0, 0};  // width 0: none (the whole sensor)
  v4l2_fract interval{1, 30};
  std::int32_t exposure = 100, gain = 8, exposure_auto = V4L2_EXPOSURE_APERTURE_PRIORITY;
  std::uint32_t memory = V4L2_MEMORY_MMAP;
  std::vector<unsigned long> user;  // USERPTR: the address queued for each index
  static constexpr int kFd = 1234;
  int memfd = -1;
  std::uint8_t* mem = nullptr;
  std::size_t buf_bytes = 0;
  std::uint32_t nbufs = 0;
  std::deque<std::uint32_t> queued;
  bool streaming = false, unplugged = false;
  std::size_t next_frame = 0, dq = 0;
  std::uint32_t sequence = 0;
  int mappings = 0;

  ~Camera() {
    if (mem) ::munmap(mem, buf_bytes * nbufs);
    if (memfd >= 0) ::close(memfd);
  }
  std::uint32_t bpp() const { return fourcc == V4L2_PIX_FMT_GREY ? 1u : 2u; }
  std::uint32_t stride() const { return out_w() * bpp() + row_pad; }
  // A camera that scales its crop to the sensor's size keeps the format (scales_crop): frames of a
  // scaled crop are not emulated, only that the format does not shrink.
  std::uint32_t out_w() const { return crop.width && !scales_crop ? crop.width : width; }
  std::uint32_t out_h() const { return crop.width && !scales_crop ? crop.height : height; }

  int ioctl(unsigned long req, void* arg) {
    if (unplugged) return fail(ENODEV);
    switch (req) {
      case VIDIOC_QUERYCAP: {
        auto* c = static_cast<v4l2_capability*>(arg);
        *c = v4l2_capability{};
        std::strcpy(reinterpret_cast<char*>(c->driver), "emu");
        std::strcpy(reinterpret_cast<char*>(c->card), "emulated line-laser camera");
        c->capabilities = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING | V4L2_CAP_DEVICE_CAPS;
        c->device_caps = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING;
        return 0;
      }
      case VIDIOC_ENUM_FMT: {
        auto* d = static_cast<v4l2_fmtdesc*>(arg);
        if (d->index >= formats.size()) return fail(EINVAL);
        d->pixelformat = formats[d->index];
        return 0;
      }
      case VIDIOC_G_FMT:
      case VIDIOC_S_FMT: {
        auto* f = static_cast<v4l2_format*>(arg);
        if (req == VIDIOC_S_FMT) {
          bool ok = false;
          for (std::uint32_t x : formats) ok = ok || x == f->fmt.pix.pixelformat;
          fourcc = ok ? f->fmt.pix.pixelformat : formats[0];  // as drivers do: the nearest they have
        } else if (fourcc == 0) {
          fourcc = formats[0];
        }
        f->fmt.pix.pixelformat = fourcc;
        f->fmt.pix.width = out_w();
        f->fmt.pix.height = out_h();
        f->fmt.pix.bytesperline = reports_no_stride ? 0 : stride();
        f->fmt.pix.sizeimage = stride() * out_h();
        return 0;
      }
      case VIDIOC_G_SELECTION: {
        auto* sel = static_cast<v4l2_selection*>(arg);
        if (!can_crop) return fail(ENOTTY);
        sel->r = sel->target == V4L2_SEL_TGT_CROP ? crop : v4l2_rect{0, 0, width, height};
        return 0;
      }
      case VIDIOC_S_SELECTION: {
        auto* sel = static_cast<v4l2_selection*>(arg);
        if (!can_crop || sel->target != V4L2_SEL_TGT_CROP) return fail(ENOTTY);
        // As drivers do: the rectangle is clamped into the sensor and aligned (here: to even columns).
        v4l2_rect r = sel->r;
        r.left = std::max(0, r.left) & ~1;
        r.top = std::max(0, r.top);
        r.width = std::min<std::uint32_t>(r.width, width - static_cast<std::uint32_t>(r.left));
        r.height = std::min<std::uint32_t>(r.height, height - static_cast<std::uint32_t>(r.top));
        crop = sel->r = r;
        return 0;
      }
      case VIDIOC_G_PARM:
      case VIDIOC_S_PARM: {
        auto* p = static_cast<v4l2_streamparm*>(arg);
        if (!has_frame_interval) return fail(ENOTTY);
        if (req == VIDIOC_S_PARM) {  // the nearest of 10, 30, 60, 120 frames/s
          const double want = p->parm.capture.timeperframe.numerator
                                  ? static_cast<double>(p->parm.capture.timeperframe.denominator) / p->parm.capture.timeperframe.numerator
                                  : 30.0;
          std::uint32_t best = 10;
          for (std::uint32_t r : {10u, 30u, 60u, 120u})
            if (std::fabs(r - want) < std::fabs(best - want)) best = r;
          interval = v4l2_fract{1, best};
        }
        p->parm.capture.capability = V4L2_CAP_TIMEPERFRAME;
        p->parm.capture.timeperframe = interval;
        return 0;
      }
      case VIDIOC_QUERYCTRL: {
        auto* q = static_cast<v4l2_queryctrl*>(arg);
        if (q->id == V4L2_CID_EXPOSURE_ABSOLUTE && has_exposure) return q->minimum = 1, q->maximum = 10000, 0;
        if (q->id == V4L2_CID_GAIN && has_gain) return q->minimum = 0, q->maximum = 48, 0;
        return fail(EINVAL);
      }
      case VIDIOC_S_CTRL: {
        auto* c = static_cast<v4l2_control*>(arg);
        if (c->id == V4L2_CID_EXPOSURE_AUTO && has_exposure) return exposure_auto = c->value, 0;
        if (c->id == V4L2_CID_EXPOSURE_ABSOLUTE && has_exposure) {
          if (exposure_auto != V4L2_EXPOSURE_MANUAL) return fail(EBUSY);  // inactive while auto
          return exposure = c->value, 0;
        }
        if (c->id == V4L2_CID_GAIN && has_gain) return gain = c->value, 0;
        return fail(EINVAL);
      }
      case VIDIOC_REQBUFS: {
        auto* r = static_cast<v4l2_requestbuffers*>(arg);
        if (r->memory == V4L2_MEMORY_USERPTR && takes_userptr) {
          memory = V4L2_MEMORY_USERPTR;
          nbufs = r->count;
          user.assign(nbufs, 0);
          buf_bytes = std::size_t{stride()} * out_h();
          return 0;
        }
        if (r->memory != V4L2_MEMORY_MMAP) return fail(EINVAL);
        nbufs = r->count;
        buf_bytes = (std::size_t{stride()} * out_h() + 4095) / 4096 * 4096;
        memfd = ::memfd_create("v4l2-emu", 0);
        if (memfd < 0 || ::ftruncate(memfd, static_cast<off_t>(buf_bytes * nbufs)) != 0) return fail(ENOMEM);
        mem = static_cast<std::uint8_t*>(::mmap(nullptr, buf_bytes * nbufs, PROT_READ | PROT_WRITE, MAP_SHARED, memfd, 0));
        return mem == MAP_FAILED ? fail(ENOMEM) : 0;
      }
      case VIDIOC_QUERYBUF: {
        auto* b = static_cast<v4l2_buffer*>(arg);
        if (b->index >= nbufs) return fail(EINVAL);
        b->length = static_cast<std::uint32_t>(buf_bytes);
        b->m.offset = static_cast<std::uint32_t>(b->index * buf_bytes);
        return 0;
      }
      case VIDIOC_QBUF: {
        auto* b = static_cast<v4l2_buffer*>(arg);
        if (b->index >= nbufs || b->memory != memory) return fail(EINVAL);
        if (memory == V4L2_MEMORY_USERPTR) {
          if (b->m.userptr == 0 || b->length < buf_bytes) return fail(EINVAL);
          user[b->index] = b->m.userptr;
        }
        queued.push_back(b->index);
        return 0;
      }
      case VIDIOC_STREAMON: streaming = true; return 0;
      case VIDIOC_STREAMOFF:
        streaming = false;
        queued.clear();
        return 0;
      case VIDIOC_DQBUF: return dqbuf(static_cast<v4l2_buffer*>(arg));
      default: return fail(ENOTTY);
    }
  }

  int dqbuf(v4l2_buffer* b) {
    if (!streaming || queued.empty() || next_frame >= frames.size()) return fail(EAGAIN);
    const Fault f = dq < faults.size() ? faults[dq] : Fault::kNone;
    ++dq;
    if (f == Fault::kEagain) return fail(EAGAIN);
    if (f == Fault::kEio) {  // the stream stops; the application restarts it
      streaming = false;
      queued.clear();
      return fail(EIO);
    }
    if (f == Fault::kEnodev) {
      unplugged = true;
      return fail(ENODEV);
    }
    const std::uint32_t i = queued.front();
    queued.pop_front();
    std::uint8_t* dst = memory == V4L2_MEMORY_USERPTR ? reinterpret_cast<std::uint8_t*>(user[i]) : mem + i * buf_bytes;
    const std::vector<std::uint8_t>& src = frames[next_frame++];
    // The crop rectangle of the sensor's frame, row by row.
    const std::uint32_t x0 = crop.width ? static_cast<std::uint32_t>(crop.left) : 0u;
    const std::uint32_t y0 = crop.width ? static_cast<std::uint32_t>(crop.top) : 0u;
    for (std::uint32_t r = 0; r < out_h(); ++r) {
      const std::uint8_t* row = src.data() + std::size_t{r + y0} * width + x0;
      std::uint8_t* d = dst + std::size_t{r} * stride();
      std::fill(d + std::size_t{out_w()} * bpp(), d + stride(), std::uint8_t{255});  // padding: bright, never a laser line
      for (std::uint32_t c = 0; c < out_w(); ++c) {
        if (fourcc == V4L2_PIX_FMT_YUYV) {
          d[2 * c] = row[c];
          d[2 * c + 1] = static_cast<std::uint8_t>(c % 2 ? 90 : 160);  // chroma: anything but luma
        } else {
          d[c] = row[c];
        }
      }
    }
    if (f == Fault::kGap) sequence += 3;  // three frames lost before this one
    *b = v4l2_buffer{};
    b->index = i;
    b->type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b->memory = memory;
    if (memory == V4L2_MEMORY_USERPTR) b->m.userptr = user[i];
    b->bytesused = static_cast<std::uint32_t>(std::size_t{stride()} * out_h());
    b->sequence = sequence++;
    b->timestamp.tv_sec = static_cast<long>(b->sequence / 100);
    b->timestamp.tv_usec = static_cast<long>(b->sequence % 100) * 10000;
    b->flags = f == Fault::kErrorFlag ? V4L2_BUF_FLAG_ERROR : 0;
    return 0;
  }

  // What poll says of the device: POLLERR once unplugged, POLLIN while a queued buffer can be filled.
  short revents() const {
    if (unplugged) return POLLERR;
    return streaming && !queued.empty() && next_frame < frames.size() ? POLLIN : 0;
  }

  static int fail(int e) {
    errno = e;
    return -1;
  }

  // The seam.
  seamstream::drivers::V4l2Calls calls() {
    return {[](void* c, const char* p, int) {
              auto* x = static_cast<Camera*>(c);
              if (x->path != p) return fail(ENOENT);
              return kFd;
            },
            [](void*, int) { return 0; },
            [](void* c, int fd, unsigned long r, void* a) { return fd == kFd ? static_cast<Camera*>(c)->ioctl(r, a) : fail(EBADF); },
            [](void* c, void* addr, std::size_t len, int prot, int flags, int, off_t off) {
              auto* x = static_cast<Camera*>(c);
              ++x->mappings;
              return ::mmap(addr, len, prot, flags, x->memfd, off);  // the kernel's mapping of the buffer
            },
            [](void* c, void* a, std::size_t l) {
              --static_cast<Camera*>(c)->mappings;
              return ::munmap(a, l);
            },
            [](void* c, pollfd* f, nfds_t, int) {
              f->revents = static_cast<Camera*>(c)->revents();
              return f->revents != 0 ? 1 : 0;
            },
            this};
  }
};

}  // namespace emu
