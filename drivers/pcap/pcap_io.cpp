#include "seamstream/drivers/pcap_io.hpp"

#include <pcap/pcap.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "seamstream/core/bytes.hpp"

namespace seamstream::drivers {

namespace le = seamstream::le;

struct PcapReader::Frag {
  bool used = false;
  std::uint32_t src = 0, dst = 0;
  std::uint16_t id = 0;
  std::uint64_t first_ts = 0;
  std::size_t total = 0;        // payload length once the last fragment arrived (0: unknown)
  std::size_t covered = 0;      // payload bytes received
  std::uint32_t count = 0;      // fragments taken into this slot (repeats included)
  std::vector<std::uint8_t> data;
  std::vector<std::uint8_t> have;  // per 8-byte unit
};

namespace {
constexpr std::size_t kFragSlots = 8;
constexpr std::uint64_t kFragTimeoutNs = 30ull * 1000000000ull;  // as Linux' ipfrag_time
}  // namespace

std::unique_ptr<PcapReader> PcapReader::open(const std::string& path, std::string* err) {
  char e[PCAP_ERRBUF_SIZE] = {0};
  pcap_t* p = pcap_open_offline(path.c_str(), e);
  if (p == nullptr) {
    if (err) *err = path + ": " + e;
    return nullptr;
  }
  if (pcap_datalink(p) != DLT_EN10MB) {
    if (err) *err = path + ": link type " + std::to_string(pcap_datalink(p)) + " is not Ethernet";
    pcap_close(p);
    return nullptr;
  }
  auto r = std::unique_ptr<PcapReader>(new PcapReader());
  r->pcap_ = p;
  r->frags_.resize(kFragSlots);
  return r;
}

PcapReader::~PcapReader() {
  if (pcap_) pcap_close(static_cast<pcap_t*>(pcap_));
}

// Gives up the reassemblies at least max_age old at `now` (max_age 0: every one, at the end of the
// capture): their fragments are dropped, and counted.
void PcapReader::drop_incomplete(std::uint64_t now, std::uint64_t max_age) {
  for (Frag& f : frags_)
    if (f.used && now - f.first_ts >= max_age) {
      st_.ip_fragments_dropped += f.count;
      f.used = false;
    }
}

bool PcapReader::next(Datagram* out, std::string* err) {
  auto* p = static_cast<pcap_t*>(pcap_);
  for (;;) {
    pcap_pkthdr* h = nullptr;
    const u_char* d = nullptr;
    const int r = pcap_next_ex(p, &h, &d);
    if (r == PCAP_ERROR_BREAK) {
      drop_incomplete(0, 0);
      return false;
    }
    if (r < 0) {
      if (err) *err = std::string("pcap: ") + pcap_geterr(p);
      drop_incomplete(0, 0);
      return false;
    }
    if (r == 0) continue;
    ++st_.frames;
    const std::uint64_t ts = static_cast<std::uint64_t>(h->ts.tv_sec) * 1000000000ull +
                             static_cast<std::uint64_t>(h->ts.tv_usec) * 1000ull;
    if (h->caplen < h->len || h->caplen < 14) {
      ++st_.truncated;
      continue;
    }
    std::size_t off = 12;
    std::uint16_t type = le::be16(d + off);
    off += 2;
    while (type == 0x8100 || type == 0x88A8) {  // 802.1Q / 802.1ad tags
      if (h->caplen < off + 4) break;
      type = le::be16(d + off + 2);
      off += 4;
    }
    if (type != 0x0800) {
      ++st_.not_ipv4;
      continue;
    }
    if (handle_ipv4(d + off, h->caplen - off, ts, out)) return true;
  }
}

bool PcapReader::handle_ipv4(const std::uint8_t* ip, std::size_t len, std::uint64_t ts, Datagram* out) {
  if (len < 20 || (ip[0] >> 4) != 4) {
    ++st_.truncated;
    return false;
  }
  const std::size_t ihl = static_cast<std::size_t>(ip[0] & 0x0F) * 4;
  std::size_t total = le::be16(ip + 2);
  if (ihl < 20 || total < ihl || ihl + 8 > len) {
    ++st_.truncated;
    return false;
  }
  if (total > len) {
    // Some sensors (Velodyne's position packets) send a wrong IPv4 total length. An unfragmented
    // datagram whose UDP length fits in what was captured is taken at its UDP length, and counted.
    const std::uint16_t fr = le::be16(ip + 6);
    const std::size_t ulen = le::be16(ip + ihl + 4);
    if ((fr & 0x3FFF) != 0 || ip[9] != 17 || ulen < 8 || ihl + ulen > len) {
      ++st_.truncated;
      return false;
    }
    ++st_.ip_length_wrong;
    total = ihl + ulen;
  }
  if (ip[9] != 17) {
    ++st_.not_udp;
    return false;
  }
  const std::uint32_t src = le::be32(ip + 12), dst = le::be32(ip + 16);
  const std::uint16_t frag = le::be16(ip + 6);
  const std::uint8_t* payload = ip + ihl;
  std::size_t plen = total - ihl;
  if (((frag & 0x2000) != 0 || (frag & 0x1FFF) != 0) && !add_fragment(ip, ihl, ts, &payload, &plen)) return false;
  if (plen < 8) {
    ++st_.truncated;
    return false;
  }
  const std::size_t ulen = le::be16(payload + 4);
  if (ulen < 8 || ulen > plen) {
    ++st_.truncated;
    return false;
  }
  out->ts_ns = ts;
  out->src_ip = src;
  out->dst_ip = dst;
  out->src_port = le::be16(payload);
  out->dst_port = le::be16(payload + 2);
  out->data = payload + 8;
  out->len = ulen - 8;
  ++st_.datagrams;
  return true;
}

bool PcapReader::add_fragment(const std::uint8_t* ip, std::size_t ihl, std::uint64_t ts, const std::uint8_t** payload,
                              std::size_t* plen_io) {
  const std::uint16_t frag = le::be16(ip + 6);
  const bool more = (frag & 0x2000) != 0;
  const std::size_t frag_off = static_cast<std::size_t>(frag & 0x1FFF) * 8;
  const std::size_t plen = *plen_io;
  ++st_.ip_fragments;
  // RFC 791: every fragment but the last carries a multiple of 8 bytes, and none reaches past
  // 64 KiB. Refused before it can take (or evict) a slot.
  if (frag_off + plen > 65535 || (more && plen % 8 != 0)) {
    ++st_.ip_fragments_bad;
    return false;
  }
  drop_incomplete(ts, kFragTimeoutNs + 1);  // stale reassemblies first
  Frag* slot = fragment_slot(le::be32(ip + 12), le::be32(ip + 16), le::be16(ip + 4), ts);
  ++slot->count;
  for (std::size_t u = frag_off / 8; u < (frag_off + plen + 7) / 8; ++u) {
    if (!slot->have[u]) {
      slot->have[u] = 1;
      const std::size_t lo = u * 8, hi = std::min(lo + 8, frag_off + plen);
      slot->covered += hi - lo;
    }
  }
  std::memcpy(slot->data.data() + frag_off, ip + ihl, plen);
  if (!more) slot->total = frag_off + plen;
  if (slot->total == 0 || slot->covered < slot->total) return false;
  slot->used = false;
  ++st_.ip_reassembled;
  st_.ip_fragments_used += slot->count;
  whole_.assign(slot->data.begin(), slot->data.begin() + static_cast<long>(slot->total));
  *payload = whole_.data();
  *plen_io = slot->total;
  return true;
}

PcapReader::Frag* PcapReader::fragment_slot(std::uint32_t src, std::uint32_t dst, std::uint16_t id, std::uint64_t ts) {
  Frag* slot = nullptr;
  for (Frag& f : frags_)
    if (f.used && f.src == src && f.dst == dst && f.id == id) slot = &f;
  if (slot != nullptr) return slot;
  for (Frag& f : frags_)
    if (!f.used) {
      slot = &f;
      break;
    }
  if (slot == nullptr) {  // all busy: drop the oldest
    slot = &*std::min_element(frags_.begin(), frags_.end(),
                              [](const Frag& a, const Frag& b) { return a.first_ts < b.first_ts; });
    st_.ip_fragments_dropped += slot->count;
  }
  slot->used = true;
  slot->src = src;
  slot->dst = dst;
  slot->id = id;
  slot->first_ts = ts;
  slot->total = 0;
  slot->covered = 0;
  slot->count = 0;
  slot->data.assign(65536, 0);
  slot->have.assign(65536 / 8, 0);
  return slot;
}

std::unique_ptr<PcapWriter> PcapWriter::create(const std::string& path, std::string* err) {
  pcap_t* p = pcap_open_dead(DLT_EN10MB, 65535);
  if (p == nullptr) {
    if (err) *err = "pcap_open_dead failed";
    return nullptr;
  }
  pcap_dumper_t* d = pcap_dump_open(p, path.c_str());
  if (d == nullptr) {
    if (err) *err = path + ": " + pcap_geterr(p);
    pcap_close(p);
    return nullptr;
  }
  auto w = std::unique_ptr<PcapWriter>(new PcapWriter());
  w->pcap_ = p;
  w->dumper_ = d;
  w->path_ = path;
  return w;
}

PcapWriter::~PcapWriter() { (void)close(); }

bool PcapWriter::close(std::string* err) {
  if (dumper_) {
    auto* d = static_cast<pcap_dumper_t*>(dumper_);
    if (error_.empty() && (pcap_dump_flush(d) != 0 || std::ferror(pcap_dump_file(d))))
      error_ = path_ + ": write failed: " + std::strerror(errno);
    pcap_dump_close(d);
  }
  if (pcap_) pcap_close(static_cast<pcap_t*>(pcap_));
  dumper_ = nullptr;
  pcap_ = nullptr;
  if (!error_.empty() && err) *err = error_;
  return error_.empty();
}

namespace {
void put_be16(std::uint8_t* p, std::uint16_t v) {
  p[0] = static_cast<std::uint8_t>(v >> 8);
  p[1] = static_cast<std::uint8_t>(v);
}
void put_be32(std::uint8_t* p, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (24 - 8 * i));
}
}  // namespace

