// The CLI against hostile input: headers that lie about their size, outputs that name an input,
// state and key files that are not what they claim, numbers in odd spellings. Each test runs the
// tool as a user does and reads its exit status, its stderr and, where memory is the point, its
// peak resident size (the child's own ru_maxrss from wait4).
#include <gtest/gtest.h>
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "cli_util.hpp"

namespace fs = std::filesystem;

namespace {

struct Ran {
  int code = -1;
  std::string out, err;
  long peak_kb = 0;  // the tool's peak resident set
};

fs::path dir() {
  static const fs::path d = [] {
    fs::path p = fs::temp_directory_path() / ("seamstream_trust_" + std::to_string(::getpid()));
    fs::create_directories(p);
    return p;
  }();
  return d;
}

using cli_util::slurp;

// Runs `seamstream ARGS` (through sh, which execs it, so wait4's usage is the tool's own).
Ran cli(const std::string& args) {
  const fs::path o = dir() / "stdout", e = dir() / "stderr";
  const std::string cmd = "exec " + std::string(SEAMSTREAM_CLI) + " " + args + " >" + o.string() + " 2>" + e.string();
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::signal(SIGPIPE, SIG_DFL);  // the tool as a shell starts it
    ::execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  int st = 0;
  struct rusage ru {};
  ::wait4(pid, &st, 0, &ru);
  Ran r;
  r.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  r.out = slurp(o);
  r.err = slurp(e);
  r.peak_kb = ru.ru_maxrss;
  return r;
}

void put(const fs::path& p, const std::string& bytes) {
  std::ofstream f(p, std::ios::binary | std::ios::trunc);
  f << bytes;
}

std::string pcd_header(unsigned long long width, unsigned long long height, const std::string& data) {
  return "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH " + std::to_string(width) + "\nHEIGHT " +
         std::to_string(height) + "\nPOINTS " + std::to_string(width * height) + "\nDATA " + data + "\n";
}

// A FIFO at `p` fed `head` then `zeros` zero bytes by a thread (joined by the returned object).
struct Fifo {
  std::thread t;
  Fifo(const fs::path& p, std::string head, std::size_t zeros) {
    ::signal(SIGPIPE, SIG_IGN);  // a reader that gives up early must not end the test: EPIPE instead
    fs::remove(p);
    EXPECT_EQ(::mkfifo(p.c_str(), 0600), 0);
    t = std::thread([p, head, zeros] {
      const int fd = ::open(p.c_str(), O_WRONLY);
      if (fd < 0) return;
      (void)!::write(fd, head.data(), head.size());
      std::string z(65536, '\0');
      for (std::size_t left = zeros; left > 0;) {
        const std::size_t n = std::min(left, z.size());
        if (::write(fd, z.data(), n) <= 0) break;  // the reader gave up: EPIPE
        left -= n;
      }
      ::close(fd);
    });
  }
  ~Fifo() { t.join(); }
};

std::string data(const char* n) { return (fs::path(SEAMSTREAM_TEST_DATA) / n).string(); }

#if defined(__SANITIZE_ADDRESS__)
// ASan's shadow memory and quarantine add to the child's peak: 84 MB measured for a FIFO's 8 MB.
constexpr long kSmallKb = 256 * 1024;
#else
constexpr long kSmallKb = 64 * 1024;  // what a refused or tiny input may cost: 64 MiB
#endif

}  // namespace

// ---- 1. Memory follows the data read, never a header's claim ----------------------------------

