// V4L2 streaming capture of a line-laser camera (linux/videodev2.h): QUERYCAP, ENUM_FMT / S_FMT
// (GREY, Y10, Y12, Y16, or YUYV's luma), REQBUFS with MMAP buffers, QBUF / DQBUF driven by poll,
// STREAMON / STREAMOFF. The buffer count is fixed at open; nothing allocates per frame.
//
// Every system call goes through V4l2Calls: the real ones in production (real_v4l2_calls()), an
// emulated camera in the tests (tests/drivers/v4l2_emu.hpp: memfd-backed buffers, so the mmap is
// real), so the tests run the very object code the CLI runs.
//
// Optional, where the device has them: a crop rectangle (else the region is cut in software), the
// frame interval, exposure and gain controls, USERPTR buffers in this process's memory.
//
// Faults: a buffer flagged V4L2_BUF_FLAG_ERROR is counted and requeued, never delivered; a gap in
// the buffer sequence numbers is counted as dropped frames; EAGAIN is a timeout; EIO restarts
// streaming (counted); ENODEV (unplugged) ends the stream with a clear message.
#pragma once

#include <poll.h>
#include <sys/types.h>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "seamstream/optics/laser_line.hpp"

namespace seamstream::drivers {

struct V4l2Calls {
  int (*open)(void* ctx, const char* path, int flags);
  int (*close)(void* ctx, int fd);
  int (*ioctl)(void* ctx, int fd, unsigned long request, void* arg);
  void* (*mmap)(void* ctx, void* addr, std::size_t len, int prot, int flags, int fd, off_t offset);
  int (*munmap)(void* ctx, void* addr, std::size_t len);
  int (*poll)(void* ctx, pollfd* fds, nfds_t n, int timeout_ms);
  void* ctx;
};
/// The kernel's own calls.
const V4l2Calls& real_v4l2_calls();

/// A region of the sensor, in pixels of the negotiated format.
struct V4l2Roi {
  std::uint32_t x = 0, y = 0, width = 0, height = 0;  ///< width 0: the whole frame
};

struct V4l2Config {
  std::string device = "/dev/video0";
  std::uint32_t width = 0, height = 0;  ///< 0: keep the device's
  std::uint32_t fourcc = 0;             ///< 0: the first the device offers of GREY, Y16, Y12, Y10, YUYV
  std::uint32_t buffers = 4;            ///< buffers, fixed at open
  /// The band around the laser line: the device's crop rectangle (VIDIOC_S_SELECTION,
  /// V4L2_SEL_TGT_CROP) where it has one, cut from each frame in software where not.
  V4l2Roi roi;
  double fps = 0.0;            ///< frame rate (VIDIOC_S_PARM time per frame); 0: the device's
  std::int32_t exposure = -1;  ///< V4L2_CID_EXPOSURE_ABSOLUTE (100 us units, auto exposure off); -1: the device's
  std::int32_t gain = -1;      ///< V4L2_CID_GAIN; -1: the device's
  bool userptr = false;        ///< buffers in this process's memory (V4L2_MEMORY_USERPTR); MMAP where refused
};

/// What open() set up, and what it could not (each said in notes, one line each).
struct V4l2Setup {
  std::string crop = "none";      ///< none, device, software
  std::uint32_t origin_x = 0, origin_y = 0;  ///< the delivered frame's first pixel on the sensor
  double fps = 0.0;               ///< the frame rate the device reports (0: it does not say)
  std::string memory = "mmap";    ///< mmap or userptr
  std::vector<std::string> notes;
};

struct V4l2Stats {
  std::uint64_t frames = 0;         ///< delivered
  std::uint64_t error_flagged = 0;  ///< V4L2_BUF_FLAG_ERROR: counted, skipped
  std::uint64_t dropped = 0;        ///< gaps in the sequence numbers
  std::uint64_t timeouts = 0;       ///< poll timeouts and EAGAIN
  std::uint64_t restarts = 0;       ///< EIO: streaming restarted
};

/// A delivered frame: the image (valid during the call), its sequence number and timestamp (ns,
/// the driver's monotonic clock).
using V4l2FrameFn = void (*)(void* ctx, const optics::Image& img, std::uint32_t sequence, std::uint64_t timestamp_ns);

class V4l2Capture {
 public:
  /// Opens, negotiates the format, maps the buffers and starts streaming. Null with *err set.
  static std::unique_ptr<V4l2Capture> open(const V4l2Config& cfg, const V4l2Calls& calls, std::string* err);
  ~V4l2Capture();
  /// Waits up to timeout_ms for the next good frame and hands it to fn. 1: a frame; 0: none yet
  /// (timeout, or a buffer skipped); -1: the stream ended (*err says why: unplugged, ...).
  int next(int timeout_ms, V4l2FrameFn fn, void* ctx, std::string* err);
  const V4l2Stats& stats() const { return st_; }
  const V4l2Setup& setup() const { return setup_; }
  std::uint32_t width() const { return width_; }
  std::uint32_t height() const { return height_; }
  std::uint32_t fourcc() const { return fourcc_; }
  /// The largest sample value of the format (255, 1023, 4095, 65535).
  std::uint32_t max_value() const;

 private:
  V4l2Capture() = default;
  bool restart(std::string* err);
  bool crop(const V4l2Roi& roi, std::size_t* image_bytes, std::string* err);
  // open()'s format steps: the pixel format (the one asked for, or the first the device offers
  // in our order of preference), then set with the size asked for: the geometry kept and the
  // bytes an image takes.
  bool choose_format(const V4l2Config& cfg, std::uint32_t* want, std::string* err);
  bool set_format(const V4l2Config& cfg, std::uint32_t want, std::size_t* image_bytes, std::string* err);
  void frame_rate(double fps);
  bool control(std::uint32_t id, const char* name, std::int32_t value, std::string* err);
  bool buffers(std::uint32_t count, bool userptr, std::size_t image_bytes, std::string* err);
  V4l2Calls k_{};
  int fd_ = -1;
  std::uint32_t width_ = 0, height_ = 0, row_bytes_ = 0, fourcc_ = 0;
  struct Buffer {
    void* addr = nullptr;
    std::size_t len = 0;
    bool owned = false;  // USERPTR: ours to free
  };
  std::vector<Buffer> bufs_;
  std::uint32_t memory_ = 1;  // V4L2_MEMORY_MMAP
  std::size_t sw_offset_ = 0;  // software crop: the region's first byte in a buffer
  V4l2Setup setup_;
  std::string dev_;
  bool streaming_ = false, have_seq_ = false;
  std::uint32_t last_seq_ = 0;
  V4l2Stats st_{};
};

/// "GREY", "Y16 ", ... as text.
std::string fourcc_name(std::uint32_t f);

}  // namespace seamstream::drivers
