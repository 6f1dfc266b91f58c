// Makes the damaged test captures from the clean one the emulator recorded:
//   make_damaged_captures tests/data/sspf_clean.pcap tests/data
// The clean capture holds 82 profiles (two sensors alternating, sequence p / 2 for profile p),
// each in 4 datagrams, in order: profile p is datagrams 4p .. 4p + 3. Every variant below changes
// that in one known way; tests/drivers/capture_replay_test.cpp states the counters each must give.
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "seamstream/core/bytes.hpp"
#include "seamstream/core/crc32c.hpp"
#include "seamstream/drivers/pcap_io.hpp"
#include "seamstream/proto/in/profile.hpp"

namespace dr = seamstream::drivers;
namespace pr = seamstream::proto;

struct Dg {
  dr::Datagram d;
  std::vector<std::uint8_t> bytes;
};

static void recrc(std::vector<std::uint8_t>& b) {
  seamstream::le::put32(b.data() + b.size() - 4, seamstream::crc32c(b.data(), b.size() - 4));
}

static bool save(const std::string& path, const std::vector<Dg>& v, std::size_t mtu = 1500) {
  std::string err;
  auto w = dr::PcapWriter::create(path, &err);
  if (!w) {
    std::fprintf(stderr, "%s\n", err.c_str());
    return false;
  }
  for (const Dg& g : v) {
    dr::Datagram d = g.d;
    d.data = g.bytes.data();
    d.len = g.bytes.size();
    w->write(d, mtu);
  }
  w->close();
  std::printf("%s: %zu datagrams\n", path.c_str(), v.size());
  return true;
}

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: make_damaged_captures CLEAN.pcap OUTDIR\n");
    return 2;
  }
  std::string err;
  auto rd = dr::PcapReader::open(argv[1], &err);
  if (!rd) {
    std::fprintf(stderr, "%s\n", err.c_str());
    return 1;
  }
  std::vector<Dg> clean;
  dr::Datagram d;
  while (rd->next(&d, &err)) clean.push_back({d, std::vector<std::uint8_t>(d.data, d.data + d.len)});
  if (clean.size() != 328) {
    std::fprintf(stderr, "expected 328 datagrams, got %zu\n", clean.size());
    return 1;
  }
  const std::string out = argv[2];
  auto dg = [&](std::size_t profile, std::size_t frag) { return 4 * profile + frag; };

  {  // truncated: one datagram cut to 30 bytes (too short), one 7 bytes short (its CRC fails)
    auto v = clean;
    v[10].bytes.resize(30);
    v[21].bytes.resize(v[21].bytes.size() - 7);
    save(out + "/sspf_truncated.pcap", v);
  }
  {  // bad CRC: one byte flipped in profile 10's second fragment
    auto v = clean;
    v[dg(10, 1)].bytes[100] ^= 0x5A;
    save(out + "/sspf_bad_crc.pcap", v);
  }
  {  // wrong version, CRC right
    auto v = clean;
    v[dg(12, 2)].bytes[pr::off::kVersion] = 2;
    recrc(v[dg(12, 2)].bytes);
    save(out + "/sspf_bad_version.pcap", v);
  }
  {  // impossible counts, CRC right: a fragment past its profile, a fragment index past the count
    auto v = clean;
    seamstream::le::put16(v[dg(15, 1)].bytes.data() + pr::off::kFragPoints, 5000);
    recrc(v[dg(15, 1)].bytes);
    seamstream::le::put16(v[dg(15, 2)].bytes.data() + pr::off::kFragIndex, 9);
    recrc(v[dg(15, 2)].bytes);
    save(out + "/sspf_bad_count.pcap", v);
  }
  {  // reordered: profiles 20 and 22 (sensor 0, sequences 10 and 11) swap places
    auto v = clean;
    for (int f = 0; f < 4; ++f) std::swap(v[dg(20, f)], v[dg(22, f)]);
    save(out + "/sspf_reordered.pcap", v);
  }
  {  // duplicated: one fragment twice in a row, and all of profile 30 again after profile 31
    std::vector<Dg> v;
    for (std::size_t i = 0; i < clean.size(); ++i) {
      v.push_back(clean[i]);
      if (i == 100) v.push_back(clean[i]);
      if (i == dg(31, 3))
        for (int f = 0; f < 4; ++f) v.push_back(clean[dg(30, f)]);
    }
    save(out + "/sspf_duplicated.pcap", v);
  }
  {  // lost: profiles 40 and 41 (both sensors' sequence 20) vanish, and one fragment of profile 50
    std::vector<Dg> v;
    for (std::size_t i = 0; i < clean.size(); ++i) {
      if (i / 4 == 40 || i / 4 == 41 || i == dg(50, 1)) continue;
      v.push_back(clean[i]);
    }
    save(out + "/sspf_lost.pcap", v);
  }
  {  // stray: six datagrams from another host interleaved (copies of real ones)
    std::vector<Dg> v;
    for (std::size_t i = 0; i < clean.size(); ++i) {
      v.push_back(clean[i]);
      if (i % 60 == 7) {
        Dg s = clean[i];
        s.d.src_ip = 0x0A090909;  // 10.9.9.9
        s.d.src_port = 5555;
        v.push_back(s);
      }
    }
    save(out + "/sspf_stray.pcap", v);
  }
  {  // sequence numbers run over 2^32
    auto v = clean;
    for (Dg& g : v) {
      const std::uint32_t s = seamstream::le::u32(g.bytes.data() + pr::off::kSequence);
      seamstream::le::put32(g.bytes.data() + pr::off::kSequence, s + 0xFFFFFFF0u);
      recrc(g.bytes);
    }
    save(out + "/sspf_wrap.pcap", v);
  }
  // IPv4 fragments: every datagram over 552 bytes split at a 576-byte MTU
  save(out + "/sspf_ip_fragments.pcap", clean, 576);
  return 0;
}