TEST(Trust, AnOrganizedHeaderClaimingBillionsIsRefusedInSmallMemory) {
  put(dir() / "org.pcd", pcd_header(2147483647ull, 2, "ascii") + "1 2 3\n");
  put(dir() / "org4.pcd", pcd_header(400000000ull, 2, "ascii") + "1 2 3\n");
  put(dir() / "orgb.pcd", pcd_header(100000000ull, 2, "binary") + std::string(1200, '\0'));
  for (const char* f : {"org.pcd", "org4.pcd", "orgb.pcd"})
    for (const std::string cmd : {"simplify", "filter"}) {
      const Ran r = cli(cmd + " " + (dir() / f).string() + " " + (dir() / "o.ply").string());
      EXPECT_EQ(r.code, 1) << cmd << " " << f << ": " << r.err;
      EXPECT_NE(r.err.find("truncated"), std::string::npos) << r.err;
      EXPECT_LT(r.peak_kb, kSmallKb) << cmd << " " << f;
    }
}

TEST(Trust, AnOrganizedHeaderFromAFifoCostsWhatArrives) {
  // WIDTH 2^31 - 1 from a FIFO (no size to check): refused as too wide a row, not allocated.
  {
    Fifo fifo(dir() / "wide.pcd", pcd_header(2147483647ull, 2, "binary"), 12 * 100000);
    const Ran r = cli("simplify " + (dir() / "wide.pcd").string() + " " + (dir() / "o.ply").string());
    EXPECT_EQ(r.code, 1) << r.err;
    EXPECT_LT(r.peak_kb, kSmallKb);
  }
  // Rows of 200,000 from a FIFO that ends after 1 MB: the rows are read in pieces.
  {
    Fifo fifo(dir() / "rows.pcd", pcd_header(200000ull, 1000, "binary"), 1000000);
    const Ran r = cli("seam " + (dir() / "rows.pcd").string() + " --out " + (dir() / "o.csv").string());
    EXPECT_EQ(r.code, 1) << r.err;
    EXPECT_NE(r.err.find("truncated"), std::string::npos) << r.err;
    EXPECT_LT(r.peak_kb, kSmallKb);
  }
}

TEST(Trust, ACompressedHeaderFromAFifoCostsWhatArrives) {
  // 40 M points (480 MB declared, 520 MB of compressed bytes allowed) over a FIFO that ends after 8 MB.
  const std::uint32_t usize = 12u * 40000000u, csize = usize + 1000;
  std::string h = pcd_header(40000000ull, 1, "binary_compressed");
  h.append(reinterpret_cast<const char*>(&csize), 4).append(reinterpret_cast<const char*>(&usize), 4);
  {
    Fifo fifo(dir() / "comp.pcd", h, 8u << 20);
    const Ran r = cli("filter " + (dir() / "comp.pcd").string() + " " + (dir() / "o.ply").string());
    EXPECT_EQ(r.code, 1) << r.err;
    EXPECT_NE(r.err.find("truncated binary_compressed"), std::string::npos) << r.err;
    EXPECT_LT(r.peak_kb, kSmallKb);
  }
  // More than the whole-payload cap: refused before a byte of it is read.
  std::string big = pcd_header(200000000ull, 1, "binary_compressed");
  const std::uint32_t bu = 12u * 200000000u, bc = bu / 2;
  big.append(reinterpret_cast<const char*>(&bc), 4).append(reinterpret_cast<const char*>(&bu), 4);
  {
    Fifo fifo(dir() / "big.pcd", big, 1u << 20);
    const Ran r = cli("filter " + (dir() / "big.pcd").string() + " " + (dir() / "o.ply").string());
    EXPECT_EQ(r.code, 1) << r.err;
    EXPECT_NE(r.err.find("decompressed whole"), std::string::npos) << r.err;
    EXPECT_LT(r.peak_kb, kSmallKb);
  }
}

TEST(Trust, BinaryHeadersOverZerosCostWhatArrives) {
  // 2^32 - 1 points declared, 24 MB of zeros from a FIFO: memory follows the 2 M points read.
  const std::string ply = "ply\nformat binary_little_endian 1.0\nelement vertex 4294967295\nproperty float x\n"
                          "property float y\nproperty float z\nend_header\n";
  for (const std::string& head : {pcd_header(4294967295ull, 1, "binary"), ply}) {
    Fifo fifo(dir() / "zeros.pcd", head, 24u << 20);
    const Ran r = cli("filter " + (dir() / "zeros.pcd").string() + " " + (dir() / "o.ply").string());
    EXPECT_EQ(r.code, 1) << r.err;
    EXPECT_NE(r.err.find("truncated"), std::string::npos) << r.err;
    EXPECT_LT(r.peak_kb, 160 * 1024);  // 2 M points of 20 bytes, twice while the vector grows, + the tool
  }
}

