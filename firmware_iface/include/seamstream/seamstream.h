/* seamstream core, C ABI (C99; no C++ in this header).
 *
 * The instance lives in caller memory: ask how many bytes a configuration needs, hand them in
 * (16-byte aligned), push scanlines, poll the reduced points (and, when enabled, the encoded
 * robot-link frames), flush at the end of a scan. Calls return status codes; nothing allocates
 * after ss_init and no exception crosses the ABI.
 *
 *   ss_config cfg; ss_budget bud;
 *   ss_default_config(&cfg); ss_default_budget(&bud);
 *   size_t n = ss_required_bytes(&cfg, &bud);          // 0: the configuration is invalid
 *   static unsigned char mem[...] __attribute__((aligned(16)));
 *   ss_instance* s;
 *   ss_init(mem, sizeof mem, &cfg, &bud, &s);
 *   ss_push(s, &header, points, count);                 // SS_ERR_OUTPUT_FULL: poll first
 *   n = ss_poll_points(s, out, 256);
 *   ss_flush(s);
 */
#ifndef SEAMSTREAM_H
#define SEAMSTREAM_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define SS_VERSION_MAJOR 0
#define SS_VERSION_MINOR 8
#define SS_VERSION_PATCH 0

/* A call kept for one minor version beside its replacement: the compiler says so (GCC, Clang)
 * unless SEAMSTREAM_NO_DEPRECATED_WARNINGS is defined before the header. */
#if defined(SEAMSTREAM_NO_DEPRECATED_WARNINGS) || !(defined(__GNUC__) || defined(__clang__))
#define SS_DEPRECATED(replacement)
#else
#define SS_DEPRECATED(replacement) __attribute__((deprecated("use " replacement)))
#endif

typedef enum {
  SS_OK = 0,
  SS_ERR_ARGUMENT = 1,      /* a NULL pointer, a nonsensical option */
  SS_ERR_TOO_SMALL = 2,     /* memory smaller than ss_required_bytes() */
  SS_ERR_MISALIGNED = 3,    /* memory not 16-byte aligned */
  SS_ERR_STATE = 4,         /* not an initialised instance, or frames asked for but not enabled */
  SS_ERR_OUTPUT_FULL = 5,   /* the output queue may not hold what this push could emit: poll, then retry */
  SS_ERR_EMPTY = 6,         /* nothing to poll */
  SS_ERR_BUFFER = 7         /* the caller's buffer is too small for the next frame */
} ss_status;

/* SS_MODE_FEATURE (since 0.5): paper 002, every edge, valley-ridge and potential feature point kept
 * and the rest sampled (docs/algorithm.md, "The feature mode"); the feature_* fields below. */
typedef enum { SS_MODE_OCTREE = 0, SS_MODE_BBOX, SS_MODE_RANDOM, SS_MODE_GRAVITY, SS_MODE_CURVATURE, SS_MODE_FEATURE } ss_mode;

typedef struct {
  ss_mode mode;
  float cell_mm;          /* 0: derived from the data */
  float sub_mm;           /* 0: derived per cell */
  float flat_keep;        /* random keep rate in flat cells (0.5) */
  float steep_keep;       /* fraction a steep cell keeps (0.9) */
  float threshold;        /* curvature threshold factor (1.0) */
  int threshold_mean;     /* 1: the paper's running mean as reference; 0: 4.5 x median */
  float target_keep;      /* 0: off */
  uint64_t seed;
  uint8_t travel_axis;    /* 0 x, 1 y, 2 z */
  uint32_t max_cell_age_points; /* latency bound, 0: none */
  /* Robot-link frames (SSRF v2, docs/robot_link.md), polled with ss_poll_frame. */
  int frames;             /* 1: encode frames; 0: points only */
  uint32_t frame_bytes;   /* largest frame (96..65535) */
  uint32_t quantum_nm;    /* 10000 = 0.01 mm */
  /* Since 0.5, SS_MODE_FEATURE only (ss_default_config sets the paper's values). */
  int feature_grid;             /* 1: neighbours from a grid over each pushed slice and the two beside it
                                   (clouds with no scanline structure); 0: from the scanlines */
  float feature_reach_mm;       /* neighbourhood reach; 0: derived from spacing and noise */
  float feature_edge_sigma;     /* edge: F_p over mean + this x deviation (2) */
  float feature_ridge;          /* valley-ridge: |k| over this x mean |k| (C_T, 3) */
  float feature_potential;      /* potential: steep-gradient share over this (T_g, 0.5) */
  float feature_flat_share;     /* with a target: the share non-feature points are guaranteed (0.5) */
  /* Since 0.8, SS_MODE_OCTREE only (the other modes ignore it, as the C++ Config does): flat cells
   * sampled on the fly (docs/algorithm.md, "Flat cells on the fly"; docs/c_abi.md, "Flat cells on
   * the fly"). A cell whose cross cell behind it finished flat stores only about flat_stream_slack x
   * the share that cell kept (at least a fit's worth), is still classified at its finish, and is
   * reduced as steep from what it stored if it proves steep. The window's stored points about halve
   * (budget window_points can shrink); the instance takes a hint table of 32 B a slot, slots the
   * power of two >= 2 x live_cells (at least 64): 32,768 B with ss_default_budget (24 B a slot,
   * 24,576 B, before 2026-12-25). Off by default.
   * Refused (ss_required_bytes 0, SS_ERR_ARGUMENT) when on and the library was built without it
   * (ss_flat_stream_built() 0), or when on with flat_stream_slack not in [1, 1000] (NaN too); when
   * off, flat_stream_slack is not read. */
  int flat_stream;              /* 1: on; 0: off (ss_default_config) */
  float flat_stream_slack;      /* stored share over the cell behind's kept share (4) */
} ss_config;

