// SSRF v2: the reduced cloud on its way to the robot. Specification in docs/robot_link.md.
// Encoder (scanner side) and decoder/receiver (robot side) are the same pure code; no sockets,
// no heap: the encoder builds frames in a buffer it owns by value, the decoder reads in place.
//
// A frame carries whole cells of kept points: each cell's origin (delta-coded from the previous
// cell's) and class, then every point as unsigned offsets from that origin, all in `quantum`
// units as LEB128 varints. CRC-32C closes the frame. With a key, a SecOC-style authenticator
// comes before the CRC: a MAC truncated to 8 bytes over the header, the payload and the 64-bit
// freshness value, whose high 32 bits are the scan id (the sender's start counter, persisted by
// it and raised at every start) and whose low 32 bits are the frame sequence. A restarted sender
// is therefore fresh at once, and any frame of an earlier run is old, to a receiver that keeps
// the last value it accepted across its own restarts (drivers/freshness.hpp).
#pragma once

#include <cstddef>
#include <cstdint>

#include "seamstream/core/types.hpp"
#include "seamstream/proto/out/packed.hpp"
#include "seamstream/seam/vertex.hpp"

namespace seamstream::proto::frame {

inline constexpr std::uint8_t kMagic[4] = {'S', 'S', 'R', 'F'};
inline constexpr std::uint8_t kVersion = 2;  ///< 2: freshness = scan id << 32 | sequence
inline constexpr std::size_t kHeaderBytes = 40;
inline constexpr std::size_t kCrcBytes = 4;
inline constexpr std::size_t kMacBytes = 8;
inline constexpr std::size_t kMaxFrame = 65535;
inline constexpr std::uint8_t kFlagAuthenticated = 1u << 0;
/// Bits 1-2 of the flags: what the payload holds. A decoder skips (and counts) a kind it does not
/// know after its checks: new kinds keep the version (docs/robot_link.md, "Versions").
inline constexpr std::uint8_t kKindShift = 1, kKindMask = 3u << kKindShift;
/// Kind 3 is extended: the payload's first byte says what follows. 0-2: a packed cloud (the points
/// range-coded along their scanlines, proto/out/packed.hpp, about half the bytes of kCloud's varints),
/// the byte being its travel axis; 3-255 are for kinds to come (skipped and counted as unknown).
enum class Kind : std::uint8_t { kCloud = 0, kSeam = 1, kHeartbeat = 2, kExtended = 3 };
inline constexpr std::uint8_t kExtPackedCloudLast = 2;
/// True for a frame of reduced points, in either coding (the sink queues these behind seam frames).
bool is_cloud_frame(const std::uint8_t* frame, std::size_t len) noexcept;
/// How the encoder codes cloud frames.
enum class Coding : std::uint8_t { kVarint = 0, kPacked = 1 };
inline constexpr std::size_t kMaxSeamFrame = 4096;  ///< seam frames stay this small (ISO-TP, CAN FD)
inline constexpr std::size_t kMinSeamFrame = 192;   ///< seam frames need max_frame_bytes of at least this

namespace off {
inline constexpr std::size_t kMagic = 0, kVersion = 4, kFlags = 5, kKeyCheck = 6, kScanId = 8, kSequence = 12,
                             kTimestamp = 16, kTravelMin = 24, kTravelMax = 28, kQuantum = 32, kCells = 36, kPoints = 38;
}  // namespace off

/// Message authentication, supplied by the platform (drivers/auth.hpp has libsodium's
/// HMAC-SHA-256). compute() writes the MAC of data || freshness (8 bytes, little endian),
/// truncated to kMacBytes.
struct Mac {
  void (*compute)(void* ctx, const std::uint8_t* data, std::size_t len, std::uint64_t freshness,
                  std::uint8_t out[kMacBytes]) = nullptr;
  void* ctx = nullptr;
  std::uint16_t key_check = 0;  ///< 16 bits derived from the key, so a wrong key is told apart from forgery
};

struct EncoderConfig {
  std::uint32_t quantum_nm = 10000;   ///< 0.01 mm
  std::size_t max_frame_bytes = 1400; ///< one UDP datagram; up to kMaxFrame (ISO-TP: any)
  std::uint32_t scan_id = 0;           ///< the sender's start counter: the freshness value's high bits
  const Mac* mac = nullptr;           ///< null: no authentication
  Coding coding = Coding::kPacked;     ///< kVarint for a robot whose decoder predates kind 3
};

struct EncoderStats {
  std::uint64_t frames = 0, bytes = 0, points = 0, cells = 0;
  std::uint64_t seam_frames = 0, seam_vertices = 0, heartbeats = 0;
  std::uint64_t seam_dropped = 0;  ///< vertices not sent: max_frame_bytes under kMinSeamFrame
  std::uint64_t cells_split = 0;          ///< cells larger than one frame, carried over several
  std::uint64_t points_unrepresentable = 0;  ///< NaN or beyond +-2^31 quanta: dropped, counted
};

/// A finished frame; valid during the call only.
using FrameFn = void (*)(void* ctx, const std::uint8_t* frame, std::size_t len);

class Encoder {
 public:
  /// Fixed-size buffer; false when the config is unusable (frame too small or large, quantum 0).
  [[nodiscard]] bool init(const EncoderConfig& cfg, FrameFn fn, void* ctx) noexcept;
  /// Adds one cell's kept points; emits frames as they fill. travel_mm is the point's coordinate
  /// along the travel axis (for the frame's travel span). O(n).
  void add_cell(const Point* pts, std::size_t n, PointClass cls, std::uint64_t timestamp_ns, unsigned travel_axis) noexcept;
  /// Closes the current frame, if it holds anything.
  void flush() noexcept;
  /// Adds one seam vertex to the seam frame (its own buffer of min(max_frame_bytes, kMaxSeamFrame)
  /// bytes: the cloud frame being filled is not cut); a full seam frame goes out. O(1).
  void add_seam(const seam::SeamVertex& v) noexcept;
  /// Sends the seam frame now, if it holds a vertex (a sender calls it once a scanline, so a
  /// vertex waits for nothing). The seam and cloud frames share one sequence.
  void flush_seam() noexcept;
  /// A frame with nothing in it (kind heartbeat): the link is alive while there is nothing to say.
  void heartbeat(std::uint64_t timestamp_ns, double travel_mm) noexcept;
  const EncoderStats& stats() const noexcept { return st_; }
  /// The next frame's freshness value: scan id << 32 | sequence (the sequence starts at 1; when
  /// it wraps the scan id goes up by one, so a sender must persist freshness() >> 32).
  std::uint64_t freshness() const noexcept { return fv_; }
  void set_freshness(std::uint64_t fv) noexcept { fv_ = fv; }