// ---- 2. A voxel leaf whose count overflows ------------------------------------------------------

TEST(Trust, FilterRefusesAVoxelLeafTooSmallForItsCloud) {
  std::string txt;
  for (int i = 0; i < 2000; ++i) txt += std::to_string(i % 50) + " " + std::to_string(i / 50) + " " + std::to_string(i % 7) + "\n";
  put(dir() / "c.xyz", txt);
  for (const char* leaf : {"1e-30", "1e-20", "1e-10"}) {
    const Ran r = cli("filter " + (dir() / "c.xyz").string() + " " + (dir() / "v.ply").string() + " --voxel " + leaf + " --quiet");
    EXPECT_EQ(r.code, 1) << leaf << ": " << r.err;
    EXPECT_NE(r.err.find("too small"), std::string::npos) << leaf << ": " << r.err;
  }
  const Ran ok = cli("filter " + (dir() / "c.xyz").string() + " " + (dir() / "v.ply").string() + " --voxel 5 --stats --quiet");
  EXPECT_EQ(ok.code, 0) << ok.err;
  EXPECT_NE(ok.out.find("\"points_out\":"), std::string::npos);
}

// ---- 3. No command destroys its input -----------------------------------------------------------

TEST(Trust, NoCommandWritesOverItsInput) {
  const fs::path d = dir() / "same";
  fs::create_directories(d / "sub");
  fs::copy_file(data("bun0.pcd"), d / "c.pcd", fs::copy_options::overwrite_existing);
  fs::copy_file(data("sspf_clean.pcap"), d / "c.pcap", fs::copy_options::overwrite_existing);
  fs::remove(d / "hard.pcd");
  fs::create_hard_link(d / "c.pcd", d / "hard.pcd");
  fs::remove(d / "sym.pcd");
  fs::create_symlink(d / "c.pcd", d / "sym.pcd");
  const std::string pcd = slurp(d / "c.pcd"), pcap = slurp(d / "c.pcap");
  const std::string c = (d / "c.pcd").string(), other = (d / "sub" / ".." / "c.pcd").string();
  const std::string p = (d / "c.pcap").string();
  const std::vector<std::string> lines = {
      "simplify " + c + " " + c, "simplify " + c + " " + other, "simplify " + c + " " + (d / "hard.pcd").string(),
      "simplify " + c + " " + (d / "sym.pcd").string(), "simplify " + c + " " + (d / "o.ply").string() + " --picture " + c,
      "filter " + c + " " + other, "filter " + (d / "sym.pcd").string() + " " + (d / "hard.pcd").string(),
      "seam " + c + " --out " + c, "seam " + c + " --out " + (d / "hard.pcd").string(),
      "run --source file:" + c + " --out " + other + " --quiet", "run --source pcap:" + p + " --out " + p + " --quiet",
      "run --source pcap:" + p + " --raw-out " + (d / "sub" / ".." / "c.pcap").string() + " --quiet",
      "run --source pcap:" + p + " --out " + (d / "o.ply").string() + " --raw-out " + (d / "o.ply").string() + " --quiet",
      "run --source pcap:" + p + " --out " + (d / "o.ply").string() + " --seam-out " + p + " --quiet",
  };
  for (const std::string& l : lines) {
    const Ran r = cli(l);
    EXPECT_EQ(r.code, 2) << l << "\n" << r.err;
    EXPECT_TRUE(r.err.find("destroy the input") != std::string::npos || r.err.find("overwrite the other") != std::string::npos)
        << l << "\n" << r.err;
    EXPECT_EQ(slurp(d / "c.pcd"), pcd) << l;
    EXPECT_EQ(slurp(d / "c.pcap"), pcap) << l;
  }
  // Distinct files are written as ever, and /dev/null stays a place to send two outputs.
  EXPECT_EQ(cli("simplify " + c + " " + (d / "o.ply").string() + " --quiet").code, 0);
  EXPECT_EQ(cli("run --source pcap:" + p + " --out /dev/null --raw-out /dev/null --quiet").code, 0);
}

