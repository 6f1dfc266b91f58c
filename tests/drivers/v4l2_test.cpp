// The V4L2 capture (drivers/v4l2_capture) against an emulated camera (v4l2_emu.hpp): the same
// object code the CLI runs. Frames through the camera must give the very scanlines the same
// frames give from memory (run --source v4l2: versus frames:), and every fault is counted.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "seamstream/drivers/frame_profiler.hpp"
#include "v4l2_emu.hpp"

namespace dr = seamstream::drivers;
namespace op = seamstream::optics;

namespace {
constexpr std::uint32_t kW = 160, kH = 100;

std::vector<std::vector<std::uint8_t>> stripe_frames(int n) {
  std::vector<std::vector<std::uint8_t>> f(static_cast<std::size_t>(n), std::vector<std::uint8_t>(kW * kH));
  for (int k = 0; k < n; ++k)
    for (std::uint32_t c = 0; c < kW; ++c) {
      const double centre = 40.0 + 0.1 * c + 2.0 * std::sin(0.3 * k + 0.05 * c);
      for (std::uint32_t r = 0; r < kH; ++r) {
        const double d = (r - centre) / 1.4;
        f[static_cast<std::size_t>(k)][r * kW + c] = static_cast<std::uint8_t>(std::lround(10.0 + 190.0 * std::exp(-0.5 * d * d)));
      }
    }
  return f;
}

dr::Calibration calibration() {
  dr::Calibration c;
  c.geometry.camera.fx = c.geometry.camera.fy = 400;
  c.geometry.camera.cx = 80;
  c.geometry.camera.cy = 50;
  c.geometry.camera.k1 = -0.05;
  c.geometry.plane[0] = 0;
  c.geometry.plane[1] = -0.5;
  c.geometry.plane[2] = 0.866;
  c.geometry.plane[3] = -300;
  c.travel_mm_per_frame = 0.5;
  return c;
}

struct Sink {
  dr::FrameProfiler* fp;
  std::vector<std::vector<seamstream::Point>> lines;
  std::vector<std::uint32_t> seqs;
  std::uint64_t k = 0;
  static void on(void* c, const op::Image& img, std::uint32_t seq, std::uint64_t ts) {
    auto* s = static_cast<Sink*>(c);
    const seamstream::Scanline& l = s->fp->profile(img, seq, ts, static_cast<double>(s->k++) * 0.5, 255);
    s->lines.emplace_back(l.points, l.points + l.count);
    s->seqs.push_back(seq);
  }
};

// Everything the camera has, until it has no more (a timeout) or the stream ends.
int drain(dr::V4l2Capture& cap, Sink& s, std::string* end) {
  int idle = 0, r = 0;
  while (idle < 3 && (r = cap.next(0, &Sink::on, &s, end)) >= 0) idle = r == 0 ? idle + 1 : 0;
  return r;
}

bool same(const std::vector<seamstream::Point>& a, const std::vector<seamstream::Point>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (std::memcmp(&a[i], &b[i], sizeof(seamstream::Point)) != 0) return false;
  return true;
}
}  // namespace

TEST(V4l2, CapturedFramesGiveTheSameScanlinesAsTheFramesThemselves) {
  const auto frames = stripe_frames(12);
  for (const std::uint32_t fmt : {std::uint32_t{V4L2_PIX_FMT_GREY}, std::uint32_t{V4L2_PIX_FMT_YUYV}}) {
    emu::Camera cam;
    cam.formats = {V4L2_PIX_FMT_MJPEG, fmt};  // the capture must pick the one it can use
    cam.width = kW;
    cam.height = kH;
    cam.frames = frames;
    std::string err;
    dr::V4l2Config vc;
    vc.device = cam.path;
    auto cap = dr::V4l2Capture::open(vc, cam.calls(), &err);
    ASSERT_TRUE(cap) << err;
    EXPECT_EQ(cap->fourcc(), fmt);
    EXPECT_EQ(cam.mappings, 4);  // four MMAP buffers, mapped by the kernel
    dr::FrameProfiler live(calibration(), kW), direct(calibration(), kW);
    Sink s{&live, {}, {}};
    std::string end;
    drain(*cap, s, &end);
    ASSERT_EQ(s.lines.size(), frames.size());
    EXPECT_EQ(cap->stats().frames, frames.size());
    EXPECT_EQ(cap->stats().dropped + cap->stats().error_flagged + cap->stats().restarts, 0u);
    for (std::size_t k = 0; k < frames.size(); ++k) {
      const op::Image img{frames[k].data(), kW, kH, kW, 1, 1};
      const seamstream::Scanline& l = direct.profile(img, static_cast<std::uint32_t>(k), 0, 0.5 * static_cast<double>(k), 255);
      EXPECT_TRUE(same(s.lines[k], std::vector<seamstream::Point>(l.points, l.points + l.count))) << dr::fourcc_name(fmt) << " frame " << k;
      EXPECT_EQ(s.lines[k].size(), kW);
    }
    cap.reset();
    EXPECT_EQ(cam.mappings, 0);  // every buffer unmapped
    EXPECT_FALSE(cam.streaming);
  }
}

