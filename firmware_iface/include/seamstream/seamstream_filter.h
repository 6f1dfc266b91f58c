/* seamstream stream filters, C ABI (C99; no C++ in this header). docs/filters.md.
 *
 * Paper 003's filters in front of ss_push: pass-through limits per axis and statistical outlier
 * removal with the scan grid for neighbours (the same and the two adjacent scanlines of a sensor),
 * in fixed memory laid out at init. A scanline is handed on when the sensor's next one has come
 * (with the outlier test on; at once without it), through the callback, whose points are valid
 * during the call: push them on from there (ss_push, polling while it says SS_ERR_OUTPUT_FULL).
 *
 *   ss_filter_config c; ss_filter_default_config(&c); c.sor_k = 10; c.sor_mult = 1.0f;
 *   static unsigned char mem[...] __attribute__((aligned(16)));   // >= ss_filter_required_bytes(&c)
 *   ss_filter* f; ss_filter_init(mem, sizeof mem, &c, on_line, ctx, &f);
 *   ss_filter_push(f, &header, points, n);                        // one scanline
 *   ss_filter_flush(f);                                           // end of scan: the lines held back
 *
 * Since 0.4 (only additions: seamstream.h's version rule). Every call: no allocation, no exception,
 * no global state. Worst stack on the Cortex-M7: ss_filter_push 672 B, ss_filter_flush 560 B, plus the
 * callback (scripts/stack_usage.py).
 */
#ifndef SEAMSTREAM_FILTER_H
#define SEAMSTREAM_FILTER_H

#include <stddef.h>
#include <stdint.h>

#include "seamstream/seamstream.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
  uint8_t axis;  /* 0 x, 1 y, 2 z */
  float lo, hi;  /* kept: lo <= coordinate <= hi, in millimetres */
} ss_limit;

typedef struct {
  ss_limit limits[6];
  uint32_t n_limits;
  uint32_t sor_k;         /* neighbours of the outlier test, 1..64; 0: off */
  float sor_mult;         /* standard deviations above the running mean */
  uint32_t max_scanline;  /* longer scanlines: the rest passes untested */
  uint32_t max_sensors;   /* 1..8; scanlines of higher sensor ids pass untested */
} ss_filter_config;

typedef struct {
  uint64_t in, out, outside, outliers, untested; /* in = out + outside + outliers */
  double distance_mean, distance_stddev;        /* the running statistics of the outlier test */
} ss_filter_stats;

typedef struct ss_filter ss_filter;
typedef void (*ss_filter_line_fn)(void* ctx, const ss_scanline_header* h, const ss_point* pts, size_t n);

/* No limits, the outlier test off, 2048-point scanlines, one sensor. */
void ss_filter_default_config(ss_filter_config* c);
/* Bytes an instance needs; 0 when the configuration is invalid. O(1). */
size_t ss_filter_required_bytes(const ss_filter_config* c);
/* SS_ERR_ARGUMENT, SS_ERR_MISALIGNED (mem not 16-byte aligned), SS_ERR_TOO_SMALL. O(1). */
ss_status ss_filter_init(void* mem, size_t len, const ss_filter_config* c, ss_filter_line_fn fn, void* ctx, ss_filter** out);
/* One scanline; points read during the call only. O(n) for the limits, O(n k) for the outlier test. */
ss_status ss_filter_push(ss_filter* f, const ss_scanline_header* h, const ss_point* pts, size_t n);
/* The scanlines held back, one a sensor. */
ss_status ss_filter_flush(ss_filter* f);
void ss_filter_get_stats(const ss_filter* f, ss_filter_stats* out);

#ifdef __cplusplus
}
#endif

#endif /* SEAMSTREAM_FILTER_H */