void PcapWriter::frame(const Datagram& d, const std::uint8_t* ip_payload, std::size_t len, std::uint16_t frag_field) {
  buf_.assign(14 + 20 + len, 0);
  std::uint8_t* e = buf_.data();
  const std::uint8_t dst_mac[6] = {0x02, 0, 0, 0, 0, 0x02}, src_mac[6] = {0x02, 0, 0, 0, 0, 0x01};
  std::memcpy(e, dst_mac, 6);
  std::memcpy(e + 6, src_mac, 6);
  put_be16(e + 12, 0x0800);
  std::uint8_t* ip = e + 14;
  ip[0] = 0x45;
  put_be16(ip + 2, static_cast<std::uint16_t>(20 + len));
  put_be16(ip + 4, ip_id_);
  put_be16(ip + 6, frag_field);
  ip[8] = 64;
  ip[9] = 17;
  put_be32(ip + 12, d.src_ip);
  put_be32(ip + 16, d.dst_ip);
  std::uint32_t sum = 0;
  for (int i = 0; i < 20; i += 2) sum += static_cast<std::uint32_t>(ip[i] << 8 | ip[i + 1]);
  while (sum >> 16) sum = (sum & 0xFFFF) + (sum >> 16);
  put_be16(ip + 10, static_cast<std::uint16_t>(~sum));
  std::memcpy(ip + 20, ip_payload, len);
  pcap_pkthdr h{};
  h.ts.tv_sec = static_cast<time_t>(d.ts_ns / 1000000000ull);
  h.ts.tv_usec = static_cast<suseconds_t>((d.ts_ns % 1000000000ull) / 1000ull);
  h.caplen = h.len = static_cast<bpf_u_int32>(buf_.size());
  pcap_dump(static_cast<u_char*>(dumper_), &h, buf_.data());
  ++frames_;
}

