/* seamstream core over two cores, C ABI (C99; since ABI 0.7). docs/c_abi.md, "Two cores".
 *
 * The library creates no threads (a firmware has none). A part with two cores puts one call on
 * each, and a fixed ring between them in caller memory:
 *
 *   core 0 (ingest)     ss_split_push: copies a scanline into the ring (the sensor side: DMA,
 *                       ss_rx decoding, whatever the firmware does before the reduction);
 *                       ss_split_flush: the end of a scan, through the same ring.
 *   core 1 (reduction)  ss_split_step: takes the oldest ring entry and runs it through an
 *                       ss_instance (ss_push, or ss_flush for an end of scan); polls that instance's
 *                       output (ss_poll_points, ss_poll_frame on ss_split_instance()).
 *
 * Core 1 makes exactly the calls a single-core firmware makes on ss_push's path, in the same order,
 * so the output (points and frames) is the single-core output, bit for bit, whatever the timing
 * between the cores (tests/c/split_test.c).
 *
 *   ss_split_budget sb;  ss_split_default_budget(&bud, &sb);
 *   size_t n = ss_split_required_bytes(&cfg, &bud, &sb);    // 0: invalid
 *   ss_split* sp;  ss_split_init(mem, n, &cfg, &bud, &sb, &sp);
 *   core 0:  while (ss_split_push(sp, &h, pts, count) == SS_ERR_OUTPUT_FULL) wait();  // ring full
 *   core 1:  for (;;) { st = ss_split_step(sp);             // SS_ERR_EMPTY: nothing in the ring
 *                       n = ss_poll_points(ss_split_instance(sp), out, 256); ... }
 *
 * The ring: ring_lines entries (a scanline or an end of scan each) and a pool of ring_points points
 * (20 bytes each); a scanline takes one entry and its points, contiguous (a run that would pass the
 * pool's end starts at its front, the tail left unused until core 1 passes it). When either is
 * full, ss_split_push takes nothing and returns SS_ERR_OUTPUT_FULL (back-pressure: call it again
 * once core 1 has stepped) and counts the refusal in ss_split_stats.ring_full; nothing is ever
 * dropped by the ring. When ss_split_step finds the instance's output queue full it leaves the
 * entry in the ring and returns SS_ERR_OUTPUT_FULL (poll, then step again), counted in
 * step_output_full; the ring then fills and core 0 sees the back-pressure.
 *
 * Memory ordering: the ring's two indices (the entries' write and read counts, size_t: 32 bits on
 * a Cortex-M7) and the pool's read position (32 bits everywhere) are atomics, each written by one
 * core only: core 0 writes the points and the
 * entry, then publishes the write index with a release store (DMB; STR on Cortex-M7); core 1 reads
 * it with an acquire load (LDR; DMB), so it sees the entry and its points whole; it publishes the
 * read index and the pool position with release stores after it is done with an entry, and core 0
 * reads them with acquire loads before reusing the space. No lock, no 64-bit atomic (none needs
 * libatomic on a Cortex-M7), no OS call. The memory must be coherent between the cores: where they
 * have data caches that do not snoop each other (e.g. a Cortex-M7 beside a Cortex-M4), place it in
 * a region both see uncached (MPU), or the ring's stores stay in one core's cache.
 *
 * Cost, measured 2026-12-24 (docs/performance.md, "Two cores"): core 0's hand-over, ss_split_push,
 * is a copy of the points and the entry: 4,487 instructions a 400-point profile on the Cortex-M7
 * (11.2 a point, QEMU's count), 922 on x86-64 (2.3 a point, callgrind, g++ 12 -O3); core 1's
 * ss_split_step costs ss_push's (or ss_flush's) work plus 78 instructions an entry on x86-64 (on
 * the Cortex-M7 within the run-to-run difference of ss_push's own figure, 730,000 a profile). The
 * ring: 20 bytes a point and 48 an entry (80 KB for ss_split_default_budget's 4 x 1,024 points).
 * Worst stack on Cortex-M7 (scripts/stack_usage.py; 2026-12-25 at a7abdc1, -O2): ss_split_push 128 B,
 * ss_split_flush 132 B, ss_split_step 3,776 B (ss_push's 3,768 B and its own 8), ss_split_init
 * 2,408 B; at -Os 148, 148, 3,836 and 2,196 B.
 *
 * Threads: each call below is made from one core (thread) only, the one named; ss_split_instance's
 * instance belongs to core 1. ss_split_get_stats reads both cores' counters: call it while neither
 * is in a call (between scans, both idle), or read only the calling core's own fields.
 */
