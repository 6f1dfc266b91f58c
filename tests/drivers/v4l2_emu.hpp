// An emulated V4L2 camera behind the capture's system-call seam (drivers::V4l2Calls): the ioctls a
// streaming capture uses, answered from frames the test provides, with real memory mapping (the
// buffers live in a memfd, so the capture's mmap is the kernel's), and a fault script per frame.
// Written from the V4L2 API documentation (Documentation/userspace-api/media/v4l/), not from a
// driver: QUERYCAP, ENUM_FMT, G_FMT/S_FMT, REQBUFS, QUERYBUF, QBUF, DQBUF, STREAMON/OFF.
#pragma once

#include <fcntl.h>
#include <linux/videodev2.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cerrno>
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
        f->fmt.pix.width = width;
        f->fmt.pix.height = height;
        f->fmt.pix.bytesperline = width * bpp();
        f->fmt.pix.sizeimage = width * height * bpp();
        return 0;
      }
      case VIDIOC_REQBUFS: {
        auto* r = static_cast<v4l2_requestbuffers*>(arg);
        if (r->memory != V4L2_MEMORY_MMAP) return fail(EINVAL);
        nbufs = r->count;
        buf_bytes = (std::size_t{width} * height * bpp() + 4095) / 4096 * 4096;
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
        if (b->index >= nbufs) return fail(EINVAL);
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
    std::uint8_t* dst = mem + i * buf_bytes;
    const std::vector<std::uint8_t>& src = frames[next_frame++];
    if (fourcc == V4L2_PIX_FMT_YUYV) {
      for (std::size_t p = 0; p < src.size(); ++p) {
        dst[2 * p] = src[p];
        dst[2 * p + 1] = static_cast<std::uint8_t>(p % 2 ? 90 : 160);  // chroma: anything but luma
      }
    } else {
      std::memcpy(dst, src.data(), src.size());
    }
    if (f == Fault::kGap) sequence += 3;  // three frames lost before this one
    *b = v4l2_buffer{};
    b->index = i;
    b->type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b->memory = V4L2_MEMORY_MMAP;
    b->bytesused = static_cast<std::uint32_t>(std::size_t{width} * height * bpp());
    b->sequence = sequence++;
    b->timestamp.tv_sec = static_cast<long>(b->sequence / 100);
    b->timestamp.tv_usec = static_cast<long>(b->sequence % 100) * 10000;
    b->flags = f == Fault::kErrorFlag ? V4L2_BUF_FLAG_ERROR : 0;
    return 0;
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
              auto* x = static_cast<Camera*>(c);
              f->revents = 0;
              if (x->unplugged) {
                f->revents = POLLERR;
                return 1;
              }
              const bool ready = x->streaming && !x->queued.empty() && x->next_frame < x->frames.size();
              if (ready) f->revents = POLLIN;
              return ready ? 1 : 0;
            },
            this};
  }
};

}  // namespace emu
