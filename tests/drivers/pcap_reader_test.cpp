// The capture reader on frames built here byte by byte from the formats' own definitions (the
// libpcap file format, IEEE 802.1Q/802.1ad tags, RFC 791 fragmentation, RFC 768 UDP), not by the
// project's PcapWriter: what a foreign capture holds must come out as its standards say.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <initializer_list>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "seamstream/core/bytes.hpp"
#include "seamstream/drivers/pcap_io.hpp"

namespace dr = seamstream::drivers;

namespace {

using Bytes = std::vector<std::uint8_t>;

// Appends through resize and index (GCC 12 at -O3 warns falsely on small vector inserts).
void put(Bytes* b, std::initializer_list<std::uint32_t> v) {
  std::size_t at = b->size();
  b->resize(at + v.size());
  for (std::uint32_t x : v) (*b)[at++] = static_cast<std::uint8_t>(x);
}
void le32(Bytes* b, std::uint32_t v) {
  b->resize(b->size() + 4);
  seamstream::le::put32(b->data() + b->size() - 4, v);
}
void be16(Bytes* b, std::uint32_t v) { put(b, {(v >> 8) & 0xFF, v & 0xFF}); }

// A classic pcap file: the 24-byte global header (magic a1b2c3d4 written little endian, version
// 2.4, snaplen 65535, link type 1 = Ethernet), then per frame a 16-byte record header.
struct Capture {
  Bytes file;
  Capture() {
    le32(&file, 0xA1B2C3D4u);
    put(&file, {2, 0, 4, 0});
    le32(&file, 0);  // thiszone
    le32(&file, 0);  // sigfigs
    le32(&file, 65535);
    le32(&file, 1);
  }
  void frame(std::uint32_t sec, const Bytes& f) {
    le32(&file, sec);
    le32(&file, 0);
    le32(&file, static_cast<std::uint32_t>(f.size()));
    le32(&file, static_cast<std::uint32_t>(f.size()));
    file.insert(file.end(), f.begin(), f.end());
  }
  std::string save(const char* name) const {
    const auto p = std::filesystem::temp_directory_path() / (std::string(name) + "_" + std::to_string(::getpid()) + ".pcap");
    std::ofstream(p, std::ios::binary).write(reinterpret_cast<const char*>(file.data()), static_cast<std::streamsize>(file.size()));
    return p.string();
  }
};

// Ethernet II: destination, source, then `tags` (each a TPID and a TCI), then the IPv4 ethertype.
Bytes ethernet(const std::vector<std::uint16_t>& tpids) {
  Bytes b;
  put(&b, {0x02, 0, 0, 0, 0, 2, 0x02, 0, 0, 0, 0, 1});
  for (std::uint16_t t : tpids) {
    be16(&b, t);
    be16(&b, 0x0123);  // priority 0, VLAN 291
  }
  be16(&b, 0x0800);
  return b;
}

// An IPv4 header (20 bytes, no options) for `payload` bytes at fragment offset `off8` (8-byte units).
void ipv4(Bytes* b, std::uint16_t id, bool more, std::uint32_t off8, std::size_t payload) {
  put(b, {0x45, 0});
  be16(b, static_cast<std::uint32_t>(20 + payload));
  be16(b, id);
  be16(b, (more ? 0x2000u : 0u) | off8);
  put(b, {64, 17});  // TTL; protocol 17, UDP
  be16(b, 0);        // header checksum: not checked by a capture reader
  put(b, {192, 168, 0, 10, 192, 168, 0, 20});
}

// A UDP datagram (8-byte header, checksum 0 = none) from port 7000 to `port`.
Bytes udp(std::uint16_t port, const std::string& text) {
  Bytes u;
  be16(&u, 7000);
  be16(&u, port);
  be16(&u, static_cast<std::uint32_t>(8 + text.size()));
  be16(&u, 0);
  u.insert(u.end(), text.begin(), text.end());
  return u;
}

Bytes whole(const std::vector<std::uint16_t>& tags, std::uint16_t port, const std::string& text) {
  Bytes f = ethernet(tags);
  const Bytes u = udp(port, text);
  ipv4(&f, 1, false, 0, u.size());
  f.insert(f.end(), u.begin(), u.end());
  return f;
}

// Bytes [from, to) of the UDP datagram as one IPv4 fragment.
Bytes fragment(const Bytes& u, std::uint16_t id, std::size_t from, std::size_t to, bool more) {
  EXPECT_LE(to, u.size());
  to = std::min(to, u.size());
  Bytes f = ethernet({});
  ipv4(&f, id, more, static_cast<std::uint32_t>(from / 8), to - from);
  f.insert(f.end(), u.begin() + static_cast<long>(from), u.begin() + static_cast<long>(to));
  return f;
}

struct Read {
  std::vector<std::pair<std::uint16_t, std::string>> got;  // destination port, payload
  dr::PcapReadStats st;
};

Read read_all(const std::string& path) {
  Read r;
  std::string err;
  auto rd = dr::PcapReader::open(path, &err);
  EXPECT_TRUE(rd) << err;
  if (!rd) return r;
  dr::Datagram d;
  while (rd->next(&d, &err)) r.got.emplace_back(d.dst_port, std::string(reinterpret_cast<const char*>(d.data), d.len));
  EXPECT_TRUE(err.empty()) << err;
  r.st = rd->stats();
  std::filesystem::remove(path);
  return r;
}

}  // namespace