TEST(V4l2, PaddedRowsAndAStrideOfZeroGiveTheSameScanlines) {
  // A driver that pads its rows (bytesperline over width x bytes a pixel; the padding here is
  // bright, so reading it as pixels would move the line) and one that reports bytesperline 0 for
  // tightly packed rows: both give the scanlines of the frames themselves.
  const auto frames = stripe_frames(6);
  struct Layout {
    std::uint32_t fourcc, pad;
    bool no_stride;
  };
  for (const Layout lay : {Layout{V4L2_PIX_FMT_GREY, 24, false}, Layout{V4L2_PIX_FMT_YUYV, 64, false},
                           Layout{V4L2_PIX_FMT_GREY, 0, true}, Layout{V4L2_PIX_FMT_YUYV, 0, true}}) {
    emu::Camera cam;
    cam.formats = {lay.fourcc};
    cam.width = kW;
    cam.height = kH;
    cam.frames = frames;
    cam.row_pad = lay.pad;
    cam.reports_no_stride = lay.no_stride;
    std::string err;
    dr::V4l2Config vc;
    vc.device = cam.path;
    auto cap = dr::V4l2Capture::open(vc, cam.calls(), &err);
    ASSERT_TRUE(cap) << err;
    dr::FrameProfiler live(calibration(), kW), direct(calibration(), kW);
    Sink s{&live, {}, {}};
    std::string end;
    drain(*cap, s, &end);
    ASSERT_EQ(s.lines.size(), frames.size());
    for (std::size_t k = 0; k < frames.size(); ++k) {
      const op::Image img{frames[k].data(), kW, kH, kW, 1, 1};
      const seamstream::Scanline& l = direct.profile(img, static_cast<std::uint32_t>(k), 0, 0.5 * static_cast<double>(k), 255);
      EXPECT_TRUE(same(s.lines[k], std::vector<seamstream::Point>(l.points, l.points + l.count)))
          << dr::fourcc_name(lay.fourcc) << " pad " << lay.pad << " stride 0: " << lay.no_stride << ", frame " << k;
    }
  }
}

TEST(V4l2, FaultsAreCountedAndTheStreamSurvivesOrEndsClearly) {
  emu::Camera cam;
  cam.width = kW;
  cam.height = kH;
  cam.frames = stripe_frames(10);
  using F = emu::Fault;
  cam.faults = {F::kNone, F::kErrorFlag, F::kNone, F::kGap, F::kEagain, F::kNone, F::kEio, F::kNone, F::kNone};
  std::string err;
  dr::V4l2Config vc;
  vc.device = cam.path;
  auto cap = dr::V4l2Capture::open(vc, cam.calls(), &err);
  ASSERT_TRUE(cap) << err;
  dr::FrameProfiler fp(calibration(), kW);
  Sink s{&fp, {}, {}};
  std::string end;
  drain(*cap, s, &end);
  const auto& st = cap->stats();
  EXPECT_EQ(st.error_flagged, 1u);  // never delivered
  EXPECT_EQ(st.dropped, 3u);        // the gap of three
  EXPECT_EQ(st.restarts, 1u);       // EIO: streaming restarted, frames continue
  EXPECT_GE(st.timeouts, 1u);       // EAGAIN
  EXPECT_EQ(st.frames, 9u);         // 10 frames, one flagged
  EXPECT_EQ(s.seqs[1], 2u);         // sequence 1 was the flagged one
  EXPECT_TRUE(end.empty()) << end;
  // Unplugged mid-stream: the capture ends with a clear message.
  emu::Camera gone;
  gone.width = kW;
  gone.height = kH;
  gone.frames = stripe_frames(5);
  gone.faults = {F::kNone, F::kNone, F::kEnodev};
  vc.device = gone.path;
  auto cap2 = dr::V4l2Capture::open(vc, gone.calls(), &err);
  ASSERT_TRUE(cap2) << err;
  Sink s2{&fp, {}, {}};
  EXPECT_EQ(drain(*cap2, s2, &end), -1);
  EXPECT_EQ(s2.lines.size(), 2u);
  EXPECT_NE(end.find("unplugged"), std::string::npos) << end;
}

