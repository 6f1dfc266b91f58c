// Key files and the persisted freshness of the robot link (drivers/auth.hpp): what the trust
// review found (keys written 0644, overwritten, through symlinks; 0666 and all-zero keys taken).
#include <gtest/gtest.h>
#include <chrono>
#include <random>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "seamstream/core/bytes.hpp"
#include "seamstream/drivers/auth.hpp"

namespace dr = seamstream::drivers;
namespace fs = std::filesystem;

namespace {
fs::path scratch(const char* name) {
  const fs::path d = fs::temp_directory_path() / ("seamstream_auth_" + std::to_string(::getpid())) / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}
std::string slurp(const fs::path& p) {
  std::ifstream i(p);
  return std::string(std::istreambuf_iterator<char>(i), {});
}
void put(const fs::path& p, const std::string& text, mode_t mode) {
  std::ofstream(p) << text;
  ASSERT_EQ(::chmod(p.c_str(), mode), 0);
}
unsigned mode_of(const fs::path& p) {
  struct stat st {};
  EXPECT_EQ(::lstat(p.c_str(), &st), 0);
  return static_cast<unsigned>(st.st_mode & 07777);
}
}  // namespace

TEST(KeyFiles, AGeneratedKeyIsPrivateAndNeverOverwrittenOrFollowed) {
  const fs::path d = scratch("gen");
  const fs::path k = d / "link.key";
  std::string err;
  ASSERT_TRUE(dr::Key::generate(k.string(), false, &err)) << err;
  EXPECT_EQ(mode_of(k), 0600u);
  const std::string first = slurp(k);
  EXPECT_EQ(first.size(), 65u);  // 64 hex digits and a newline
  EXPECT_FALSE(dr::Key::generate(k.string(), false, &err));
  EXPECT_NE(err.find("exists"), std::string::npos) << err;
  EXPECT_EQ(slurp(k), first);
  ASSERT_TRUE(dr::Key::generate(k.string(), true, &err)) << err;  // --force
  EXPECT_NE(slurp(k), first);
  // A symlink at the key's path: refused; with --force replaced by a file, its target untouched.
  const fs::path target = d / "elsewhere", link = d / "via-link.key";
  put(target, "precious\n", 0644);
  fs::create_symlink(target, link);
  EXPECT_FALSE(dr::Key::generate(link.string(), false, &err));
  ASSERT_TRUE(dr::Key::generate(link.string(), true, &err)) << err;
  EXPECT_FALSE(fs::is_symlink(link));
  EXPECT_EQ(slurp(target), "precious\n");
  EXPECT_EQ(mode_of(link), 0600u);
  // Nothing left behind (no temporary files).
  std::size_t n = 0;
  for (const auto& e : fs::directory_iterator(d)) n += e.path().string().find(".tmp.") != std::string::npos;
  EXPECT_EQ(n, 0u);
  EXPECT_TRUE(dr::Key::load(k.string(), &err)) << err;
}