// ---- 4. The receiver's freshness state --------------------------------------------------------

namespace {

int port_for(int offset) { return 20000 + (::getpid() * 13 + offset) % 9000; }

// Starts `seamstream ARGS` in the background (stdout, stderr to files); waits until it says
// "receiving on" (at most 10 s). Returns its pid, or -1 when it ended first (its stderr says why).
pid_t start(const std::string& args, const fs::path& out, const fs::path& err) {
  fs::remove(err);
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::signal(SIGPIPE, SIG_DFL);
    const std::string cmd = "exec " + std::string(SEAMSTREAM_CLI) + " " + args + " >" + out.string() + " 2>" + err.string();
    ::execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  for (int i = 0; i < 500; ++i) {
    if (slurp(err).find("receiving on") != std::string::npos) return pid;
    int st = 0;
    if (::waitpid(pid, &st, WNOHANG) == pid) return -1;
    ::usleep(20000);
  }
  return pid;
}

int finish(pid_t pid) {
  int st = 0;
  ::waitpid(pid, &st, 0);
  return WIFEXITED(st) ? WEXITSTATUS(st) : WIFSIGNALED(st) ? 128 + WTERMSIG(st) : -1;
}

std::string json_field(const std::string& j, const std::string& name) {
  const auto at = j.find("\"" + name + "\":");
  if (at == std::string::npos) return "";
  const auto b = at + name.size() + 3;
  return j.substr(b, j.find_first_of(",}", b) - b);
}

// A key and a capture of one authenticated run (sspf_clean.pcap reduced, sent to a recorder).
struct Link {
  fs::path d, key, cap;
  long frames = 0;
};
const Link& recorded_link() {
  static const Link l = [] {
    Link k;
    k.d = dir() / "link";
    fs::create_directories(k.d);
    k.key = k.d / "link.key";
    k.cap = k.d / "run.pcap";
    fs::remove(k.key);
    EXPECT_EQ(cli("keygen " + k.key.string()).code, 0);
    const int p = port_for(1);
    const pid_t rec = start("record --source udp://127.0.0.1:" + std::to_string(p) + " --out " + k.cap.string() + " --idle-ms 1500",
                            k.d / "rec.out", k.d / "rec.err");
    EXPECT_GT(rec, 0) << slurp(k.d / "rec.err");
    // Frames of 200 bytes: about 210 of them, more than the 100-frame bound of the replay window.
    const Ran r = cli("run --source pcap:" + data("sspf_clean.pcap") + " --speed 0 --target-keep 0.2 --frame-bytes 200 --key " +
                      k.key.string() + " --sink udp://127.0.0.1:" + std::to_string(p) + " --stats");
    EXPECT_EQ(r.code, 0) << r.err;
    EXPECT_EQ(finish(rec), 0) << slurp(k.d / "rec.err");
    const auto s = r.out.find("\"sink\":");
    k.frames = s == std::string::npos ? 0 : std::stol(json_field(r.out.substr(s), "frames"));
    return k;
  }();
  return l;
}

// Sends every datagram of the capture to 127.0.0.1:port (as an attacker replaying a recording),
// through `seamstream run`-free means: the capture's UDP payloads, read with the pcap format's
// fixed offsets (Ethernet/IPv4/UDP, as `record` writes them).
std::size_t replay(const fs::path& cap, int port) {
  const std::string b = slurp(cap);
  const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(static_cast<std::uint16_t>(port));
  to.sin_addr.s_addr = htonl(0x7F000001);
  std::size_t n = 0;
  for (std::size_t at = 24; at + 16 <= b.size();) {
    std::uint32_t incl = 0;
    std::memcpy(&incl, b.data() + at + 8, 4);
    const std::size_t pkt = at + 16;
    if (pkt + incl > b.size()) break;
    const auto* p = reinterpret_cast<const unsigned char*>(b.data() + pkt);
    const std::size_t ihl = (p[14] & 0x0F) * 4u, udp = 14 + ihl, payload = udp + 8;
    if (incl > payload && ::sendto(fd, p + payload, incl - payload, 0, reinterpret_cast<sockaddr*>(&to), sizeof to) > 0) ++n;
    ::usleep(200);
    at = pkt + incl;
  }
  ::close(fd);
  return n;
}

}  // namespace