#ifndef SEAMSTREAM_SPLIT_H
#define SEAMSTREAM_SPLIT_H

#include "seamstream/seamstream.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
  uint32_t ring_lines;  /* ring entries (scanlines or ends of scan in flight), 1..65536 */
  uint32_t ring_points; /* points in flight, max_scanline..2^30 (20 bytes each) */
} ss_split_budget;

typedef struct {
  /* core 0's (ss_split_push, ss_split_flush) */
  uint64_t lines_in, points_in; /* scanlines (and their points) taken into the ring */
  uint64_t flushes_in;          /* ends of scan taken into the ring */
  uint64_t ring_full;           /* calls refused because the ring was full (back-pressure; nothing taken) */
  uint64_t lines_refused;       /* SS_ERR_ARGUMENT: more points than ring_points (never fits), or NULL points */
  uint64_t points_refused;      /* their points */
  /* core 1's (ss_split_step) */
  uint64_t lines_stepped;       /* scanlines through ss_push */
  uint64_t flushes_stepped;     /* ends of scan through ss_flush */
  uint64_t step_output_full;    /* steps refused because the instance's output queue was full (entry kept) */
} ss_split_stats;

typedef struct ss_split ss_split;

/* A ring of 4 scanlines of bud->max_scanline points (80 KB with ss_default_budget). O(1). */
void ss_split_default_budget(const ss_budget* bud, ss_split_budget* out);

/* Bytes the split needs: the ring and an ss_instance of cfg and bud; 0 when any is invalid (as
 * ss_required_bytes; ring_lines outside 1..65536, ring_points below max_scanline or over 2^30).
 * O(1). */
size_t ss_split_required_bytes(const ss_config* cfg, const ss_budget* bud, const ss_split_budget* sb);

/* Places the split in [mem, mem + len) (16-byte aligned, len >= ss_split_required_bytes()), with
 * its ring and its instance. Before either core calls anything else. Statuses as ss_init. O(the
 * budget's capacities), once. */
ss_status ss_split_init(void* mem, size_t len, const ss_config* cfg, const ss_budget* bud, const ss_split_budget* sb,
                        ss_split** out);

/* Core 0. One scanline into the ring: h and pts are read during the call only. O(n) (a copy).
 * SS_ERR_OUTPUT_FULL: the ring is full, nothing taken (counted in ring_full): call it again later.
 * SS_ERR_ARGUMENT: h NULL (not counted), pts NULL with n > 0, or n over ring_points (counted in
 * lines_refused and points_refused, said nowhere else: check them). A line over max_scanline but
 * within ring_points goes on to ss_push, which counts its excess as ss_push always does. */
ss_status ss_split_push(ss_split* sp, const ss_scanline_header* h, const ss_point* pts, size_t n);

/* Core 0. The end of a scan into the ring (core 1's step then calls ss_flush). O(1).
 * SS_ERR_OUTPUT_FULL: the ring is full (counted in ring_full): call it again later. */
ss_status ss_split_flush(ss_split* sp);

/* Core 1. The oldest ring entry through the instance: ss_push for a scanline, ss_flush for an end
 * of scan. SS_OK: one done (its ring space freed); SS_ERR_EMPTY: the ring is empty;
 * SS_ERR_OUTPUT_FULL: the instance's output queue is full, the entry stays (counted in
 * step_output_full): poll the instance, then step again. Any other status is ss_push's or
 * ss_flush's own for the entry, which is then consumed (none occurs with the entries
 * ss_split_push and ss_split_flush make). Cost: ss_push's or ss_flush's. */
ss_status ss_split_step(ss_split* sp);

/* Core 1's instance, for ss_poll_points, ss_poll_frame, ss_set_frame_coding (before the first
 * step) and ss_get_stats, from core 1 only. Never ss_push or ss_flush on it (the ring's order
 * would be lost). NULL for an invalid split. O(1). */
ss_instance* ss_split_instance(ss_split* sp);

/* The counters of both cores (see "Threads" above). O(1). */
void ss_split_get_stats(const ss_split* sp, ss_split_stats* out);

#ifdef __cplusplus
}
#endif

#endif /* SEAMSTREAM_SPLIT_H */