TEST(KeyFiles, LoadingRefusesOpenModesSymlinksAndWeakKeys) {
  const fs::path d = scratch("load");
  const std::string good = "ce353da1a28fdae5701ce45c302f337a1a8f24af444bf4c38e7420e50c3784a1\n";
  std::string err;
  put(d / "open.key", good, 0644);
  EXPECT_FALSE(dr::Key::load((d / "open.key").string(), &err));
  EXPECT_NE(err.find("mode 0644"), std::string::npos) << err;
  EXPECT_NE(err.find("chmod 600"), std::string::npos) << err;
  put(d / "world.key", good, 0666);
  EXPECT_FALSE(dr::Key::load((d / "world.key").string(), &err));
  put(d / "ok.key", good, 0600);
  EXPECT_TRUE(dr::Key::load((d / "ok.key").string(), &err)) << err;
  fs::create_symlink(d / "ok.key", d / "sym.key");
  EXPECT_FALSE(dr::Key::load((d / "sym.key").string(), &err));
  EXPECT_NE(err.find("symlink"), std::string::npos) << err;
  put(d / "zero.key", std::string(64, '0') + "\n", 0600);
  EXPECT_FALSE(dr::Key::load((d / "zero.key").string(), &err));
  EXPECT_NE(err.find("weak"), std::string::npos) << err;
  put(d / "pattern.key", "0102030401020304010203040102030401020304010203040102030401020304", 0600);
  EXPECT_FALSE(dr::Key::load((d / "pattern.key").string(), &err));
  put(d / "phrase.key", "passwordpasswordpasswordpassword", 0600);  // 32 raw bytes, 7 distinct
  EXPECT_FALSE(dr::Key::load((d / "phrase.key").string(), &err));
  // A random key has about 25 distinct bytes of 32 and 29 distinct steps; the rule is far from it.
  std::uint8_t k[32];
  std::mt19937 rng(7);
  for (int trial = 0; trial < 10000; ++trial) {
    for (auto& b : k) b = static_cast<std::uint8_t>(rng());
    ASSERT_FALSE(dr::Key::weak(k)) << trial;
  }
  // The rule's edges: 9 distinct byte values of 32 are weak, 10 are not (values 0x80 + j^2, whose
  // 10 steps differ, none printable).
  for (int i = 0; i < 32; ++i) k[i] = static_cast<std::uint8_t>(0x80 + (i % 9) * (i % 9));
  EXPECT_TRUE(dr::Key::weak(k));
  for (int i = 0; i < 32; ++i) k[i] = static_cast<std::uint8_t>(0x80 + (i % 10) * (i % 10));
  EXPECT_FALSE(dr::Key::weak(k));
  // Counted: 00 01 .. 1f (32 distinct values, one step), a stride of 97.
  for (int i = 0; i < 32; ++i) k[i] = static_cast<std::uint8_t>(i);
  EXPECT_TRUE(dr::Key::weak(k));
  for (int i = 0; i < 32; ++i) k[i] = static_cast<std::uint8_t>((i * 97 + 13) % 256);
  EXPECT_TRUE(dr::Key::weak(k));
  // Typed: 32 printable bytes of a phrase, 20 distinct values among them.
  const char phrase[] = "Correct horse battery staple 42!";
  std::memcpy(k, phrase, 32);
  EXPECT_TRUE(dr::Key::weak(k));
  k[5] = 0x90;  // one byte outside printable text, and the rest varied enough: not weak
  EXPECT_FALSE(dr::Key::weak(k));
}

TEST(KeyFiles, AFifoOrAHardLinkedKeyIsRefusedAtOnce) {
  const fs::path d = scratch("fifo");
  const std::string good = "ce353da1a28fdae5701ce45c302f337a1a8f24af444bf4c38e7420e50c3784a1\n";
  std::string err;
  ASSERT_EQ(::mkfifo((d / "fifo.key").c_str(), 0600), 0);
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_FALSE(dr::Key::load((d / "fifo.key").string(), &err));  // blocked in open() before, forever
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(1));
  EXPECT_NE(err.find("not a regular file"), std::string::npos) << err;
  put(d / "one.key", good, 0600);
  EXPECT_TRUE(dr::Key::load((d / "one.key").string(), &err)) << err;
  fs::create_hard_link(d / "one.key", d / "two.key");
  EXPECT_FALSE(dr::Key::load((d / "two.key").string(), &err));
  EXPECT_NE(err.find("hard links"), std::string::npos) << err;
  EXPECT_FALSE(dr::Key::load((d / "one.key").string(), &err));
}

TEST(Freshness, TheStateFileRoundTripsAtomicallyAndRefusesDamage) {
  const fs::path d = scratch("fresh");
  const fs::path p = d / "link.key.rx-state";
  std::string err;
  std::uint64_t v = 99;
  ASSERT_TRUE(dr::FreshnessFile::read(p.string(), &v, &err)) << err;
  EXPECT_EQ(v, 0u);  // none yet
  ASSERT_TRUE(dr::FreshnessFile::write(p.string(), (7ull << 32) | 12345u, &err)) << err;
  ASSERT_TRUE(dr::FreshnessFile::read(p.string(), &v, &err)) << err;
  EXPECT_EQ(v, (7ull << 32) | 12345u);
  EXPECT_EQ(slurp(p), "seamstream freshness v1 30064783417\n");  // 7 x 2^32 = 30064771072, + 12345
  EXPECT_EQ(mode_of(p), 0600u);
  ASSERT_TRUE(dr::FreshnessFile::write(p.string(), 8ull << 32, &err)) << err;
  ASSERT_TRUE(dr::FreshnessFile::read(p.string(), &v, &err));
  EXPECT_EQ(v, 8ull << 32);
  put(p, "seamstream freshness v1 12x\n", 0600);
  EXPECT_FALSE(dr::FreshnessFile::read(p.string(), &v, &err));
  put(p, "", 0600);
  EXPECT_FALSE(dr::FreshnessFile::read(p.string(), &v, &err));
  put(p, "seamstream freshness v1 5\n", 0666);  // others could roll it back
  EXPECT_FALSE(dr::FreshnessFile::read(p.string(), &v, &err));
  EXPECT_NE(err.find("chmod 600"), std::string::npos) << err;
  EXPECT_EQ(dr::FreshnessFile::beside("/etc/robot/link.key", true), "/etc/robot/link.key.tx-state");
}