TEST(Trust, TheReplayWindowAfterASigkillIsBounded) {
  const Link& l = recorded_link();
  ASSERT_GT(l.frames, 150);
  const fs::path st = l.d / "kill.rx-state";
  fs::remove(st);
  const int q = port_for(2);
  const std::string rx = "receive --source udp://127.0.0.1:" + std::to_string(q) + " --key " + l.key.string() + " --state " +
                         st.string() + " --idle-ms 3000 --stats";
  // Run 1 reaches the robot; 1.5 s later the robot is killed (SIGKILL: no chance to save).
  const pid_t r1 = start(rx, l.d / "k1.json", l.d / "k1.err");
  ASSERT_GT(r1, 0) << slurp(l.d / "k1.err");
  EXPECT_EQ(replay(l.cap, q), static_cast<std::size_t>(l.frames));
  ::usleep(1500000);
  ::kill(r1, SIGKILL);
  EXPECT_EQ(finish(r1), 128 + SIGKILL);
  // The recording again, to the restarted robot: nothing of run 1 may be taken.
  const pid_t r2 = start(rx, l.d / "k2.json", l.d / "k2.err");
  ASSERT_GT(r2, 0) << slurp(l.d / "k2.err");
  replay(l.cap, q);
  EXPECT_EQ(finish(r2), 0) << slurp(l.d / "k2.err");
  const std::string j = slurp(l.d / "k2.json");
  EXPECT_EQ(json_field(j, "accepted"), "0") << j;
  EXPECT_EQ(json_field(j, "replayed"), std::to_string(l.frames)) << j;
  // Killed the moment the last frame is sent (the run took well under half a second, so only the
  // 100-frame rule saved progress): at most 99 frames come back.
  fs::remove(st);
  const pid_t r3 = start(rx, l.d / "k3.json", l.d / "k3.err");
  ASSERT_GT(r3, 0);
  const auto t0 = std::chrono::steady_clock::now();
  replay(l.cap, q);
  ::usleep(20000);  // the last datagrams read
  ::kill(r3, SIGKILL);
  finish(r3);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::milliseconds(500));
  const pid_t r4 = start(rx, l.d / "k4.json", l.d / "k4.err");
  ASSERT_GT(r4, 0);
  replay(l.cap, q);
  EXPECT_EQ(finish(r4), 0);
  const std::string j4 = slurp(l.d / "k4.json");
  EXPECT_LE(std::stol(json_field(j4, "accepted")), 99) << j4;
  EXPECT_EQ(std::stol(json_field(j4, "accepted")) + std::stol(json_field(j4, "replayed")), l.frames) << j4;
}

