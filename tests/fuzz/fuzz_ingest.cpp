// libFuzzer target: the packet parser and the reassembler behind it. Input: a sequence of
// datagrams, each prefixed by a 2-byte length (so one input exercises reassembly across
// datagrams). Built with clang -fsanitize=fuzzer,address,undefined (tests/fuzz/CMakeLists.txt).
#include <cstddef>
#include <cstdint>
#include <vector>

#include "seamstream/proto/in/ingest.hpp"
#include "seamstream/proto/in/profile.hpp"
#include "seamstream/proto/in/reassembler.hpp"
#include "seamstream/proto/in/vlp16.hpp"

namespace pr = seamstream::proto;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static std::vector<unsigned char> mem;
  pr::ReassemblyConfig c;
  c.slots = 4;
  c.max_points = 2048;
  c.timeout_ns = 1000;
  c.deliver_incomplete = size > 0 && (data[0] & 1);
  if (mem.empty()) mem.resize(pr::Reassembler::required_bytes(c) + 16);
  auto* arena = reinterpret_cast<void*>((reinterpret_cast<std::uintptr_t>(mem.data()) + 15) / 16 * 16);
  std::uint64_t points = 0;
  auto* re = pr::Reassembler::create(c, arena, mem.size() - 16,
                                     [](void* ctx, const seamstream::Scanline& l) {
                                       auto* n = static_cast<std::uint64_t*>(ctx);
                                       for (std::size_t i = 0; i < l.count; ++i) *n += l.points[i].tag & 1;  // touch every point
                                     },
                                     &points);
  pr::Ingest ingest(re, {});
  std::uint64_t t = 0;
  std::size_t off = 1;
  while (off + 2 <= size) {
    const std::size_t len = static_cast<std::size_t>(data[off] | (data[off + 1] << 8));
    off += 2;
    const std::size_t n = len < size - off ? len : size - off;
    // The datagram is copied to its own buffer so ASan sees its true end.
    std::vector<std::uint8_t> dg(data + off, data + off + n);
    ingest.datagram(0, 0, dg.data(), dg.size(), t);
    std::uint32_t seq = 0;
    (void)pr::vlp16::decode(dg.data(), dg.size(), &seq, nullptr, nullptr, nullptr);
    t += 400;
    ingest.tick(t);
    off += n;
  }
  ingest.flush();
  const auto& s = ingest.stats();
  if (s.datagrams != s.accepted + s.stray + s.rejected()) __builtin_trap();  // counters must add up
  return 0;
}
