/* seamstream weld seam, C ABI (C99; no C++ in this header). docs/seam.md.
 *
 * The seam stage on the scanner: each profile (scanline) gives the T-joint's root, toes and legs
 * per side; along travel they are smoothed into seam vertices, one every step_mm per side, which
 * the caller polls (and, through ss_send_seam(), puts on the robot link as SSRF seam frames). On
 * the robot, ss_rx_set_seam_callback() (seamstream_rx.h) delivers the vertices it decodes.
 *
 *   ss_seam_config c; ss_seam_default_config(&c);
 *   static unsigned char mem[...] __attribute__((aligned(16)));   // >= ss_seam_required_bytes(&c)
 *   ss_seam* s; ss_seam_create(mem, sizeof mem, &c, &s);         // SS_OK
 *   ss_seam_push_line(s, &header, points, n);                     // one profile
 *   while (ss_seam_poll(s, &v, 1)) ...                            // its vertices, when due
 *
 * Versions (SS_VERSION_* in seamstream.h): within a major version no struct or function of an
 * earlier minor version changes; a minor version only adds structs and functions (as this header
 * did in 0.3). Before 1.0 a major change is announced by the minor number and the CHANGELOG.
 */
#ifndef SEAMSTREAM_SEAM_H
#define SEAMSTREAM_SEAM_H

#include <stddef.h>
#include <stdint.h>

#include "seamstream/seamstream.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Event bits of a vertex. */
#define SS_SEAM_START 1u
#define SS_SEAM_END 2u
#define SS_SEAM_TACK 4u
#define SS_SEAM_GAP 8u
#define SS_SEAM_LOST 16u /* no geometry: tracking was lost here (joints == 0) */

/* One seam vertex, in the scan's (x, y, z) millimetres. */
typedef struct {
  int8_t side;             /* +1 / -1: the side of the web its fillet is on */
  uint8_t events;          /* SS_SEAM_* bits */
  uint16_t joints;         /* profiles it was fitted on; 0: an event with no geometry */
  double travel_mm;
  uint64_t timestamp_ns;   /* the scanline nearest the vertex, in the scanline headers' clock */
  float root[3], toe_flange[3], toe_web[3];
  float dir[3];            /* torch direction: the plates' normals' bisector, into the air */
  float tangent[3];        /* travel tangent of the root line */
  float leg_flange_mm, leg_web_mm, convexity_mm;
  float root_gap_mm;       /* NaN under a bead */
  float quality;           /* 0..1 */
} ss_seam_vertex;

typedef struct {
  uint8_t travel_axis;     /* 0 x, 1 y, 2 z; the other two, in order, are the profile plane (u, v) */
  float up_u, up_v;        /* the flange's outward normal in (u, v) (default 0, 1) */
  float step_mm;           /* a vertex every step_mm per side (1) */
  float window_mm;         /* joints within window_mm / 2 smooth a vertex: the latency (6) */
  uint32_t max_points;     /* points of a profile looked at (more are counted, not read) (2048) */
  uint32_t capacity;       /* joints held per side (128) */
  uint32_t queue;          /* vertices waiting for ss_seam_poll (64; the oldest goes when full, counted) */
} ss_seam_config;

typedef struct {
  uint64_t profiles, profiles_with_joint, joints, joints_low_quality, joints_outliers;
  uint64_t vertices, lost, tacks, gaps;
  uint64_t points_truncated;   /* profile points past max_points */
  uint64_t vertices_dropped;   /* overwritten in a full queue (poll faster, or a larger queue) */
} ss_seam_stats;

typedef struct ss_seam ss_seam;

/* Every call: no allocation, no exception, no global state. Worst stack on Cortex-M7 (-Os,
 * scripts/stack_usage.py): ss_seam_push 1.3 KB, ss_seam_flush 1.3 KB, ss_seam_init 1.5 KB,
 * ss_send_seam 0.4 KB, the rest under 0.7 KB. Memory (ss_seam_required_bytes on a 64-bit host;
 * less on 32 bits): 22.6 KB for 400-point profiles, 48 joints a side and 8 queued vertices (the
 * firmware image's configuration), 74.6 KB with the defaults (2048 points, 128 joints, 64). */

void ss_seam_default_config(ss_seam_config* c);
/* Bytes an instance needs; 0 when the configuration is invalid. O(1). */
size_t ss_seam_required_bytes(const ss_seam_config* c);
/* Places an instance in [mem, mem + len) (16-byte aligned, len >= ss_seam_required_bytes()):
 * SS_OK, SS_ERR_ARGUMENT (NULL, an invalid configuration), SS_ERR_TOO_SMALL, SS_ERR_MISALIGNED.
 * O(1). Since 0.6; as ss_init() and ss_filter_init(). */
ss_status ss_seam_create(void* mem, size_t len, const ss_seam_config* c, ss_seam** out);
/* One profile. Bounded work: O(min(n, max_points)) with RANSAC on at most 64 points a hypothesis,
 * plus O(capacity) per vertex it completes. SS_OK; SS_ERR_STATE for a handle that is not an
 * initialised instance (as every other call), SS_ERR_ARGUMENT for a NULL header or points. Since 0.6. */
ss_status ss_seam_push_line(ss_seam* s, const ss_scanline_header* h, const ss_point* pts, size_t n);
/* End of scan: the remaining vertices (the last flagged end) are queued. SS_OK, or SS_ERR_STATE
 * for a bad handle. Since 0.6. */
ss_status ss_seam_finish(ss_seam* s);

/* ss_seam_init, ss_seam_push and ss_seam_flush (deprecated in 0.6) were removed in 0.7: ss_seam_create,
 * ss_seam_push_line and ss_seam_finish. */
/* Up to max vertices into out, oldest first; returns how many. O(max). */
size_t ss_seam_poll(ss_seam* s, ss_seam_vertex* out, size_t max);
void ss_seam_get_stats(const ss_seam* s, ss_seam_stats* out);

/* Puts one vertex on the robot link of an instance made with frames on (ss_config.frames): it goes
 * into the seam frame, which is closed and queued for ss_poll_frame() at once (a seam frame shares
 * the cloud frames' sequence and freshness; a sender may send it ahead of queued cloud frames: the
 * receiver's window accepts them). SS_ERR_STATE without frames. O(1). */
ss_status ss_send_seam(ss_instance* s, const ss_seam_vertex* v);

#ifdef __cplusplus
}
#endif

#endif /* SEAMSTREAM_SEAM_H */