TEST(Trust, AStateFileThatIsNotTheReceiversOwnIsRefusedAtStart) {
  const Link& l = recorded_link();
  const fs::path st = l.d / "own.rx-state";
  fs::remove(st);
  const int q = port_for(3);
  const std::string rx = "receive --source udp://127.0.0.1:" + std::to_string(q) + " --key " + l.key.string() + " --idle-ms 300 --state ";
  // A genuine state: written at start, with its MAC.
  ASSERT_EQ(cli(rx + st.string()).code, 0);
  const std::string good = slurp(st);
  ASSERT_EQ(good.rfind("seamstream freshness v2 0 ", 0), 0u) << good;
  ASSERT_EQ(cli(rx + st.string()).code, 0);
  const std::string mac = good.substr(good.rfind(' ') + 1);
  const std::vector<std::string> bad = {
      "seamstream freshness v1 -1\n", "seamstream freshness v1 18446744073709551615\n", "seamstream freshness v2 -1 " + mac,
      "seamstream freshness v2 +0 " + mac, "seamstream freshness v2 00 " + mac, "seamstream freshness v2 1 " + mac,
      "seamstream freshness v2 18446744073709551615 " + mac, "seamstream freshness v2 184467440737095516150 " + mac,
      "seamstream freshness v2 0 " + mac + "x", "seamstream freshness v2 0 " + mac.substr(0, 31) + "\n", good + "\n"};
  for (const std::string& b : bad) {
    put(st, b);
    ::chmod(st.c_str(), 0600);
    const Ran r = cli(rx + st.string());
    EXPECT_EQ(r.code, 1) << b << r.err;
    EXPECT_EQ(r.err.find("receiving on"), std::string::npos) << b;
    EXPECT_TRUE(!r.err.empty() && r.err.back() == '\n') << r.err;
  }
  // Another user's file, a group-writable directory, a missing directory: refused before listening.
  put(st, good);
  ::chmod(st.c_str(), 0600);
  if (::geteuid() == 0) {
    ASSERT_EQ(::chown(st.c_str(), 4321, 4321), 0);
    const Ran r = cli(rx + st.string());
    EXPECT_EQ(r.code, 1) << r.err;
    EXPECT_NE(r.err.find("not this receiver's own"), std::string::npos) << r.err;
    ASSERT_EQ(::chown(st.c_str(), 0, 0), 0);
  }
  const fs::path open_dir = l.d / "open";
  fs::create_directories(open_dir);
  ::chmod(open_dir.c_str(), 0777);
  const Ran o = cli(rx + (open_dir / "s").string());
  EXPECT_EQ(o.code, 1) << o.err;
  EXPECT_NE(o.err.find("another user"), std::string::npos) << o.err;
  const Ran m = cli(rx + (l.d / "no" / "such" / "dir" / "s").string());
  EXPECT_EQ(m.code, 1) << m.err;
  EXPECT_NE(m.err.find("does not exist"), std::string::npos) << m.err;
  EXPECT_EQ(m.err.find("receiving on"), std::string::npos) << m.err;
  // The genuine file still works.
  put(st, good);
  EXPECT_EQ(cli(rx + st.string()).code, 0);
}

// ---- 5. Keys, and a cell derived from robust statistics ---------------------------------------

TEST(Trust, AFifoKeyIsRefusedAtOnceAndAKeyMustHaveOneName) {
  const fs::path d = dir() / "keys";
  fs::create_directories(d);
  fs::remove(d / "fifo.key");
  ASSERT_EQ(::mkfifo((d / "fifo.key").c_str(), 0600), 0);
  const std::string rx = "receive --source udp://127.0.0.1:" + std::to_string(port_for(4)) + " --idle-ms 200 --key ";
  const auto t0 = std::chrono::steady_clock::now();
  const Ran f = cli(rx + (d / "fifo.key").string());  // blocked forever in open() before
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(5));
  EXPECT_EQ(f.code, 1) << f.err;
  EXPECT_NE(f.err.find("not a regular file"), std::string::npos) << f.err;
  fs::remove(d / "a.key");
  fs::remove(d / "b.key");
  ASSERT_EQ(cli("keygen " + (d / "a.key").string()).code, 0);
  EXPECT_EQ(cli(rx + (d / "a.key").string()).code, 0);
  fs::create_hard_link(d / "a.key", d / "b.key");
  const Ran h = cli(rx + (d / "b.key").string());
  EXPECT_EQ(h.code, 1) << h.err;
  EXPECT_NE(h.err.find("hard links"), std::string::npos) << h.err;
  // Typed and counted keys: a phrase of 32 printable bytes, the bytes 00..1f.
  put(d / "phrase.key", "Correct horse battery staple 42!");
  std::string counted;
  for (int i = 0; i < 32; ++i) counted += static_cast<char>(i);
  put(d / "counted.key", counted);
  for (const char* k : {"phrase.key", "counted.key"}) {
    ::chmod((d / k).c_str(), 0600);
    const Ran r = cli(rx + (d / k).string());
    EXPECT_EQ(r.code, 1) << k << ": " << r.err;
    EXPECT_NE(r.err.find("weak key"), std::string::npos) << r.err;
  }
}