typedef struct {
  uint32_t live_cells;
  uint32_t points_per_cell;
  uint32_t window_points;
  uint32_t calib_points;  /* 0 allowed when cell_mm is given */
  uint32_t travel_slabs;  /* power of two */
  uint32_t max_scanline;
  uint32_t output_points; /* reduced points queued for ss_poll_points */
  uint32_t output_frames; /* frames queued for ss_poll_frame (when frames are on) */
  /* Since 0.5, SS_MODE_FEATURE only: line rings (sensor_id modulo this) of (3 x feature_line_stride
   * + 1) lines of max_scanline points, 76 bytes a point; the output queue must then also take
   * them: output_points >= max(window_points + ring points, calib_points) + max_scanline. */
  uint32_t feature_rings;
  uint32_t feature_line_stride;
} ss_budget;

typedef struct {
  float x_mm, y_mm, z_mm, intensity;
  uint32_t tag;           /* carried through untouched */
} ss_point;

typedef struct {
  ss_point p;
  uint8_t steep;          /* class of the cell that kept the point */
} ss_out_point;

typedef struct {
  /* sensor_id: which sensor took the line. Give each sensor (profiler) its own: calibration measures
   * each sensor's travel step, and the feature mode keeps a ring of lines a sensor; two sensors'
   * interleaved lines sent as one sensor's share a ring (their neighbourhoods mix). */
  uint32_t sensor_id, sequence;
  uint64_t timestamp_ns;
  double travel_mm;
  uint32_t flags;
} ss_scanline_header;

typedef struct {
  uint64_t points_in, kept_flat, kept_steep, represented;
  uint64_t rejected_nonfinite, rejected_outside, rejected_late, rejected_budget;
  uint64_t live_points, scanlines, cells_flat, cells_steep;
  uint64_t forced_finishes, aged_finishes, cell_overflow_points;
  uint64_t points_queued;  /* reduced points waiting in the output queue */
  uint64_t frames, frame_bytes, frames_queued;
  float cell_mm, threshold;
  /* since 0.2 */
  uint64_t frames_dropped;  /* frames overwritten in a full frame queue (poll faster, or more output_frames) */
  uint64_t cells_sparse;    /* cells with too few points for a curvature fit (reduced as flat) */
  uint64_t floor_cells;     /* flat cells that kept one point only because no cell keeps none */
  /* since 0.5: SS_MODE_FEATURE's feature points by test (a point under its first) */
  uint64_t features_edge, features_ridge, features_potential;
  float feature_reach_mm;   /* the neighbourhood reach in force (derived or given) */
  /* since 0.8: flat_stream's thinning (0 when it is off) and the window's high-water mark */
  uint64_t thinned_points;  /* points of thinned cells not stored (counted in represented) */
  uint64_t cells_thinned;   /* cells predicted flat that stored a share of their points */
  uint64_t thinned_steep;   /* of cells_thinned: proved steep at their finish (reduced as steep) */
  uint64_t peak_live_points; /* most points stored at once, window and calibration buffer together
                                (with a derived cell_mm the scan's start, calibration and its replay,
                                sets it; flat_stream lowers what the window holds after that) */
} ss_stats;

