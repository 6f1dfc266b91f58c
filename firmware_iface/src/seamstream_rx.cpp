// The deprecated calls are defined here: no warning for their own definitions.
#define SEAMSTREAM_NO_DEPRECATED_WARNINGS
// C ABI over proto::frame::Receiver.
#include "seamstream/seamstream_rx.h"

#include <cstdint>
#include <new>

#include "seamstream/proto/out/frame.hpp"
#include "seam_vertex.hpp"

namespace fr = seamstream::proto::frame;

struct ss_rx {
  fr::Receiver rx;
  fr::Mac mac;
  bool has_mac;
  ss_rx_points_fn fn;
  void* ctx;
  std::uint32_t sequence;
  ss_rx_seam_fn seam_fn;
  void* seam_ctx;
  ss_rx_point out[32];  // the Receiver hands points on 32 at a time at most
};

static_assert(sizeof(ss_rx) + 15 <= SS_RX_MEMORY_BYTES, "SS_RX_MEMORY_BYTES holds an instance at any alignment");

namespace {
void on_cell(void* c, const fr::FrameHeader& h, const seamstream::Point* p, std::size_t n, seamstream::PointClass cls) {
  auto* s = static_cast<ss_rx*>(c);
  if (s->fn == nullptr) return;
  constexpr std::size_t kOut = sizeof s->out / sizeof s->out[0];
  for (std::size_t done = 0; done < n;) {
    const std::size_t m = n - done < kOut ? n - done : kOut;
    for (std::size_t i = 0; i < m; ++i) {
      const seamstream::Point& q = p[done + i];
      s->out[i] = ss_rx_point{q.x_mm, q.y_mm, q.z_mm, static_cast<std::uint8_t>(cls == seamstream::PointClass::kSteep)};
    }
    s->fn(s->ctx, s->out, m, h.sequence);
    done += m;
  }
}

void on_seam(void* c, const fr::FrameHeader& h, const seamstream::seam::SeamVertex& v) {
  auto* s = static_cast<ss_rx*>(c);
  if (s->seam_fn == nullptr) return;
  const ss_seam_vertex o = seamstream::cabi::to_c(v);
  s->seam_fn(s->seam_ctx, &o, h.sequence);
}
}  // namespace

extern "C" {

size_t ss_rx_required_bytes(void) { return (sizeof(ss_rx) + 15) / 16 * 16; }

ss_status ss_rx_create(void* mem, size_t len, const ss_rx_mac* mac, ss_rx_points_fn fn, void* ctx, ss_rx** out) {
  if (mem == nullptr || out == nullptr || (mac != nullptr && mac->compute == nullptr)) return SS_ERR_ARGUMENT;
  if (reinterpret_cast<std::uintptr_t>(mem) % 16 != 0) return SS_ERR_MISALIGNED;
  if (len < sizeof(ss_rx)) return SS_ERR_TOO_SMALL;
  auto* s = new (mem) ss_rx();
  s->has_mac = mac != nullptr;
  if (mac) {
    s->mac.compute = mac->compute;
    s->mac.ctx = mac->ctx;
    s->mac.key_check = mac->key_check;
  }
  s->fn = fn;
  s->ctx = ctx;
  s->rx.init(s->has_mac ? &s->mac : nullptr, &on_cell, s);
  s->rx.set_seam_callback(&on_seam, s);
  *out = s;
  return SS_OK;
}

ss_rx_result ss_rx_frame(ss_rx* rx, const uint8_t* data, size_t len) {
  if (rx == nullptr) return SS_RX_BAD_ARGUMENT;
  switch (rx->rx.receive(data, len)) {
    case fr::Result::kOk: return SS_RX_OK;
    case fr::Result::kTooShort: return SS_RX_TOO_SHORT;
    case fr::Result::kBadMagic: return SS_RX_BAD_MAGIC;
    case fr::Result::kBadVersion: return SS_RX_BAD_VERSION;
    case fr::Result::kBadCrc: return SS_RX_BAD_CRC;
    case fr::Result::kBadFormat: return SS_RX_BAD_FORMAT;
    case fr::Result::kKeyMismatch: return SS_RX_KEY_MISMATCH;
    case fr::Result::kForged: return SS_RX_FORGED;
    case fr::Result::kReplayed: return SS_RX_REPLAYED;
    case fr::Result::kUnexpectedAuth: return SS_RX_NOT_AUTHENTICATED;
  }
  return SS_RX_BAD_FORMAT;
}

void ss_rx_get_stats(const ss_rx* rx, ss_rx_stats* o) {
  if (rx == nullptr || o == nullptr) return;
  const auto& s = rx->rx.stats();
  *o = ss_rx_stats{s.frames, s.accepted, s.points, s.too_short, s.bad_magic, s.bad_version, s.bad_crc, s.bad_format,
                   s.key_mismatch, s.forged, s.replayed, s.unexpected_auth, s.lost};
}

void ss_rx_set_seam_callback(ss_rx* rx, ss_rx_seam_fn fn, void* ctx) {
  if (rx == nullptr) return;
  rx->seam_fn = fn;
  rx->seam_ctx = ctx;
}

void ss_rx_get_seam_stats(const ss_rx* rx, ss_rx_seam_stats* o) {
  if (rx == nullptr || o == nullptr) return;
  const auto& s = rx->rx.stats();
  *o = ss_rx_seam_stats{s.seam_frames, s.seam_vertices, s.heartbeats, s.unknown_kind, s.reordered};
}

uint64_t ss_rx_freshness(const ss_rx* rx) { return rx == nullptr ? 0 : rx->rx.freshness(); }

void ss_rx_set_freshness_floor(ss_rx* rx, uint64_t freshness) {
  if (rx != nullptr) rx->rx.set_freshness_floor(freshness);
}

const char* ss_rx_result_name(ss_rx_result r) {
  switch (r) {
    case SS_RX_OK: return "ok";
    case SS_RX_TOO_SHORT: return "too short";
    case SS_RX_BAD_MAGIC: return "bad magic";
    case SS_RX_BAD_VERSION: return "bad version";
    case SS_RX_BAD_CRC: return "bad crc";
    case SS_RX_BAD_FORMAT: return "bad format";
    case SS_RX_KEY_MISMATCH: return "key mismatch";
    case SS_RX_FORGED: return "forged";
    case SS_RX_REPLAYED: return "replayed";
    case SS_RX_NOT_AUTHENTICATED: return "not authenticated";
    case SS_RX_BAD_ARGUMENT: return "bad argument";
    case SS_RX_BUFFER_TOO_SMALL: return "buffer too small";
    case SS_RX_MISALIGNED: return "misaligned";
  }
  return "unknown";
}

}  // extern "C"