TEST(Trust, OneFarPointDoesNotChangeTheDerivedCell) {
  // A 200 x 50 mm plate at 1 mm, as text (no scanlines: sliced), with and without one point at 1e9 mm.
  std::string txt;
  for (int i = 0; i < 200; ++i)
    for (int j = 0; j < 50; ++j) txt += std::to_string(i + 0.01 * (j % 7)) + " " + std::to_string(j) + " " + std::to_string(0.02 * ((i * j) % 5)) + "\n";
  put(dir() / "plate.xyz", txt);
  put(dir() / "plate_far.xyz", txt + "1e9 10 0\n");
  const Ran a = cli("simplify " + (dir() / "plate.xyz").string() + " " + (dir() / "p.ply").string() + " --stats --quiet");
  const Ran b = cli("simplify " + (dir() / "plate_far.xyz").string() + " " + (dir() / "q.ply").string() + " --stats --quiet");
  ASSERT_EQ(a.code, 0) << a.err;
  ASSERT_EQ(b.code, 0) << b.err;
  const double ca = std::stod(json_field(a.out, "cell_mm")), cb = std::stod(json_field(b.out, "cell_mm"));
  EXPECT_NEAR(cb, ca, 0.05 * ca) << a.out << "\n" << b.out;
  EXPECT_EQ(json_field(b.out, "travel_axis"), json_field(a.out, "travel_axis"));
  EXPECT_NE(b.err.find("1 point lies far outside the cloud"), std::string::npos) << b.err;
  EXPECT_EQ(a.err.find("far outside"), std::string::npos) << a.err;
}

// ---- 6. Every message ends its line -----------------------------------------------------------

TEST(Trust, EveryMessageEndsItsLine) {
  const Link& l = recorded_link();
  const fs::path bad = l.d / "bad.rx-state";
  put(bad, "seamstream freshness v1 -1\n");
  ::chmod(bad.c_str(), 0600);
  const std::string c = (dir() / "c.xyz").string();
  put(c, "1 2 3\n4 5 6\n7 8 9\n");
  const std::vector<std::string> lines = {
      "receive --source udp://127.0.0.1:" + std::to_string(port_for(5)) + " --key " + l.key.string() + " --state " + bad.string(),
      "receive --source udp://127.0.0.1:" + std::to_string(port_for(5)) + " --key " + (dir() / "none.key").string(),
      "filter " + c + " " + c,
      "filter " + c + " " + (dir() / "v.ply").string() + " --voxel 1e-30",
      "simplify " + (dir() / "missing.ply").string() + " " + (dir() / "o.ply").string(),
      "seam " + (dir() / "org.pcd").string() + " --out " + (dir() / "o.csv").string(),
      "frobnicate",
      "keygen " + l.key.string(),
  };
  for (const std::string& line : lines) {
    const Ran r = cli(line);
    EXPECT_NE(r.code, 0) << line;
    ASSERT_FALSE(r.err.empty()) << line;
    EXPECT_EQ(r.err.back(), '\n') << line << ": " << r.err;
    std::istringstream s(r.err);
    for (std::string one; std::getline(s, one);) {
      EXPECT_EQ(one.rfind("seamstream: ", 0), 0u) << line << ": " << one;
      EXPECT_EQ(one.find("seamstream: ", 1), std::string::npos) << "two messages on one line: " << one;
    }
  }
}