TEST(V4l2, AFormatTheCameraRefusesOrLacksIsAClearError) {
  emu::Camera cam;
  cam.width = kW;
  cam.height = kH;
  cam.formats = {V4L2_PIX_FMT_MJPEG};
  std::string err;
  dr::V4l2Config vc;
  vc.device = cam.path;
  EXPECT_FALSE(dr::V4l2Capture::open(vc, cam.calls(), &err));
  EXPECT_NE(err.find("the device offers MJPG"), std::string::npos) << err;
  emu::Camera grey;
  grey.width = kW;
  grey.height = kH;
  vc.device = grey.path;
  vc.fourcc = V4L2_PIX_FMT_Y16;  // asked for, not offered
  EXPECT_FALSE(dr::V4l2Capture::open(vc, grey.calls(), &err));
  EXPECT_NE(err.find("Y16"), std::string::npos) << err;
  vc.device = "/dev/video-nothing";
  EXPECT_FALSE(dr::V4l2Capture::open(vc, grey.calls(), &err));
  EXPECT_NE(err.find("no such device"), std::string::npos) << err;
}

// A real camera where the kernel has one (vivid, or a USB camera); this machine has no /dev/video*.
// Skips only when there is no device node; a node that does not open or stream fails.
TEST(V4l2, ARealDeviceStreams) {
  std::string dev;
  for (int i = 0; i < 8 && dev.empty(); ++i)
    if (std::filesystem::exists("/dev/video" + std::to_string(i))) dev = "/dev/video" + std::to_string(i);
  if (dev.empty()) GTEST_SKIP() << "no /dev/video* here (no camera, no vivid module): the emulated camera tests cover the code";
  dr::V4l2Config vc;
  vc.device = dev;
  std::string err;
  auto cap = dr::V4l2Capture::open(vc, dr::real_v4l2_calls(), &err);
  ASSERT_TRUE(cap) << dev << " exists but did not open: " << err;  // a device found that fails is a failure
  int got = 0;
  for (int i = 0; i < 50 && got < 3; ++i) got += cap->next(200, nullptr, nullptr, &err) > 0;
  EXPECT_EQ(got, 3) << err;
}

namespace {
emu::Camera camera_of(const std::vector<std::vector<std::uint8_t>>& frames) {
  emu::Camera cam;
  cam.width = kW;
  cam.height = kH;
  cam.frames = frames;
  return cam;
}
bool has_note(const dr::V4l2Setup& s, const std::string& part) {
  for (const std::string& n : s.notes)
    if (n.find(part) != std::string::npos) return true;
  return false;
}
}  // namespace

TEST(V4l2, ARegionOfInterestGivesTheSensorsOwnPointsCroppedByTheCameraOrInSoftware) {
  // The stripe lies in rows 36..60 for columns 20..119: the region 20,10,100,60 holds it. Whether
  // the camera crops or the capture cuts the region from full frames, each column's point is the
  // full frame's point of that sensor column (the profiler adds the region's origin back).
  const auto frames = stripe_frames(6);
  dr::FrameProfiler full(calibration(), kW);
  std::vector<std::vector<seamstream::Point>> want;
  for (const auto& f : frames) {
    const seamstream::Scanline& l = full.profile(op::Image{f.data(), kW, kH, kW, 1, 1}, 0, 0, 0.5 * static_cast<double>(want.size()), 255);
    want.emplace_back(l.points, l.points + l.count);
  }
  // A camera that crops; one that crops but scales the crop back to its frame size (put back, cut in
  // software); one that cannot crop.
  for (const int mode : {0, 1, 2}) {
    const bool device = mode == 0;
    emu::Camera cam = camera_of(frames);
    cam.can_crop = mode != 2;
    cam.scales_crop = mode == 1;
    dr::V4l2Config vc;
    vc.device = cam.path;
    vc.roi = dr::V4l2Roi{21, 10, 100, 60};  // an odd left edge: the camera's crop aligns it to 20
    std::string err;
    auto cap = dr::V4l2Capture::open(vc, cam.calls(), &err);
    ASSERT_TRUE(cap) << err;
    const dr::V4l2Setup& su = cap->setup();
    EXPECT_EQ(su.crop, device ? "device" : "software");
    EXPECT_EQ(su.origin_x, device ? 20u : 21u);
    EXPECT_EQ(su.origin_y, 10u);
    EXPECT_TRUE(has_note(su, mode == 0   ? "adjusted the crop to 20,10,100,60"
                             : mode == 1 ? "scales its crop to 160x100: the region is cut from each frame in software"
                                         : "cannot crop"))
        << (su.notes.empty() ? std::string() : su.notes.back());
    if (mode == 1) {
      EXPECT_EQ(cam.crop.width, kW);  // its default crop put back
    }
    EXPECT_EQ(cap->width(), 100u);
    EXPECT_EQ(cap->height(), 60u);
    dr::FrameProfiler fp(calibration(), cap->width());
    fp.set_origin(su.origin_x, su.origin_y);
    Sink s{&fp, {}, {}};
    std::string end;
    drain(*cap, s, &end);
    ASSERT_EQ(s.lines.size(), frames.size());
    for (std::size_t k = 0; k < frames.size(); ++k) {
      ASSERT_EQ(s.lines[k].size(), 100u) << k;
      for (const seamstream::Point& p : s.lines[k]) {
        const seamstream::Point& q = want[k][p.tag];  // the full frame's point of that sensor column
        ASSERT_EQ(q.tag, p.tag);
        EXPECT_NEAR(p.x_mm, q.x_mm, 1e-3);
        EXPECT_NEAR(p.y_mm, q.y_mm, 1e-3);
        EXPECT_NEAR(p.z_mm, q.z_mm, 1e-3);
      }
    }
  }
  // A region outside the frame is an error that names the frame.
  emu::Camera cam = camera_of(frames);
  dr::V4l2Config vc;
  vc.device = cam.path;
  vc.roi = dr::V4l2Roi{100, 0, 100, 10};
  std::string err;
  EXPECT_FALSE(dr::V4l2Capture::open(vc, cam.calls(), &err));
  EXPECT_NE(err.find("is not inside the 160x100 frame"), std::string::npos) << err;
}

