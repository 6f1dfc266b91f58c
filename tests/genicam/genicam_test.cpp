// The GenICam source (drivers/genicam) against Aravis's own GigE Vision implementation: its fake
// camera on the loopback interface, in this process (ArvGvFakeCamera, with a fill pattern that draws
// a known laser stripe or range values as a pure function of the frame id) or as a subprocess
// (arv-fake-gv-camera-0.8, for packet loss with its drop log and for killing it mid-stream). The CLI
// runs as a subprocess. A fake camera that cannot start is a failure with the reason, never a skip.
#include <arv.h>
#include <execinfo.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "seamstream/drivers/genicam_lines.hpp"
#include "seamstream/drivers/genicam_source.hpp"

namespace dr = seamstream::drivers;

namespace {

// A crash here prints its stack (the process's own and Aravis's threads share it): one test of this
// file crashed once on a fresh clone (2026-12-24, RegionBeyondTheSensorClampedAndSaid at 0.24 s) and
// did not again in 140 runs, so the next one must say where. The signal is raised again: ctest sees it.
void print_stack_and_die(int sig) {
  void* frames[64];
  const int n = backtrace(frames, 64);
  static const char kHead[] = "genicam_test: fatal signal; stack:\n";
  (void)!write(2, kHead, sizeof kHead - 1);
  backtrace_symbols_fd(frames, n, 2);
  signal(sig, SIG_DFL);
  raise(sig);
}
const bool kStackOnCrash = [] {
  signal(SIGSEGV, print_stack_and_die);
  signal(SIGBUS, print_stack_and_die);
  signal(SIGABRT, print_stack_and_die);
  return true;
}();

const std::string kCli = SEAMSTREAM_CLI;
const std::string kData = std::string(SEAMSTREAM_TEST_DATA) + "/genicam";
const std::string kCalib = kData + "/calib_640x128.yml";
const std::string kXml3d = kData + "/fake_profiler_3d.xml";

std::string fresh_serial() {
  static int n = 0;
  return "SS" + std::to_string(getpid() % 100000) + "N" + std::to_string(++n);
}

// A fresh directory; when none can be made the test fails here (an exception gtest reports with
// the reason) rather than write into a /tmp other runs share.
std::string tmpdir() {
  char t[] = "/tmp/ss_genicam_XXXXXX";
  const char* d = mkdtemp(t);
  if (d == nullptr) throw std::runtime_error("mkdtemp " + std::string(t) + ": " + std::strerror(errno));
  return d;
}

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The CLI with args, stdout and stderr captured; its exit code.
int cli(const std::string& args, std::string* out = nullptr, std::string* err = nullptr) {
  const std::string d = tmpdir();
  const int rc = std::system((kCli + " " + args + " >" + d + "/out 2>" + d + "/err").c_str());
  if (out) *out = slurp(d + "/out");
  if (err) *err = slurp(d + "/err");
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

// A child in its own process group that dies with this process: a test ctest kills at its timeout
// must not leave a fake camera holding 127.0.0.1:3956 for every later GenICam test. (The signal
// comes when the forking thread ends: the tests fork from gtest's main thread, which ends with the process.)
pid_t spawn(const std::string& cmd) {
  const pid_t parent = getpid();
  const pid_t p = fork();
  if (p == 0) {
    setpgid(0, 0);
    if (prctl(PR_SET_PDEATHSIG, SIGKILL) != 0 || getppid() != parent) _exit(127);  // the parent died before prctl
    execl("/bin/sh", "sh", "-c", ("exec " + cmd).c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  return p;
}

// Waits up to ms for pid; its exit code, or -1 (still running: killed) / -2 (killed by a signal).
int wait_for(pid_t pid, int ms) {
  for (int i = 0; i < ms / 10; ++i) {
    int st = 0;
    if (waitpid(pid, &st, WNOHANG) == pid) return WIFEXITED(st) ? WEXITSTATUS(st) : -2;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  kill(pid, SIGKILL);
  waitpid(pid, nullptr, 0);
  return -1;
}

// The stripe a test draws: its row per column, a pure function of the frame id.
double stripe_row(std::uint64_t id, std::uint32_t col, std::uint32_t height) {
  return 0.5 * height + 0.3 * height * std::sin(0.013 * col + 0.21 * static_cast<double>(id % 997)) + 0.37 * static_cast<double>(id % 3);
}

void draw_stripe(ArvBuffer* b, void*, guint32, guint32, ArvPixelFormat) {
  size_t n = 0;
  auto* d = static_cast<std::uint8_t*>(const_cast<void*>(arv_buffer_get_data(b, &n)));
  const auto w = static_cast<std::uint32_t>(arv_buffer_get_image_width(b));
  const auto h = static_cast<std::uint32_t>(arv_buffer_get_image_height(b));
  const std::uint64_t id = arv_buffer_get_frame_id(b);
  (void)n;  // the fake camera checked the buffer holds the payload; get_data's size is the last frame's
  for (std::uint32_t c = 0; c < w; ++c) {
    const double r0 = stripe_row(id, c, h);
    const double peak = 120.0 + 10.0 * static_cast<double>((c * 7 + id) % 11);
    for (std::uint32_t r = 0; r < h; ++r) {
      const double dr_ = (r - r0) / 1.6;
      d[std::size_t{r} * w + c] = static_cast<std::uint8_t>(std::lround(6.0 + peak * std::exp(-0.5 * dr_ * dr_)));
    }
  }
}

// Coord3D_C16 range values and Coord3D_ABC32f points, pure functions of (frame id, row, column);
// every 17th column is the invalid value 0.
std::uint16_t range_raw(std::uint64_t id, std::uint32_t r, std::uint32_t c) {
  return c % 17 == 0 ? 0 : static_cast<std::uint16_t>(1000 + (c * 7 + r * 13 + id * 3) % 3000);
}
void abc(std::uint64_t id, std::uint32_t r, std::uint32_t c, float v[3]) {
  v[0] = 0.1f * static_cast<float>(c);
  v[1] = 0.01f * static_cast<float>(r);
  v[2] = c % 17 == 0 ? 0.0f : 20.0f + static_cast<float>(r) + 0.001f * static_cast<float>(id % 1000);
}
void draw_3d(ArvBuffer* b, void*, guint32, guint32, ArvPixelFormat pf) {
  size_t n = 0;
  auto* d = static_cast<std::uint8_t*>(const_cast<void*>(arv_buffer_get_data(b, &n)));
  const auto w = static_cast<std::uint32_t>(arv_buffer_get_image_width(b));
  const auto h = static_cast<std::uint32_t>(arv_buffer_get_image_height(b));
  const std::uint64_t id = arv_buffer_get_frame_id(b);
  const std::size_t bpp = pf == dr::kPixelCoord3dAbc32f ? 12 : 2;
  (void)n;
  for (std::uint32_t r = 0; r < h; ++r)
    for (std::uint32_t c = 0; c < w; ++c) {
      std::uint8_t* p = d + (std::size_t{r} * w + c) * bpp;
      if (bpp == 2) {
        const std::uint16_t v = range_raw(id, r, c);
        std::memcpy(p, &v, 2);
      } else {
        float v[3];
        abc(id, r, c, v);
        std::memcpy(p, v, 12);
      }
    }
}

// A fake camera in this process on "lo", a fresh serial each: no controller left from a case before.
struct FakeCamera {
  ArvGvFakeCamera* gv = nullptr;
  ArvFakeCamera* cam = nullptr;
  std::string serial = fresh_serial();
  explicit FakeCamera(const char* xml = nullptr, ArvFakeCameraFillPattern fill = draw_stripe) {
    gv = xml ? arv_gv_fake_camera_new_full("lo", serial.c_str(), xml) : arv_gv_fake_camera_new("lo", serial.c_str());
    if (gv && arv_gv_fake_camera_is_running(gv)) {
      cam = arv_gv_fake_camera_get_fake_camera(gv);
      arv_fake_camera_set_fill_pattern(cam, fill, nullptr);
    }
  }
  ~FakeCamera() {
    if (gv) g_object_unref(gv);
  }
  bool running() const { return cam != nullptr; }
  void write_float(std::uint32_t address, float v) {
    std::uint32_t bits;
    std::memcpy(&bits, &v, 4);
    const std::uint32_t be = __builtin_bswap32(bits);
    arv_fake_camera_write_memory(cam, address, 4, &be);
  }
};
#define REQUIRE_RUNNING(fc) \
  ASSERT_TRUE((fc).running()) << "Aravis's fake camera did not start on the loopback interface \"lo\" (is lo up, 127.0.0.1:3956 free?)"

// The fake camera as a subprocess (-r: GVSP packets lost per thousand; its drop log on stderr).
struct FakeProcess {
  pid_t pid = -1;
  std::string serial = fresh_serial(), log = tmpdir() + "/fake.log";
  bool up = false;
  explicit FakeProcess(const std::string& extra = "") {
    pid = spawn(std::string(ARV_FAKE_GV_CAMERA) + " -i lo -s " + serial + " " + extra + " >" + log + " 2>&1");
    for (int i = 0; i < 100 && !up; ++i) {  // up when it answers on GVCP
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      for (const auto& d : dr::genicam_list()) up = up || d.serial == serial;
    }
  }
  void kill9() {
    if (pid > 0) {
      kill(pid, SIGKILL);
      waitpid(pid, nullptr, 0);
      pid = -1;
    }
  }
  void stop() {
    if (pid > 0) {
      kill(pid, SIGTERM);
      if (wait_for(pid, 3000) == -1) {}
      pid = -1;
    }
  }
  ~FakeProcess() { kill9(); }
};

nlohmann::json stats_json(const std::string& out) {
  const auto at = out.rfind("\n{");
  return nlohmann::json::parse(at == std::string::npos ? out : out.substr(at + 1), nullptr, false);
}

}  // namespace

// --- no camera needed ---

TEST(GenicamIds, SixteenBitIdsWrapAndGapsAreLosses) {
  dr::FrameIdTracker t;
  std::uint64_t idx = 0;
  EXPECT_EQ(t.next(65533, true, &idx), 0u);
  EXPECT_EQ(idx, 0u);
  EXPECT_EQ(t.next(65534, true, &idx), 0u);
  EXPECT_EQ(t.next(65535, true, &idx), 0u);
  EXPECT_EQ(t.next(1, true, &idx), 0u);  // 0 is never sent: 65535 -> 1 is the next frame
  EXPECT_EQ(idx, 3u);
  EXPECT_EQ(t.next(4, true, &idx), 2u);  // 2 and 3 lost
  EXPECT_EQ(idx, 6u);
  EXPECT_EQ(t.next(4, true, &idx), 0u);  // a duplicate: no loss, no new place
  EXPECT_EQ(idx, 6u);
  EXPECT_EQ(t.next(0, true, &idx), 0u);  // no id (its leader lost): takes 5's place
  EXPECT_EQ(idx, 7u);
  EXPECT_EQ(t.next(6, true, &idx), 0u);
  EXPECT_EQ(t.next(65534, true, &idx), 65527u);  // 7..65533 lost
  EXPECT_EQ(t.next(2, true, &idx), 2u);          // 65535 and 1 lost across the wrap
  EXPECT_EQ(idx, 8u + 65528u + 3u);
  dr::FrameIdTracker w;
  EXPECT_EQ(w.next(70000, false, &idx), 0u);
  EXPECT_EQ(w.next(70005, false, &idx), 4u);
  EXPECT_EQ(idx, 5u);
}

TEST(GenicamChunks, FoundFromTheEndAndBrokenLayoutsRefused) {
  // [image 6][chunk 0x1234: 4 bytes][chunk 0xABCD0001: 8 bytes], each data then id and length (big-endian).
  std::vector<std::uint8_t> b = {9, 9, 9, 9, 9, 9};
  const auto put32 = [&](std::uint32_t v) {
    for (int i = 3; i >= 0; --i) b.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
  };
  put32(0);  // chunk id 0: the image, 6 bytes
  put32(6);
  b.insert(b.end(), {0x00, 0x01, 0x02, 0x03});
  put32(0x1234);
  put32(4);
  b.insert(b.end(), {0, 0, 0, 0, 0, 0, 0x30, 0x39});
  put32(0xABCD0001);
  put32(8);
  const std::uint8_t* d = nullptr;
  std::size_t len = 0;
  std::uint64_t v = 0;
  ASSERT_TRUE(dr::find_chunk(b.data(), b.size(), 0xABCD0001, true, &d, &len));
  ASSERT_EQ(len, 8u);
  ASSERT_TRUE(dr::chunk_integer(d, len, true, &v));
  EXPECT_EQ(v, 12345u);
  ASSERT_TRUE(dr::find_chunk(b.data(), b.size(), 0x1234, true, &d, &len));
  ASSERT_TRUE(dr::chunk_integer(d, len, true, &v));
  EXPECT_EQ(v, 0x00010203u);
  ASSERT_TRUE(dr::find_chunk(b.data(), b.size(), 0, true, &d, &len));
  EXPECT_EQ(d, b.data());
  EXPECT_FALSE(dr::find_chunk(b.data(), b.size(), 0x7777, true, &d, &len));
  // A length reaching before the buffer (by 4 bytes, or far): not a chunk layout.
  std::vector<std::uint8_t> bad = b;
  bad[bad.size() - 1] = static_cast<std::uint8_t>(bad.size() - 4);
  EXPECT_FALSE(dr::find_chunk(bad.data(), bad.size(), 0xABCD0001, true, &d, &len));
  bad[bad.size() - 1] = 200;
  EXPECT_FALSE(dr::find_chunk(bad.data(), bad.size(), 0x1234, true, &d, &len));
  // Little-endian (USB3 Vision) reads the same layout with the other byte order.
  std::vector<std::uint8_t> le = {1, 0, 0, 0, 0x78, 0x56, 0x34, 0x12, 4, 0, 0, 0};
  ASSERT_TRUE(dr::find_chunk(le.data(), le.size(), 0x12345678, false, &d, &len));
  ASSERT_TRUE(dr::chunk_integer(d, len, false, &v));
  EXPECT_EQ(v, 1u);
}

TEST(GenicamChunks, EncoderCountGivesTheTravel) {
  // A 4 x 1 Coord3D_C16 line followed by an encoder chunk (id 0x4E43, 4 bytes, big-endian).
  dr::Scan3dConfig c;
  c.c = {true, 0.5, 10.0};
  c.step_mm = 0.25;
  c.encoder_chunk = 0x4E43;
  c.encoder_mm = 0.01;
  dr::Scan3dLines lines(c, 4);
  const auto frame = [&](std::uint32_t count, std::uint64_t index, bool chunk, std::vector<double>* travel) {
    std::vector<std::uint8_t> b = {10, 0, 20, 0, 30, 0, 40, 0, 0, 0, 0, 0, 0, 0, 0, 8};  // image as chunk 0
    if (chunk) {
      for (int i = 3; i >= 0; --i) b.push_back(static_cast<std::uint8_t>(count >> (8 * i)));
      b.insert(b.end(), {0, 0, 0x4E, 0x43, 0, 0, 0, 4});
    }
    dr::GenicamFrame f;
    f.data = b.data();
    f.bytes = 8;
    f.raw = b.data();
    f.raw_bytes = b.size();
    f.width = 4;
    f.height = 1;
    f.pixel_format = dr::kPixelCoord3dC16;
    f.frame_index = index;
    f.has_chunks = true;
    lines.frame(f, [&](const seamstream::Scanline& l) {
      travel->push_back(l.header.travel_mm);
      EXPECT_FLOAT_EQ(l.points[2].z_mm, 10.0f + 0.5f * 30.0f);
      EXPECT_FLOAT_EQ(l.points[2].x_mm, static_cast<float>(l.header.travel_mm));
    });
  };
  std::vector<double> t;
  frame(5000, 0, true, &t);
  frame(5250, 1, true, &t);
  frame(4900, 2, true, &t);   // the encoder ran back
  frame(0, 7, false, &t);     // no chunk: step_mm x line index
  ASSERT_EQ(t.size(), 4u);
  EXPECT_DOUBLE_EQ(t[0], 0.0);
  EXPECT_DOUBLE_EQ(t[1], 2.5);
  EXPECT_DOUBLE_EQ(t[2], -1.0);
  EXPECT_DOUBLE_EQ(t[3], 0.25 * 7);
  EXPECT_EQ(lines.stats().encoder_lines, 3u);
  EXPECT_EQ(lines.stats().encoder_missing, 1u);
}

// --- against the fake camera ---

// The same frames through gige: and through frames: (recorded by `record --source gige:`) give the
// same cloud byte for byte. Each fake camera starts its 16-bit frame ids at 65401, so 200 frames
// cross the wrap to 1; the stripe is a function of the id, so two fresh cameras send the same frames.
TEST(GenicamFake, GigeAndFramesGiveTheSameCloudByteForByte) {
  const std::string d = tmpdir();
  const std::string q = "gige:127.0.0.1?calib=" + kCalib + "&roi=0,0,640,128&fps=200&count=200";
  std::string out, err;
  {
    FakeCamera fc;
    REQUIRE_RUNNING(fc);
    // record's own --count (the query's count= is the same for it).
    const std::string rq = q.substr(0, q.find("&count="));
    ASSERT_EQ(cli("record --source '" + rq + "' --count 200 --out " + d + "/rec --stats", &out, &err), 0) << err;
    const auto j = stats_json(out);
    ASSERT_FALSE(j.is_discarded()) << out;
    EXPECT_EQ(j["genicam"]["frames_written"], 200);
    EXPECT_EQ(j["genicam"]["frames_lost"], 0) << err;
    EXPECT_EQ(j["genicam"]["frames_incomplete"], 0) << err;
  }
  // frames.csv: the index runs 0..199 while the device's id wraps 65535 -> 1; timestamps rise.
  std::ifstream csv(d + "/rec/frames.csv");
  std::string line;
  std::vector<std::pair<unsigned, unsigned>> rows;
  unsigned long long last_ts = 0;
  while (std::getline(csv, line)) {
    char name[64];
    unsigned seq, id, inc;
    unsigned long long ts;
    if (std::sscanf(line.c_str(), "%63[^,],%u,%llu,%u,%u", name, &seq, &ts, &id, &inc) != 5) continue;
    EXPECT_GT(ts, last_ts);
    last_ts = ts;
    rows.push_back({seq, id});
  }
  ASSERT_EQ(rows.size(), 200u);
  for (unsigned i = 0; i < 200; ++i) {
    EXPECT_EQ(rows[i].first, i);
    EXPECT_EQ(rows[i].second, (65400u + i) % 65535u + 1u);
  }
  {
    FakeCamera fc;
    REQUIRE_RUNNING(fc);
    ASSERT_EQ(cli("run --source '" + q + "' --out " + d + "/live.ply --quiet --stats", &out, &err), 0) << err;
    const auto j = stats_json(out);
    ASSERT_FALSE(j.is_discarded()) << out;
    EXPECT_EQ(j["genicam"]["frames"], 200);
    EXPECT_EQ(j["frames"]["frames"], 200);
    EXPECT_GT(j["frames"]["valid"].get<int>(), 200 * 400) << "the stripe should be found in most columns";
  }
  ASSERT_EQ(cli("run --source frames:" + d + "/rec --out " + d + "/replay.ply --quiet", &out, &err), 0) << err;
  const std::string live = slurp(d + "/live.ply"), replay = slurp(d + "/replay.ply");
  ASSERT_GT(live.size(), 10000u);
  EXPECT_TRUE(live == replay) << "live " << live.size() << " bytes, replayed " << replay.size() << " bytes";
}

// Packet loss (the fake camera's GVSP lost ratio, 1%): every dropped packet (the camera's own drop
// log) counted as missing, every damaged frame as incomplete, no frame lost whole unnoticed; the
// run exits 0 and says the loss on stderr.
TEST(GenicamFake, PacketLossEveryMissingPacketAndIncompleteFrameCounted) {
  FakeProcess fp("-r 10 -d stream-thread:3");
  ASSERT_TRUE(fp.up) << "arv-fake-gv-camera-0.8 did not answer on lo; its log: " << slurp(fp.log);
  std::string out, err;
  const int rc = cli("run --source 'gige:127.0.0.1?calib=" + kCalib + "&roi=0,0,640,128&fps=100&count=150' --stats --quiet",
                     &out, &err);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  fp.stop();
  ASSERT_EQ(rc, 0) << err;
  const auto j = stats_json(out);
  ASSERT_FALSE(j.is_discarded()) << out;
  const auto& g = j["genicam"];
  // The camera's log: the frames it sent and the packets it dropped, by frame.
  std::ifstream log(fp.log);
  std::string line;
  std::uint64_t sent = 0, dropped = 0;
  std::set<unsigned> damaged;
  while (std::getline(log, line)) {
    if (line.find("Send frame") != std::string::npos) ++sent;
    const auto at = line.find("Drop GVSP");
    if (at == std::string::npos) continue;
    ++dropped;
    const auto f = line.find("frame:", at);
    ASSERT_NE(f, std::string::npos) << line;
    damaged.insert(static_cast<unsigned>(std::stoul(line.substr(f + 6))));
  }
  ASSERT_GT(dropped, 20u) << "the camera dropped too little to test";
  EXPECT_EQ(g["packets_missing"].get<std::uint64_t>(), dropped);
  EXPECT_EQ(g["frames_incomplete"].get<std::uint64_t>(), damaged.size());
  EXPECT_EQ(g["frames"].get<std::uint64_t>() + g["frames_incomplete"].get<std::uint64_t>() + g["frames_lost"].get<std::uint64_t>() +
                g["frames_at_stop"].get<std::uint64_t>(),
            sent);
  EXPECT_EQ(g["frames"], 150);
  EXPECT_NE(err.find("packets missing"), std::string::npos) << err;
  EXPECT_NE(err.find("incomplete (dropped)"), std::string::npos) << err;
}

// incomplete=pass: the damaged frames recorded too, each flagged in frames.csv, as many as counted.
TEST(GenicamFake, IncompleteFramesPassedAreFlaggedInFramesCsv) {
  FakeProcess fp("-r 10");
  ASSERT_TRUE(fp.up) << "arv-fake-gv-camera-0.8 did not answer on lo; its log: " << slurp(fp.log);
  const std::string d = tmpdir();
  std::string out, err;
  ASSERT_EQ(cli("record --source 'gige:127.0.0.1?roi=0,0,640,128&fps=100&incomplete=pass' --count 100 --out " + d + "/rec --stats", &out,
                &err),
            0)
      << err;
  const auto j = stats_json(out);
  ASSERT_FALSE(j.is_discarded()) << out;
  std::ifstream csv(d + "/rec/frames.csv");
  std::string line;
  std::uint64_t rows = 0, flagged = 0;
  while (std::getline(csv, line)) {
    char name[64];
    unsigned seq, id, inc;
    unsigned long long ts;
    if (std::sscanf(line.c_str(), "%63[^,],%u,%llu,%u,%u", name, &seq, &ts, &id, &inc) != 5) continue;
    ++rows;
    flagged += inc;
  }
  EXPECT_EQ(rows, 100u);
  EXPECT_GT(flagged, 10u) << "1% packet loss damages most 63-packet frames";
  EXPECT_EQ(flagged, j["genicam"]["frames_incomplete_passed"].get<std::uint64_t>());
  EXPECT_EQ(j["genicam"]["frames_written"], 100);
  EXPECT_NE(err.find("incomplete (passed on, flagged)"), std::string::npos) << err;
}

// A value the camera refuses is said by its GenICam name; the stream runs at the camera's own.
TEST(GenicamFake, RefusedFeatureSaidByItsName) {
  FakeCamera fc;
  REQUIRE_RUNNING(fc);
  dr::GenicamConfig c;
  c.transport = dr::GenicamTransport::kGigE;
  c.device = "127.0.0.1";
  c.exposure_us = 1.0;  // the fake camera's ExposureTimeAbs is 10 us .. 10 s
  c.width = 64;
  c.height = 64;
  std::string err;
  auto s = dr::GenicamSource::open(c, &err);
  ASSERT_NE(s, nullptr) << err;
  std::string notes;
  for (const auto& n : s->setup().notes) notes += n + "\n";
  EXPECT_NE(notes.find("ExposureTime 1.000000 us: refused"), std::string::npos) << notes;
  EXPECT_GE(s->setup().exposure_us, 10.0);
}

// The camera killed mid-stream: the run ends by itself (control lost), says so, keeps what came.
TEST(GenicamFake, CameraKilledMidStreamEndsClearlyWithoutHanging) {
  FakeProcess fp;
  ASSERT_TRUE(fp.up) << "arv-fake-gv-camera-0.8 did not answer on lo; its log: " << slurp(fp.log);
  const std::string d = tmpdir();
  // Aravis's stream thread says each frame it completes on the run's stderr (ARV_DEBUG), so the kill
  // comes once frames flow, not after a fixed sleep a loaded machine can outlast opening the camera.
  const pid_t run = spawn("env ARV_DEBUG=stream-thread:3 " + kCli + " run --source 'gige:127.0.0.1?calib=" + kCalib +
                          "&roi=0,0,640,128&fps=50' --seconds 60 --stats --quiet >" + d + "/out 2>" + d + "/err");
  bool streaming = false;
  for (int i = 0; i < 1000 && !streaming; ++i) {  // up to 20 s
    streaming = slurp(d + "/err").find("Completed frame") != std::string::npos;
    if (!streaming) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (!streaming) {
    kill(run, SIGKILL);
    waitpid(run, nullptr, 0);
  }
  ASSERT_TRUE(streaming) << "no frame from the camera in 20 s; stderr: " << slurp(d + "/err");
  fp.kill9();
  // The end is said within 2 s of silence plus one register read's retries (Aravis: 5 x 500 ms);
  // Aravis's own teardown of a device that does not answer takes as long again. The bounds are
  // about twice that (and the run's own 60 s far beyond them): on a loaded 2-core machine the
  // threads that notice the silence and tear down wait for the cores.
  const auto t0 = std::chrono::steady_clock::now();
  const auto since = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  double said = -1;
  int rc = -1;
  while (since() < 40) {
    int st = 0;
    if (said < 0 && slurp(d + "/err").find("the source ended: the camera stopped answering") != std::string::npos) said = since();
    if (waitpid(run, &st, WNOHANG) == run) {
      rc = WIFEXITED(st) ? WEXITSTATUS(st) : -2;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const double took = since();
  if (rc == -1) {
    kill(run, SIGKILL);
    waitpid(run, nullptr, 0);
  }
  const std::string err = slurp(d + "/err");
  ASSERT_NE(rc, -1) << "the run still ran 40 s after the camera died; stderr: " << err;
  EXPECT_EQ(rc, 0) << err;
  EXPECT_NE(err.find("the source ended: the camera stopped answering"), std::string::npos) << err;
  EXPECT_GE(said, 0.0);
  EXPECT_LT(said, 15.0) << "seconds from the kill to the message";
  EXPECT_LT(took, 30.0) << "seconds from the kill to the exit";
  const auto j = stats_json(slurp(d + "/out"));
  ASSERT_FALSE(j.is_discarded()) << slurp(d + "/out");
  EXPECT_GE(j["genicam"]["frames"].get<int>(), 1);  // what came before the kill is kept
  EXPECT_NE(j["genicam"]["ended"].get<std::string>(), "");
}

TEST(GenicamFake, PixelFormatSeamstreamCannotUseRefusedByName) {
  FakeCamera fc;
  REQUIRE_RUNNING(fc);
  std::string err;
  dr::GenicamConfig c;
  c.transport = dr::GenicamTransport::kGigE;
  c.device = "127.0.0.1";
  c.pixel_format = "RGB8";  // the camera offers it, seamstream cannot use it
  EXPECT_EQ(dr::GenicamSource::open(c, &err), nullptr);
  EXPECT_NE(err.find("PixelFormat RGB8: seamstream cannot use it"), std::string::npos) << err;
  c.pixel_format = "Mono12";  // seamstream could, the camera does not offer it
  EXPECT_EQ(dr::GenicamSource::open(c, &err), nullptr);
  EXPECT_NE(err.find("PixelFormat Mono12: the camera does not offer it"), std::string::npos) << err;
  // Nothing asked, the camera set to a Bayer format: refused by its name.
  arv_fake_camera_write_register(fc.cam, ARV_FAKE_CAMERA_REGISTER_PIXEL_FORMAT, ARV_PIXEL_FORMAT_BAYER_RG_8);
  c.pixel_format.clear();
  EXPECT_EQ(dr::GenicamSource::open(c, &err), nullptr);
  EXPECT_NE(err.find("PixelFormat BayerRG8 (0x01080009): seamstream cannot use it"), std::string::npos) << err;
  std::string out, cerr;
  EXPECT_EQ(cli("run --source 'gige:127.0.0.1?calib=" + kCalib + "&format=RGB8' --quiet", &out, &cerr), 1);
  EXPECT_NE(cerr.find("PixelFormat RGB8: seamstream cannot use it"), std::string::npos) << cerr;
}

TEST(GenicamFake, RegionBeyondTheSensorClampedAndSaid) {
  FakeCamera fc;
  REQUIRE_RUNNING(fc);
  std::string err;
  dr::GenicamConfig c;
  c.transport = dr::GenicamTransport::kGigE;
  c.device = "127.0.0.1";
  c.x = 1000;
  c.width = 4000;  // the fake sensor is 2048 x 2048
  c.height = 64;
  {
    auto s = dr::GenicamSource::open(c, &err);
    ASSERT_NE(s, nullptr) << err;
    EXPECT_EQ(s->setup().width, 1048u);
    EXPECT_EQ(s->setup().x, 1000u);
    EXPECT_EQ(s->setup().height, 64u);
    ASSERT_EQ(s->setup().notes.size(), 1u);
    EXPECT_NE(s->setup().notes[0].find("Width/Height 4000 x 64 at 1000,0 reach beyond the 2048 x 2048 sensor: clamped to 1048 x 64"),
              std::string::npos)
        << s->setup().notes[0];
    int got = 0;
    for (int i = 0; i < 50 && got == 0; ++i)
      got = s->next(100, [](void* w, const dr::GenicamFrame& f) { *static_cast<std::uint32_t*>(w) = f.width; }, &c.width, &err);
    EXPECT_EQ(got, 1);
    EXPECT_EQ(c.width, 1048u) << "the frames have the clamped width";
  }
  c.x = 3000;  // starts beyond the sensor: refused
  c.width = 100;
  EXPECT_EQ(dr::GenicamSource::open(c, &err), nullptr);
  EXPECT_NE(err.find("OffsetX/OffsetY 3000,0: beyond the 2048 x 2048 sensor"), std::string::npos) << err;
}

TEST(GenicamFake, ListShowsTheFakeCamera) {
  FakeCamera fc;
  REQUIRE_RUNNING(fc);
  std::string out, err;
  ASSERT_EQ(cli("genicam-list", &out, &err), 0) << err;
  std::string mine;
  std::istringstream in(out);
  for (std::string l; std::getline(in, l);)
    if (l.find("serial " + fc.serial + " ") != std::string::npos) mine = l;
  ASSERT_FALSE(mine.empty()) << out;
  EXPECT_NE(mine.find("vendor Aravis  model Fake"), std::string::npos) << mine;
  EXPECT_NE(mine.find("transport gige"), std::string::npos) << mine;
  EXPECT_NE(mine.find("id Aravis-Fake-" + fc.serial), std::string::npos) << mine;
}

TEST(GenicamU3v, AbsentDeviceGivesAClearError) {
  std::string out, err;
  EXPECT_EQ(cli("run --source 'u3v:SEAMSTREAM-NONE?calib=" + kCalib + "' --quiet", &out, &err), 1);
  EXPECT_NE(err.find("u3v:SEAMSTREAM-NONE: no USB3Vision device named 'SEAMSTREAM-NONE' found"), std::string::npos) << err;
  dr::GenicamConfig c;
  c.transport = dr::GenicamTransport::kU3V;
  std::string e;
  EXPECT_EQ(dr::GenicamSource::open(c, &e), nullptr);
  EXPECT_NE(e.find("u3v:: no USB3Vision device found"), std::string::npos) << e;
}

namespace {
// The 3-D profiler's Scan3d registers (tests/data/genicam/fake_profiler_3d.xml).
void set_scan3d(FakeCamera& fc) {
  fc.write_float(0x8010, 0.05f);   // scale A
  fc.write_float(0x8014, 1.0f);    // scale B
  fc.write_float(0x8018, 0.01f);   // scale C
  fc.write_float(0x8020, -16.0f);  // offset A
  fc.write_float(0x8024, 0.0f);
  fc.write_float(0x8028, 50.0f);   // offset C
  const std::uint32_t one = __builtin_bswap32(1u);
  arv_fake_camera_write_memory(fc.cam, 0x8030, 4, &one);  // Scan3dInvalidDataFlag
  fc.write_float(0x8034, 0.0f);                           // Scan3dInvalidDataValue
}

struct Lines3d {
  dr::Scan3dLines* lines;
  std::uint64_t frames = 0, bad = 0, checked = 0, invalid = 0;
  std::uint32_t pf;
  double step;
  std::string first_bad;
};
}  // namespace

// Coord3D_C16 and Coord3D_ABC32f lines from a 3-D profiler of our own XML: every point through the
// camera's scale and offset, the invalid value a non-finite point, counted.
TEST(GenicamFake, Coord3dLinesThroughScaleAndOffsetInvalidCounted) {
  for (const char* format : {"Coord3D_C16", "Coord3D_ABC32f"}) {
    SCOPED_TRACE(format);
    FakeCamera fc(kXml3d.c_str(), draw_3d);
    REQUIRE_RUNNING(fc);
    set_scan3d(fc);
    dr::GenicamConfig c;
    c.transport = dr::GenicamTransport::kGigE;
    c.device = "127.0.0.1";
    c.pixel_format = format;
    c.width = 256;
    c.height = 4;
    c.fps = 100;
    std::string err;
    auto s = dr::GenicamSource::open(c, &err);
    ASSERT_NE(s, nullptr) << err;
    const dr::GenicamSetup& su = s->setup();
    EXPECT_TRUE(su.a.present && su.c.present && su.has_invalid);
    EXPECT_DOUBLE_EQ(su.c.scale, static_cast<double>(0.01f));
    EXPECT_DOUBLE_EQ(su.a.offset, -16.0);
    dr::Scan3dConfig sc;
    sc.a = su.a;
    sc.b = su.b;
    sc.c = su.c;
    sc.has_invalid = su.has_invalid;
    sc.invalid_value = su.invalid_value;
    sc.step_mm = 0.5;
    dr::Scan3dLines lines(sc, su.width);
    Lines3d x{&lines, 0, 0, 0, 0, su.pixel_format_value, 0.5, {}};
    for (int i = 0; i < 400 && x.frames < 30; ++i) {
      const int got = s->next(100, [](void* p, const dr::GenicamFrame& f) {
        auto* x = static_cast<Lines3d*>(p);
        ++x->frames;
        std::uint32_t r = 0;
        x->lines->frame(f, [&](const seamstream::Scanline& l) {
          for (std::uint32_t col = 0; col < l.count; ++col) {
            const seamstream::Point& q = l.points[col];
            float ex, ey, ez;
            bool inv;
            const double travel = 0.5 * static_cast<double>(f.frame_index * f.height + r);
            if (x->pf == dr::kPixelCoord3dC16) {
              const std::uint16_t raw = range_raw(f.frame_id, r, col);
              inv = raw == 0;
              ey = static_cast<float>(-16.0 + static_cast<double>(0.05f) * col);
              ez = static_cast<float>(50.0 + static_cast<double>(0.01f) * raw);
              ex = static_cast<float>(travel);
            } else {
              float v[3];
              abc(f.frame_id, r, col, v);
              inv = v[2] == 0.0f;
              ey = static_cast<float>(-16.0 + static_cast<double>(0.05f) * v[0]);
              ex = static_cast<float>(travel + v[1]);
              ez = static_cast<float>(50.0 + static_cast<double>(0.01f) * v[2]);
            }
            ++x->checked;
            const bool ok = inv ? !std::isfinite(q.x_mm) && !std::isfinite(q.z_mm) : q.x_mm == ex && q.y_mm == ey && q.z_mm == ez;
            if (inv) ++x->invalid;
            if (!ok && x->bad++ == 0)
              x->first_bad = "frame " + std::to_string(f.frame_id) + " row " + std::to_string(r) + " col " + std::to_string(col) + ": " +
                             std::to_string(q.x_mm) + "," + std::to_string(q.y_mm) + "," + std::to_string(q.z_mm) + " expected " +
                             std::to_string(ex) + "," + std::to_string(ey) + "," + std::to_string(ez);
          }
          ++r;
        });
      }, &x, &err);
      ASSERT_GE(got, 0) << err;
    }
    ASSERT_EQ(x.frames, 30u);
    EXPECT_EQ(x.bad, 0u) << x.first_bad;
    EXPECT_EQ(x.checked, 30u * 4 * 256);
    EXPECT_EQ(x.invalid, 30u * 4 * 16);  // columns 0, 17, ..., 255
    EXPECT_EQ(lines.stats().invalid, x.invalid);
    EXPECT_EQ(lines.stats().lines, 30u * 4);
    EXPECT_EQ(s->stats().frames_lost, 0u);
  }
}

// The same through the CLI: the lines reach the core, the invalid points counted there as non-finite.
TEST(GenicamFake, Coord3dLinesThroughTheCli) {
  FakeCamera fc(kXml3d.c_str(), draw_3d);
  REQUIRE_RUNNING(fc);
  set_scan3d(fc);
  std::string out, err;
  ASSERT_EQ(cli("run --source 'gige:127.0.0.1?format=Coord3D_C16&roi=0,0,256,4&fps=100&count=20&step_mm=0.5' --stats --quiet", &out,
                &err),
            0)
      << err;
  const auto j = stats_json(out);
  ASSERT_FALSE(j.is_discarded()) << out;
  EXPECT_EQ(j["lines"]["lines"], 80);
  EXPECT_EQ(j["lines"]["invalid"], 80 * 16);
  EXPECT_EQ(j["lines"]["points"], 80 * 240);
  EXPECT_EQ(j["rejected"]["nonfinite"], 80 * 16) << out;
  EXPECT_NE(err.find("1280 points were Scan3dInvalidDataValue"), std::string::npos) << err;
}
