// An LD_PRELOAD shim that puts the emulated camera (v4l2_emu.hpp) behind a device node, so the
// seamstream binary itself, unchanged, captures from it through the kernel's own system-call entry
// points as glibc exports them (open, close, ioctl, mmap, poll):
//
//   SEAMSTREAM_V4L2_EMU_FRAMES=DIR  LD_PRELOAD=libseamstream_v4l2_shim.so \
//     seamstream run --source 'v4l2:/dev/video-emu?calib=DIR/calib.yml' ...
//
// DIR holds 8-bit PGM frames (sim --frames writes them), served in name order. Optional:
// SEAMSTREAM_V4L2_EMU_DEVICE (the node, default /dev/video-emu) and SEAMSTREAM_V4L2_EMU_CAMERA, a
// comma list of what the camera offers beyond the basics: crop, fps, exposure, gain, userptr; and
// SEAMSTREAM_V4L2_EMU_FAULTS, a fault script (see make_camera).
// Every other path and descriptor goes straight to the real calls. Test tooling only.
#include <dlfcn.h>
#include <poll.h>
#include <sys/mman.h>

#include <algorithm>
#include <cstdarg>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>

#include "seamstream/drivers/pgm_io.hpp"
#include "v4l2_emu.hpp"

namespace {

template <class F>
F real(const char* name) {
  return reinterpret_cast<F>(::dlsym(RTLD_NEXT, name));
}

struct State {
  std::unique_ptr<emu::Camera> cam;
  int fd = -1;  // a real descriptor (a memfd) stands for the node, so the number is never reused
};
State& st() {
  static State s;
  return s;
}

std::string env(const char* n, const char* dflt) {
  const char* v = std::getenv(n);
  return v ? v : dflt;
}

std::unique_ptr<emu::Camera> make_camera() {
  auto cam = std::make_unique<emu::Camera>();
  cam->path = env("SEAMSTREAM_V4L2_EMU_DEVICE", "/dev/video-emu");
  std::vector<std::string> names;
  const std::string dir = env("SEAMSTREAM_V4L2_EMU_FRAMES", "");
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec))
    if (e.path().extension() == ".pgm") names.push_back(e.path().string());
  std::sort(names.begin(), names.end());
  for (const std::string& n : names) {
    seamstream::drivers::Pgm f;
    std::string err;
    if (!seamstream::drivers::read_pgm(n, &f, &err) || f.maxval > 255 ||
        (cam->width != 0 && (f.width != cam->width || f.height != cam->height))) {
      std::fprintf(stderr, "v4l2 shim: %s: not an 8-bit PGM of the first frame's size %s\n", n.c_str(), err.c_str());
      return nullptr;
    }
    cam->width = f.width;
    cam->height = f.height;
    cam->frames.push_back(std::move(f.data));
  }
  const std::string offers = "," + env("SEAMSTREAM_V4L2_EMU_CAMERA", "") + ",";
  const auto has = [&](const char* what) { return offers.find(std::string(",") + what + ",") != std::string::npos; };
  cam->can_crop = has("crop");
  cam->has_frame_interval = has("fps");
  cam->has_exposure = has("exposure");
  cam->has_gain = has("gain");
  cam->takes_userptr = has("userptr");
  // SEAMSTREAM_V4L2_EMU_FAULTS: "N:fault,..." with the N-th DQBUF (from 0) answered by error, gap,
  // eagain, eio or enodev.
  std::string faults = env("SEAMSTREAM_V4L2_EMU_FAULTS", "");
  while (!faults.empty()) {
    const auto comma = faults.find(',');
    const std::string f = faults.substr(0, comma);
    faults = comma == std::string::npos ? std::string() : faults.substr(comma + 1);
    const auto colon = f.find(':');
    if (colon == std::string::npos) continue;
    const auto at = static_cast<std::size_t>(std::strtoul(f.c_str(), nullptr, 10));
    const std::string what = f.substr(colon + 1);
    const emu::Fault kind = what == "error" ? emu::Fault::kErrorFlag
                            : what == "gap"  ? emu::Fault::kGap
                            : what == "eagain" ? emu::Fault::kEagain
                            : what == "eio"  ? emu::Fault::kEio
                            : what == "enodev" ? emu::Fault::kEnodev
                                               : emu::Fault::kNone;
    if (cam->faults.size() <= at) cam->faults.resize(at + 1, emu::Fault::kNone);
    cam->faults[at] = kind;
  }
  return cam;
}

int open_node(const char* path, int flags, mode_t mode, const char* which) {
  if (path != nullptr && path == env("SEAMSTREAM_V4L2_EMU_DEVICE", "/dev/video-emu")) {
    State& s = st();
    if (s.fd >= 0) return errno = EBUSY, -1;
    s.cam = make_camera();
    if (!s.cam || s.cam->frames.empty()) return errno = ENOENT, -1;
    s.fd = ::memfd_create("v4l2-emu-node", MFD_CLOEXEC);
    return s.fd;
  }
  using Open = int (*)(const char*, int, ...);
  return real<Open>(which)(path, flags, mode);
}

}  // namespace

extern "C" {

int open(const char* path, int flags, ...) {
  va_list ap;
  va_start(ap, flags);
  const mode_t mode = (flags & (O_CREAT | O_TMPFILE)) ? static_cast<mode_t>(va_arg(ap, unsigned)) : 0;
  va_end(ap);
  return open_node(path, flags, mode, "open");
}

int open64(const char* path, int flags, ...) {
  va_list ap;
  va_start(ap, flags);
  const mode_t mode = (flags & (O_CREAT | O_TMPFILE)) ? static_cast<mode_t>(va_arg(ap, unsigned)) : 0;
  va_end(ap);
  return open_node(path, flags, mode, "open64");
}

int close(int fd) {
  State& s = st();
  if (fd >= 0 && fd == s.fd) {
    s.cam.reset();
    s.fd = -1;
  }
  return real<int (*)(int)>("close")(fd);
}

int ioctl(int fd, unsigned long req, ...) {
  va_list ap;
  va_start(ap, req);
  void* arg = va_arg(ap, void*);
  va_end(ap);
  State& s = st();
  if (fd >= 0 && fd == s.fd && s.cam) return s.cam->ioctl(req, arg);
  return real<int (*)(int, unsigned long, void*)>("ioctl")(fd, req, arg);
}

void* mmap(void* addr, size_t len, int prot, int flags, int fd, off_t off) {
  State& s = st();
  using Mmap = void* (*)(void*, size_t, int, int, int, off_t);
  if (fd >= 0 && fd == s.fd && s.cam) {  // the node's buffers are the camera's memfd
    ++s.cam->mappings;
    return real<Mmap>("mmap")(addr, len, prot, flags, s.cam->memfd, off);
  }
  return real<Mmap>("mmap")(addr, len, prot, flags, fd, off);
}

void* mmap64(void* addr, size_t len, int prot, int flags, int fd, off_t off) { return mmap(addr, len, prot, flags, fd, off); }

int poll(pollfd* fds, nfds_t n, int timeout) {
  State& s = st();
  if (n == 1 && s.cam && fds[0].fd == s.fd) {
    fds[0].revents = s.cam->revents();
    if (fds[0].revents != 0) return 1;
    // Nothing more to serve: wait as the kernel would, a little at a time.
    std::this_thread::sleep_for(std::chrono::milliseconds(std::min(timeout < 0 ? 10 : timeout, 10)));
    return 0;
  }
  return real<int (*)(pollfd*, nfds_t, int)>("poll")(fds, n, timeout);
}

}  // extern "C"
