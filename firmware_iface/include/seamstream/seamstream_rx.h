/* seamstream robot-side receiver, C ABI (C99, no C++ in this header).
 *
 * Decodes SSRF v2 frames (docs/robot_link.md): checks CRC-32C, optionally authenticates
 * (SecOC-style truncated MAC and freshness), rejects replays, and hands the decoded points of each
 * cell to a callback. The instance lives in caller memory; nothing is allocated.
 *
 *   static unsigned char mem[SS_RX_MEMORY_BYTES] __attribute__((aligned(16)));  // >= ss_rx_required_bytes()
 *   ss_rx* rx;
 *   if (ss_rx_create(mem, sizeof mem, NULL, on_points, ctx, &rx) != SS_OK) ...
 *   ss_rx_frame(rx, datagram, len);                  // returns an ss_rx_result
 */
#ifndef SEAMSTREAM_RX_H
#define SEAMSTREAM_RX_H

#include <stddef.h>
#include <stdint.h>

#include "seamstream/seamstream_seam.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct ss_rx ss_rx;

/* Memory an instance needs at most, on every target (a compile-time constant for static buffers;
 * ss_rx_required_bytes() gives the exact figure). */
#define SS_RX_MEMORY_BYTES 8192u

/* Result of one frame (and of the deprecated ss_rx_init()). */
typedef enum {
  SS_RX_OK = 0,
  SS_RX_TOO_SHORT = 1,
  SS_RX_BAD_MAGIC = 2,
  SS_RX_BAD_VERSION = 3,
  SS_RX_BAD_CRC = 4,
  SS_RX_BAD_FORMAT = 5,
  SS_RX_KEY_MISMATCH = 6,
  SS_RX_FORGED = 7,
  SS_RX_REPLAYED = 8,
  SS_RX_NOT_AUTHENTICATED = 9,
  SS_RX_BAD_ARGUMENT = 100,
  SS_RX_BUFFER_TOO_SMALL = 101, /* ss_rx_init's (removed in 0.7); no call returns it since */
  SS_RX_MISALIGNED = 102        /* the same */
} ss_rx_result;

/* A decoded point: millimetres, and the class of the cell that kept it (0 flat, 1 steep). */
typedef struct {
  float x_mm, y_mm, z_mm;
  uint8_t steep;
} ss_rx_point;

/* Called with up to 256 points at a time; the array is valid during the call only. */
typedef void (*ss_rx_points_fn)(void* ctx, const ss_rx_point* pts, size_t n, uint32_t frame_sequence);

/* The MAC: writes the 8-byte truncated MAC of data || freshness (little endian) to out. */
typedef void (*ss_rx_mac_fn)(void* ctx, const uint8_t* data, size_t len, uint64_t freshness, uint8_t out[8]);
typedef struct {
  ss_rx_mac_fn compute;
  void* ctx;
  uint16_t key_check; /* 16 bits derived from the key (see docs/robot_link.md) */
} ss_rx_mac;

typedef struct {
  uint64_t frames, accepted, points;
  uint64_t too_short, bad_magic, bad_version, bad_crc, bad_format;
  uint64_t key_mismatch, forged, replayed, not_authenticated, lost;
} ss_rx_stats;

/* Bytes an instance needs (alignment 16), as every *_required_bytes() call. Since 0.6. */
size_t ss_rx_required_bytes(void);
/* ss_rx_memory_bytes (deprecated in 0.6) was removed in 0.7: ss_rx_required_bytes. */

/* Places an instance in mem (16-byte aligned, at least ss_rx_required_bytes()). mac: NULL for
 * unauthenticated links (the MAC context must outlive rx). SS_OK; SS_ERR_ARGUMENT for a NULL mem or
 * out, or a mac without its compute function; SS_ERR_MISALIGNED; SS_ERR_TOO_SMALL. O(1). Since 0.6;
 * as ss_init() and ss_seam_create(). */
ss_status ss_rx_create(void* mem, size_t len, const ss_rx_mac* mac, ss_rx_points_fn fn, void* ctx, ss_rx** out);
/* ss_rx_init (deprecated in 0.6) was removed in 0.7: ss_rx_create. */

/* One frame (one UDP datagram or one ISO-TP message), varint or packed cloud (0.4), seam or
 * heartbeat. O(len), no allocation; data is read during the call only. A packed frame costs about
 * 0.1 us a point on x86-64 (it is decoded twice: checked whole, then handed on). Worst stack on
 * Cortex-M7: about 1.2 KB plus the points callback (scripts/stack_usage.py). */
ss_rx_result ss_rx_frame(ss_rx* rx, const uint8_t* data, size_t len);

void ss_rx_get_stats(const ss_rx* rx, ss_rx_stats* out);

/* Freshness across restarts (authenticated links). The freshness value of a frame is its scan id
 * (the sender's start counter) << 32 | its sequence; a frame is accepted only when its value is
 * above the last accepted one. Persist ss_rx_freshness() (in flash, say every second and before
 * a controlled shutdown) and give it back to ss_rx_set_freshness_floor() after ss_rx_create(), so a
 * replay of anything accepted before the restart is rejected. O(1). */
uint64_t ss_rx_freshness(const ss_rx* rx);
void ss_rx_set_freshness_floor(ss_rx* rx, uint64_t freshness);

/* Seam frames (since 0.3): each decoded vertex to fn, with the frame's sequence; the vertex is valid
 * during the call only. Without a callback seam frames are checked and counted. O(1). */
typedef void (*ss_rx_seam_fn)(void* ctx, const ss_seam_vertex* v, uint32_t frame_sequence);
void ss_rx_set_seam_callback(ss_rx* rx, ss_rx_seam_fn fn, void* ctx);

typedef struct {
  uint64_t seam_frames, seam_vertices;
  uint64_t heartbeats;     /* frames with nothing in them: the scanner is alive */
  uint64_t unknown_kind;   /* accepted frames of a kind this decoder does not know (skipped) */
  uint64_t reordered;      /* accepted behind a newer frame, inside the 256-frame window */
} ss_rx_seam_stats;
void ss_rx_get_seam_stats(const ss_rx* rx, ss_rx_seam_stats* out);

/* Static name of a result code. */
const char* ss_rx_result_name(ss_rx_result r);

#ifdef __cplusplus
}
#endif

#endif /* SEAMSTREAM_RX_H */