TEST(PcapReader, VlanTaggedFramesAreReadThroughTheirTags) {
  Capture c;
  c.frame(1, whole({}, 2001, "untagged"));
  c.frame(1, whole({0x8100}, 2002, "one 802.1Q tag"));
  c.frame(1, whole({0x88A8, 0x8100}, 2003, "802.1ad outer, 802.1Q inner"));
  const Read r = read_all(c.save("vlan"));
  ASSERT_EQ(r.got.size(), 3u);
  EXPECT_EQ(r.got[0], std::make_pair(std::uint16_t{2001}, std::string("untagged")));
  EXPECT_EQ(r.got[1], std::make_pair(std::uint16_t{2002}, std::string("one 802.1Q tag")));
  EXPECT_EQ(r.got[2], std::make_pair(std::uint16_t{2003}, std::string("802.1ad outer, 802.1Q inner")));
  EXPECT_EQ(r.st.frames, 3u);
  EXPECT_EQ(r.st.not_ipv4 + r.st.truncated, 0u);
}

TEST(PcapReader, FragmentsFollowRfc791AndEveryOneIsAccountedFor) {
  Capture c;
  // A: 8 + 40 = 48 UDP bytes in two fragments (24 + 24, the first a multiple of 8), last one first.
  const Bytes a = udp(3001, "forty bytes of datagram A, in fragments.");
  ASSERT_EQ(a.size(), 48u);
  c.frame(10, fragment(a, 11, 24, 48, false));
  c.frame(10, fragment(a, 11, 0, 24, true));
  // B: a first fragment of 20 bytes with more to come is against RFC 791 (not 8-byte units): refused,
  // so B never completes; its last fragment stays alone and is dropped at the end of the capture.
  const Bytes b = udp(3002, "datagram B: its first fragment is bad...");
  ASSERT_EQ(b.size(), 48u);
  c.frame(11, fragment(b, 12, 0, 20, true));
  c.frame(11, fragment(b, 12, 24, 48, false));
  // C: its second half comes 31 s after the first, past the 30 s reassembly timeout: the stale half
  // is dropped when the late one arrives, and the late one alone at the end.
  const Bytes d = udp(3003, "datagram C: its halves are 31 s apart...");
  ASSERT_EQ(d.size(), 48u);
  c.frame(12, fragment(d, 13, 0, 24, true));
  c.frame(43, fragment(d, 13, 24, 48, false));
  // D: whole again, after all that.
  c.frame(44, whole({}, 3004, "D"));
  const Read r = read_all(c.save("frag"));
  ASSERT_EQ(r.got.size(), 2u);
  EXPECT_EQ(r.got[0], std::make_pair(std::uint16_t{3001}, std::string("forty bytes of datagram A, in fragments.")));
  EXPECT_EQ(r.got[1], std::make_pair(std::uint16_t{3004}, std::string("D")));
  EXPECT_EQ(r.st.ip_fragments, 6u);
  EXPECT_EQ(r.st.ip_reassembled, 1u);
  EXPECT_EQ(r.st.ip_fragments_used, 2u);     // A's two
  EXPECT_EQ(r.st.ip_fragments_bad, 1u);      // B's first
  EXPECT_EQ(r.st.ip_fragments_dropped, 3u);  // B's last (at the end), C's first (stale), C's last (at the end)
  EXPECT_EQ(r.st.ip_fragments, r.st.ip_fragments_used + r.st.ip_fragments_dropped + r.st.ip_fragments_bad);
  EXPECT_EQ(r.st.datagrams, 2u);
  EXPECT_EQ(r.st.truncated, 0u);
}