TEST(V4l2, FrameRateExposureAndGainAreSetWhereTheCameraHasThemAndSaidWhereNot) {
  const auto frames = stripe_frames(2);
  for (const bool offers : {true, false}) {  // a camera with all three controls, and one with none
    emu::Camera cam = camera_of(frames);
    cam.has_frame_interval = cam.has_exposure = cam.has_gain = offers;
    dr::V4l2Config vc;
    vc.device = cam.path;
    vc.fps = 55.0;
    vc.exposure = 500;
    vc.gain = 12;
    std::string err;
    auto cap = dr::V4l2Capture::open(vc, cam.calls(), &err);
    ASSERT_TRUE(cap) << err;
    if (offers) {
      EXPECT_DOUBLE_EQ(cap->setup().fps, 60.0);  // the camera's nearest
      EXPECT_TRUE(has_note(cap->setup(), "the device runs 60"));
      EXPECT_EQ(cam.exposure, 500);
      EXPECT_EQ(cam.exposure_auto, V4L2_EXPOSURE_MANUAL);  // an absolute exposure needs auto off
      EXPECT_EQ(cam.gain, 12);
    } else {
      EXPECT_TRUE(has_note(cap->setup(), "no frame interval"));
      EXPECT_TRUE(has_note(cap->setup(), "no exposure control"));
      EXPECT_TRUE(has_note(cap->setup(), "no gain control"));
      EXPECT_EQ(cam.exposure, 100);
    }
  }
  emu::Camera cam = camera_of(frames);
  cam.has_exposure = true;
  dr::V4l2Config vc;
  vc.device = cam.path;
  vc.exposure = 20000;
  std::string err;
  EXPECT_FALSE(dr::V4l2Capture::open(vc, cam.calls(), &err));
  EXPECT_NE(err.find("exposure 20000 is outside the device's range 1..10000"), std::string::npos) << err;
}

TEST(V4l2, UserPointerBuffersGiveTheSameFramesAndMapNothing) {
  const auto frames = stripe_frames(8);
  std::vector<std::vector<std::vector<seamstream::Point>>> runs;
  for (const bool takes : {true, false}) {
    emu::Camera cam = camera_of(frames);
    cam.takes_userptr = takes;
    dr::V4l2Config vc;
    vc.device = cam.path;
    vc.userptr = true;
    std::string err;
    auto cap = dr::V4l2Capture::open(vc, cam.calls(), &err);
    ASSERT_TRUE(cap) << err;
    EXPECT_EQ(cap->setup().memory, takes ? "userptr" : "mmap");
    EXPECT_EQ(cam.mappings, takes ? 0 : 4);
    if (!takes) {
      EXPECT_TRUE(has_note(cap->setup(), "no USERPTR buffers"));
    }
    dr::FrameProfiler fp(calibration(), kW);
    Sink s{&fp, {}, {}};
    std::string end;
    drain(*cap, s, &end);
    EXPECT_EQ(s.lines.size(), frames.size());
    runs.push_back(s.lines);
  }
  ASSERT_EQ(runs.size(), 2u);
  for (std::size_t k = 0; k < runs[0].size(); ++k) EXPECT_TRUE(same(runs[0][k], runs[1][k])) << k;
}