 private:
  void start() noexcept;
  void finish() noexcept;
  void add_packed(const std::int32_t (*q)[3], std::size_t k, PointClass cls, unsigned travel_axis) noexcept;
  void emit_packed(bool force) noexcept;
  // The pending points' order (order_): a counting sort, false (lo and hi their travel's extremes)
  // when their span is too wide for it; then sort_pending().
  [[gnu::noinline]] bool order_pending(unsigned ta, std::int32_t* lo, std::int32_t* hi) noexcept;
  void sort_pending(unsigned ta, std::int32_t lo, std::int32_t hi) noexcept;
  std::size_t snapshot_slots() const noexcept;
  void save_snapshot(std::size_t s, std::size_t n, std::size_t runs, std::uint8_t prev, unsigned ta) noexcept;
  bool resume(unsigned ta, std::size_t* n, std::size_t* runs, std::uint8_t* prev) noexcept;
  std::size_t snapshot_index(std::size_t s, bool force, unsigned ta, std::size_t from) const noexcept;
  std::size_t packed_room() const noexcept;
  void seal(std::uint8_t* b, std::size_t& len, Kind kind, std::uint16_t records, std::uint16_t points, std::uint64_t ts,
            std::int64_t tmin_q, std::int64_t tmax_q) noexcept;
  EncoderConfig cfg_{};
  FrameFn fn_ = nullptr;
  void* ctx_ = nullptr;
  EncoderStats st_{};
  std::uint64_t fv_ = 1;
  std::size_t len_ = 0;
  std::uint16_t cells_ = 0, points_ = 0;
  std::int64_t prev_origin_[3] = {0, 0, 0};
  std::int64_t travel_min_q_ = 0, travel_max_q_ = 0;
  std::uint64_t ts_ = 0;
  double inv_q_mm_ = 0;  // quanta per mm
  // The seam frame being filled.
  std::size_t slen_ = 0;
  std::uint16_t svert_ = 0;
  std::int64_t sprev_root_[3] = {0, 0, 0}, sprev_travel_ = 0, stmin_ = 0, stmax_ = 0;
  std::uint64_t sprev_ts_ = 0, sts_ = 0;
  std::uint8_t buf_[kMaxFrame];
  std::uint8_t sbuf_[kMaxSeamFrame];
  // Packed coding: the points waiting for a frame (ordered by scanline when it is coded).
  static constexpr std::size_t kPending = 2048;
  packed::QPoint pend_[kPending];
  std::uint32_t order_[kPending];
  static constexpr std::size_t kTravelBuckets = 1024;  // the counting sort's, for a travel span below it
  std::uint16_t tcount_[kTravelBuckets];
  // A frame that waited: its coder's states saved at points n of its order (emit_packed), with
  // its runs and last class there, and the travel of the point before.
  struct Snapshot {
    bool saved;
    std::uint8_t prev;
    std::size_t n, runs;
    std::int64_t t;
  };
  static constexpr std::size_t kSnapSlots = 2;
  Snapshot snap_[kSnapSlots] = {};
  bool snap_waited_ = false;
  unsigned snap_axis_ = 0;
  std::size_t snap_old_ = 0;
  std::int64_t snap_tmax_ = 0, snap_margin_[kSnapSlots] = {1, 1};
  std::size_t npend_ = 0, want_ = 0;
  unsigned pend_axis_ = 0;
  packed::Model model_;
  packed::Encoder coder_;  // here, not on the stack (its undo log)
};

/// The compact unit vector of a seam record: octahedral, two int16 (about 0.003 degrees).
void encode_unit(const float v[3], std::int16_t out[2]) noexcept;
void decode_unit(const std::int16_t in[2], float v[3]) noexcept;

enum class Result : std::uint8_t {
  kOk = 0,
  kTooShort,
  kBadMagic,
  kBadVersion,
  kBadCrc,
  kBadFormat,   ///< varints overrun, counts disagree, trailing bytes
  kKeyMismatch, ///< authenticated frame, but its key check is not ours (or we have no key)
  kForged,      ///< MAC wrong
  kReplayed,    ///< MAC right, freshness value not above the last accepted one
  kUnexpectedAuth,  ///< we expect authenticated frames and this one is not
};
const char* result_name(Result r) noexcept;

struct FrameHeader {
  std::uint8_t flags = 0;
  Kind kind = Kind::kCloud;
  std::uint16_t key_check = 0;
  std::uint32_t scan_id = 0, sequence = 0;
  std::uint64_t timestamp_ns = 0;
  double travel_min_mm = 0, travel_max_mm = 0;
  std::uint32_t quantum_nm = 0;
  std::uint16_t cells = 0, points = 0;
};

/// Receives the decoded points of one cell record: millimetres (the quantized values times the
/// quantum), tag 0, intensity 0.
using CellFn = void (*)(void* ctx, const FrameHeader& h, const Point* pts, std::size_t n, PointClass cls);
/// Receives one decoded seam vertex (coordinates at the frame's quantum, legs at 0.01 mm).
using SeamFn = void (*)(void* ctx, const FrameHeader& h, const seam::SeamVertex& v);

/// Robot side: validates, authenticates (when a Mac is given), checks freshness and decodes. A
/// frame is fresh when its freshness value is above the newest accepted, or one of the 255 below
/// it not accepted yet (seam frames go ahead of queued cloud frames, so frames may arrive out of
/// order); anything else is a replay.
struct ReceiverStats {
  std::uint64_t frames = 0, accepted = 0, points = 0;
  std::uint64_t too_short = 0, bad_magic = 0, bad_version = 0, bad_crc = 0, bad_format = 0;
  std::uint64_t key_mismatch = 0, forged = 0, replayed = 0, unexpected_auth = 0;
  std::uint64_t lost = 0;  ///< frame sequence numbers skipped
  std::uint64_t seam_frames = 0, seam_vertices = 0, heartbeats = 0;
  std::uint64_t unknown_kind = 0;  ///< accepted frames of a kind this decoder does not know (skipped)
  std::uint64_t reordered = 0;     ///< accepted behind a newer frame, within the window (a seam frame overtook it)
};

class Receiver {
 public:
  /// mac: null to accept only unauthenticated frames. Without a Mac nothing is trusted, so no
  /// frame is rejected for its freshness (nor moves it): insecure mode, for tests and benches.
  void init(const Mac* mac, CellFn fn, void* ctx) noexcept;
  /// Where seam vertices go (none by default: seam frames are checked and counted).
  void set_seam_callback(SeamFn fn, void* ctx) noexcept {
    seam_fn_ = fn;
    seam_ctx_ = ctx;
  }
  /// With a Mac: only frames whose freshness value is above `fv` are accepted from now on (the
  /// value a receiver persisted before its restart).
  void set_freshness_floor(std::uint64_t fv) noexcept;
  /// The last accepted freshness value (or the floor): what to persist.
  std::uint64_t freshness() const noexcept { return last_fv_; }
  /// One frame. O(len). Points go to the callback in pieces of at most 256.
  Result receive(const std::uint8_t* data, std::size_t len) noexcept;
  const ReceiverStats& stats() const noexcept { return st_; }