// ---- 7. One number grammar; --sor's K bounded ---------------------------------------------------

TEST(Trust, NumbersHaveOneStrictGrammarAndSorKABound) {
  const std::string c = (dir() / "n.xyz").string();
  std::string txt;
  for (int i = 0; i < 1200; ++i) txt += std::to_string(i % 40) + " " + std::to_string(i / 40) + " 0\n";
  put(c, txt);
  const std::string o = (dir() / "n.ply").string();
  const std::string rx = "receive --insecure --idle-ms 100 --source udp://";
  const std::vector<std::pair<std::string, std::string>> refused = {
      {"simplify " + c + " " + o + " --cell-mm 0x10", "--cell-mm"},
      {"simplify " + c + " " + o + " --cell-mm +5", "--cell-mm"},
      {"simplify " + c + " " + o + " --cell-mm ' 5'", "--cell-mm"},
      {"simplify " + c + " " + o + " --cell-mm inf", "--cell-mm"},
      {"filter " + c + " " + o + " --sor 100000:1", "1..1000"},
      {"filter " + c + " " + o + " --sor 0x10:1", "--sor"},
      {"filter " + c + " " + o + " --sor 10:0x1", "--sor"},
      {"filter " + c + " " + o + " --sor +10:1", "--sor"},
      {"filter " + c + " " + o + " --pass-through x:0x0:5", "--pass-through"},
      {"filter " + c + " " + o + " --voxel 0x1", "--voxel"},
      {rx + ":" + std::to_string(port_for(6)), "not ADDR:PORT"},
      {rx + "127.0.0.1:0" + std::to_string(port_for(6)), "not a UDP port"},
      {rx + "127.0.0.1:+" + std::to_string(port_for(6)), "not a UDP port"},
      {rx + "127.0.0.1:65536", "not a UDP port"},
  };
  for (const auto& [line, says] : refused) {
    const auto t0 = std::chrono::steady_clock::now();
    const Ran r = cli(line);
    EXPECT_EQ(r.code, 2) << line << ": " << r.err;
    EXPECT_NE(r.err.find(says), std::string::npos) << line << ": " << r.err;
    EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(5)) << line;
  }
  for (const std::string& line : {"simplify " + c + " " + o + " --cell-mm 5 --quiet", "simplify " + c + " " + o + " --cell-mm 5e0 --quiet",
                                  "filter " + c + " " + o + " --sor 1000:1.5 --quiet", "filter " + c + " " + o + " --pass-through x:-1.5:5e1 --quiet",
                                  rx + "127.0.0.1:" + std::to_string(port_for(6))}) {
    const Ran r = cli(line);
    EXPECT_EQ(r.code, 0) << line << ": " << r.err;
  }
}

// ---- 8. The usb: source's settings ------------------------------------------------------------

TEST(Trust, TheUsbSourcesSettingsAreParsedStrictly) {
  for (const char* bad : {"usb:1209:5353,timeout-ms=0x10", "usb:1209:5353,timeout-ms=5", "usb:1209:5353,give-up=0",
                          "usb:1209:5353,give-up=+3", "usb:1209:5353,reconnect=maybe", "usb:1209:5353,reconnect=010",
                          "usb:1209:5353,speed=9"}) {
    const Ran r = cli(std::string("run --source ") + bad + " --quiet");
    EXPECT_EQ(r.code, 2) << bad << ": " << r.err;
    EXPECT_NE(r.err.find("--source usb:"), std::string::npos) << bad << ": " << r.err;
  }
  // Well formed: it gets as far as looking for the device (none here: exit 1, said by name).
  const Ran ok = cli("run --source usb:1209:5353,serial=X,timeout-ms=5000,give-up=10,reconnect=off --quiet");
  EXPECT_EQ(ok.code, 1) << ok.err;
  EXPECT_NE(ok.err.find("usb:1209:5353"), std::string::npos) << ok.err;
}
