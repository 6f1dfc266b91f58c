// libFuzzer target: the robot-link frame receiver (SSRF decoding, freshness, authentication).
// The input is one frame; its last four bytes are overwritten with the CRC-32C of the rest, so
// mutations get past the checksum and exercise the header and the varint payload. The first byte
// of the input chooses an authenticating receiver (a fixed stand-in MAC) or a plain one.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "seamstream/core/bytes.hpp"
#include "seamstream/core/crc32c.hpp"
#include "seamstream/proto/out/frame.hpp"

namespace fr = seamstream::proto::frame;

namespace {
void stand_in_mac(void*, const std::uint8_t* d, std::size_t n, std::uint64_t fv, std::uint8_t out[fr::kMacBytes]) {
  std::uint64_t h = fv ^ 0x9E3779B97F4A7C15ull;
  for (std::size_t i = 0; i < n; ++i) h = (h ^ d[i]) * 0x100000001B3ull;
  std::memcpy(out, &h, fr::kMacBytes);
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 2) return 0;
  const bool authenticated = data[0] & 1;
  std::vector<std::uint8_t> f(data + 1, data + size);
  if (f.size() >= fr::kCrcBytes) seamstream::le::put32(f.data() + f.size() - 4, seamstream::crc32c(f.data(), f.size() - 4));
  fr::Mac mac;
  mac.compute = &stand_in_mac;
  fr::Receiver rx;
  std::uint64_t touched = 0;
  rx.init(authenticated ? &mac : nullptr,
          [](void* ctx, const fr::FrameHeader&, const seamstream::Point* p, std::size_t n, seamstream::PointClass) {
            for (std::size_t i = 0; i < n; ++i) *static_cast<std::uint64_t*>(ctx) += p[i].x_mm > 0.0f;
          },
          &touched);
  rx.set_seam_callback(
      [](void* ctx, const fr::FrameHeader&, const seamstream::seam::SeamVertex& v) {
        *static_cast<std::uint64_t*>(ctx) += v.leg_flange_mm > 1.0f;
      },
      &touched);
  (void)rx.receive(f.data(), f.size());
  (void)rx.receive(f.data(), f.size());  // the same frame again: the replay path
  return 0;
}