 private:
  Result check(const std::uint8_t* d, std::size_t len, FrameHeader* h, std::size_t* payload_end) noexcept;
  bool decode_cells(const FrameHeader& h, const std::uint8_t* p, const std::uint8_t* end, bool deliver) noexcept;
  bool decode_seam(const FrameHeader& h, const std::uint8_t* p, const std::uint8_t* end, bool deliver) noexcept;
  bool decode_packed(const FrameHeader& h, const std::uint8_t* p, const std::uint8_t* end, bool deliver) noexcept;
  // Anti-replay window (as IPsec's, RFC 4303): bit i set when last_fv_ - i was accepted.
  static constexpr std::uint64_t kWindow = 256;
  bool seen(std::uint64_t back) const noexcept;
  void mark(std::uint64_t back) noexcept;
  void slide(std::uint64_t by) noexcept;
  // receive()'s steps: a refusal counted (and returned); the MAC and the freshness checked (kOk
  // or the refusal); the body decoded by its kind (false: malformed, nothing delivered); the
  // accepted frame's freshness value into the replay window and the loss count.
  Result count(Result r) noexcept;
  Result authenticate(const FrameHeader& h, const std::uint8_t* d, std::size_t payload_end, std::uint64_t fv) noexcept;
  bool decode_body(const FrameHeader& h, const std::uint8_t* body, const std::uint8_t* end) noexcept;
  void accept(std::uint64_t fv) noexcept;
  std::uint64_t window_[kWindow / 64] = {};
  const Mac* mac_ = nullptr;
  CellFn fn_ = nullptr;
  void* ctx_ = nullptr;
  SeamFn seam_fn_ = nullptr;
  void* seam_ctx_ = nullptr;
  packed::Model model_;
  ReceiverStats st_{};
  std::uint64_t last_fv_ = 0;    // authenticated: the last accepted freshness value (0: none yet)
  std::uint64_t last_plain_ = 0; // insecure: the last sequence seen, for the `lost` count only
};

/// Parses the header and checks magic, version, length and CRC only (no MAC, no decode).
Result peek(const std::uint8_t* d, std::size_t len, FrameHeader* h) noexcept;

}  // namespace seamstream::proto::frame