bool PcapWriter::write(const Datagram& d, std::size_t mtu) {
  if (!dumper_ || !error_.empty() || d.len + 8 > 65515) return false;
  std::vector<std::uint8_t> udp(8 + d.len);
  put_be16(udp.data(), d.src_port);
  put_be16(udp.data() + 2, d.dst_port);
  put_be16(udp.data() + 4, static_cast<std::uint16_t>(8 + d.len));
  // UDP checksum 0: not computed (allowed for IPv4).
  if (d.len) std::memcpy(udp.data() + 8, d.data, d.len);
  const std::size_t room = ((mtu > 28 ? mtu : 28) - 20) / 8 * 8;
  if (udp.size() <= mtu - 20) {
    frame(d, udp.data(), udp.size(), 0x4000);  // don't fragment
  } else {
    for (std::size_t off = 0; off < udp.size(); off += room) {
      const std::size_t n = std::min(room, udp.size() - off);
      const bool more = off + n < udp.size();
      frame(d, udp.data() + off, n, static_cast<std::uint16_t>((more ? 0x2000 : 0) | (off / 8)));
    }
  }
  ++ip_id_;
  if (std::ferror(pcap_dump_file(static_cast<pcap_dumper_t*>(dumper_)))) {
    error_ = path_ + ": write failed: " + std::strerror(errno);
    return false;
  }
  return true;
}

}  // namespace seamstream::drivers