void ss_default_config(ss_config* cfg);
/* A small budget for a microcontroller: 512 cells, 8192 window points, an output queue that can
 * always take what a push emits (window + one scanline); about 0.5 MB in all. SS_MODE_FEATURE adds
 * its line rings (1 ring, line stride 2: 7 x 1024 points, 0.5 MB; set output_points to match). O(1). */
void ss_default_budget(ss_budget* bud);

typedef struct ss_instance ss_instance;

/* Every call below: no allocation, no exception, no global state (instances are independent).
 * Worst stack on Cortex-M7 (measured by scripts/stack_usage.py from GCC's call graphs, and checked
 * in the test command; 2026-12-25 at a7abdc1, -O2, the test command's build): ss_push 3.7 KB
 * (3,768 B) and ss_flush 3.4 KB (3,464 B) (the simplifier's calibration replay, a finished cell
 * into the packed frame coder, its std::sort at its depth bound, 23 frames), ss_init 2.3 KB
 * (2,352 B), ss_required_bytes 1.5 KB, the rest under 100 bytes; at -Os ss_push 3,820 B, ss_flush
 * 3,628 B, ss_init 2,132 B. */

/* Bytes an instance needs, 0 when the configuration or budget is invalid (among others: an output
 * queue smaller than max(window_points, calib_points) + max_scanline, which could refuse every
 * push). O(1). */
size_t ss_required_bytes(const ss_config* cfg, const ss_budget* bud);

/* Places an instance in [mem, mem + len): mem 16-byte aligned, len >= ss_required_bytes(); mem
 * must outlive the instance and nothing else may write it. cfg and bud are read during the call
 * only. SS_ERR_ARGUMENT (invalid configuration or budget, NULL), SS_ERR_MISALIGNED,
 * SS_ERR_TOO_SMALL. O(the budget's capacities), once, to clear the tables. */
ss_status ss_init(void* mem, size_t len, const ss_config* cfg, const ss_budget* bud, ss_instance** out);

/* One scanline. h and pts are read during the call only. Bounded work: O(n) to place the points
 * plus finishing work of about 3x that many stored points (the first calibrated push also replays
 * the calibration buffer once). The output queue must have room for every point that could leave
 * (the live points plus this line's); otherwise SS_ERR_OUTPUT_FULL and the line is left unread, so
 * nothing is ever lost: poll, then push again. */
ss_status ss_push(ss_instance* s, const ss_scanline_header* h, const ss_point* pts, size_t n);

/* Up to max reduced points into out, oldest first; returns how many. O(max). */
size_t ss_poll_points(ss_instance* s, ss_out_point* out, size_t max);

/* The next encoded frame copied into buf[0, cap); SS_ERR_EMPTY when none, SS_ERR_BUFFER when cap is
 * too small (the frame stays queued). O(frame bytes). */
ss_status ss_poll_frame(ss_instance* s, uint8_t* buf, size_t cap, size_t* len);

/* End of scan: every live cell is finished and the last frame closed (the output queue must have
 * room: see ss_push). O(live points). The instance then accepts the next scan. */
ss_status ss_flush(ss_instance* s);

/* Since 0.4: how cloud frames are coded (docs/robot_link.md). SS_FRAME_VARINT, the default, is read
 * by every SSRF v2 decoder; SS_FRAME_PACKED (kind 3: range-coded along the scanlines, about half the
 * bytes) by decoders from seamstream 0.4 on. Call it after ss_init and before the first ss_push:
 * SS_ERR_STATE when frames are off or points have come in, SS_ERR_ARGUMENT for another value. Packed
 * frames wait for a frame's worth of points (up to 2,048) and sort them by scanline: ss_push's work
 * grows by O(n log n) in the points a frame holds, once a frame. O(1) itself. */
typedef enum { SS_FRAME_VARINT = 0, SS_FRAME_PACKED = 1 } ss_frame_coding;
ss_status ss_set_frame_coding(ss_instance* s, ss_frame_coding coding);

/* The counters (points_in = kept + represented + rejected + live, always). O(1). */
void ss_get_stats(const ss_instance* s, ss_stats* out);

/* Since 0.8: 1 when the library was built with flat_stream (CMake SEAMSTREAM_FLAT_STREAM, ON by
 * default), 0 when it was compiled out (a smaller image: docs/c_abi.md). O(1). */
int ss_flat_stream_built(void);

const char* ss_version(void);      /* "seamstream C ABI MAJOR.MINOR.PATCH", SS_VERSION_* as text */
uint32_t ss_version_number(void); /* major << 16 | minor << 8 | patch */
const char* ss_status_name(ss_status st);

#ifdef __cplusplus
}
#endif

#endif /* SEAMSTREAM_H */