// The authenticator and the key check as docs/robot_link.md defines them, so a robot's own
// implementation interoperates. The expected bytes come from another implementation, Python 3's
// hmac/hashlib (OpenSSL), for the key 00 01 .. 1f:
//   hmac.new(key, msg + ((7 << 32) | 41).to_bytes(8, 'little'), hashlib.sha256).digest()[:8]
//     = d6 23 71 cb cf fa 21 bd
//   hashlib.blake2b(b"seamstream key check v1", digest_size=16, key=key).digest()[:2] = 54 ef
TEST(Authenticator, TheMacAndTheKeyCheckAreTheDocumentedHmacAndBlake2b) {
  std::uint8_t key[32];
  for (int i = 0; i < 32; ++i) key[i] = static_cast<std::uint8_t>(i);
  const auto k = dr::Key::from_bytes(key);
  ASSERT_TRUE(k);
  const seamstream::proto::frame::Mac& mac = k->mac();
  EXPECT_EQ(mac.key_check, 0xEF54u);  // the first two bytes, little endian
  const std::string msg = "SSRF seamstream MAC test vector, 48 bytes long!!";
  ASSERT_EQ(msg.size(), 48u);
  std::uint8_t out[8];
  mac.compute(mac.ctx, reinterpret_cast<const std::uint8_t*>(msg.data()), msg.size(), (7ull << 32) | 41u, out);
  const std::uint8_t want[8] = {0xd6, 0x23, 0x71, 0xcb, 0xcf, 0xfa, 0x21, 0xbd};
  EXPECT_EQ(std::vector<std::uint8_t>(out, out + 8), std::vector<std::uint8_t>(want, want + 8));

  // In a frame: the MAC is over the bytes before it, with the freshness the header states
  // (scan id << 32 | sequence), and sits just before the 4-byte CRC; the header carries the key check.
  namespace fr = seamstream::proto::frame;
  struct Sink {
    std::vector<std::vector<std::uint8_t>> v;
    static void fn(void* c, const std::uint8_t* d, std::size_t n) { static_cast<Sink*>(c)->v.emplace_back(d, d + n); }
  } sink;
  fr::EncoderConfig ec;
  ec.mac = &mac;
  ec.scan_id = 7;
  fr::Encoder enc;
  ASSERT_TRUE(enc.init(ec, &Sink::fn, &sink));
  std::vector<seamstream::Point> pts;
  for (int i = 0; i < 20; ++i) pts.push_back({100.0f + 0.3f * float(i), 5.0f, 2.0f + 0.1f * float(i), 0.0f, 0});
  enc.add_cell(pts.data(), pts.size(), seamstream::PointClass::kSteep, 0, 0);
  enc.flush();
  enc.add_cell(pts.data(), pts.size(), seamstream::PointClass::kFlat, 0, 0);
  enc.flush();
  ASSERT_EQ(sink.v.size(), 2u);
  for (const auto& f : sink.v) {
    ASSERT_GT(f.size(), fr::kHeaderBytes + fr::kMacBytes + fr::kCrcBytes);
    EXPECT_EQ(f[fr::off::kFlags] & fr::kFlagAuthenticated, fr::kFlagAuthenticated);
    EXPECT_EQ(f[fr::off::kKeyCheck] | (f[fr::off::kKeyCheck + 1] << 8), 0xEF54);
    const auto le32 = [&](std::size_t o) { return seamstream::le::u32(f.data() + o); };
    EXPECT_EQ(le32(fr::off::kScanId), 7u);
    const std::uint64_t fresh = (std::uint64_t{le32(fr::off::kScanId)} << 32) | le32(fr::off::kSequence);
    const std::size_t mac_at = f.size() - fr::kCrcBytes - fr::kMacBytes;
    mac.compute(mac.ctx, f.data(), mac_at, fresh, out);
    EXPECT_EQ(std::vector<std::uint8_t>(out, out + 8), std::vector<std::uint8_t>(f.begin() + long(mac_at), f.begin() + long(mac_at + 8)));
  }
  // Each frame its own sequence, so its own freshness.
  EXPECT_FALSE(std::equal(sink.v[0].begin() + fr::off::kSequence, sink.v[0].begin() + fr::off::kSequence + 4,
                          sink.v[1].begin() + fr::off::kSequence));
}
