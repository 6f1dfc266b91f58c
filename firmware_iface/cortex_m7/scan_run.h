/* The firmware's work, shared by the images and the host reference (tests/c/m7_reference.c): the
 * embedded scan (scan_c.h) through the C API, reduced points, robot-link frames and
 * seam vertices polled, and a fingerprint of everything that came out. No heap, no stdio. */
#ifndef SEAMSTREAM_SCAN_RUN_H
#define SEAMSTREAM_SCAN_RUN_H

#include <stdint.h>

typedef struct {
  uint64_t points_in, kept, represented, rejected, polled, frames, frame_bytes;
  uint32_t crc_points; /* CRC-32C over every polled point: x, y, z (IEEE bits, little endian), class */
  uint32_t crc_frames; /* CRC-32C over every polled frame's bytes */
  uint32_t balanced;   /* 1: in = kept + represented + rejected, and every kept point was polled */
  uint64_t seam_vertices;  /* the seam stage (seamstream_seam.h) on the same profiles */
  uint32_t crc_seam;   /* CRC-32C over every vertex: side, events, travel, root, legs (IEEE bits) */
  uint64_t filtered, outliers; /* the stream filters (seamstream_filter.h) on the same profiles: points out, outliers */
  uint32_t crc_filter; /* CRC-32C over every point the filters let through: x, y, z (IEEE bits) */
  uint64_t feature_kept, feature_points; /* SS_MODE_FEATURE on the same profiles: points kept, of them feature points */
  uint32_t crc_feature; /* CRC-32C over every point it kept: x, y, z (IEEE bits), class */
  uint64_t feature_bytes; /* its instance's memory (ss_required_bytes; not in scan_format: pointers differ by target) */
  /* The octree pass again with a 15% target, flat_stream off (target_*) and on (flat_*, C ABI 0.8,
   * when the library has it: ss_flat_stream_built, else flat_built=0 and the pass checks that it is
   * refused): points kept, CRC-32C over them as crc_points, the points not stored, and the most
   * points stored after a profile of the scan's second half, on and off. */
  uint64_t target_kept;
  uint32_t crc_target;
  uint32_t flat_built;
  uint64_t flat_kept, flat_thinned, stored_late_on, stored_late_off;
  uint32_t crc_flat;
  int status;          /* 0, or the step that failed */
} scan_result;

/* What a profile costs, measured with a clock the image supplies (QEMU: SysTick under -icount). Each
 * stage's figure is the library's calls and the loop around them; the check's CRC-32Cs over their
 * output are clocked apart (check_total). */
typedef struct {
  uint32_t (*clock)(void); /* a counter that goes up, modulo mask + 1 */
  uint32_t mask;
  uint64_t seam_total, seam_max;   /* ss_seam_push_line and the vertices it completes, sent */
  uint64_t core_total, core_max;   /* ss_push and what it emits: points polled, frames coded and polled */
  uint64_t filter_total, filter_max; /* ss_filter_push: the outlier test (K 8) on the scan grid */
  uint64_t feature_total, feature_max; /* ss_push of a SS_MODE_FEATURE instance and what it emits, polled */
  uint64_t split_push_total, split_push_max; /* ss_split_push (seamstream_split.h): core 0's hand-over of a profile */
  uint64_t split_step_total, split_step_max; /* ss_split_step and what it emits, polled: core 1's work a profile */
  uint64_t target_total, target_max; /* ss_push with a 15% target and what it emits, polled (frames on) */
  uint64_t flat_total, flat_max;   /* the same with flat_stream on */
  uint64_t check_total; /* the check's bitwise CRC-32Cs over what came out, taken off the stages above */
  uint64_t profiles;
} scan_cost;

/* Runs the scan; 0 on success. */
int scan_run(scan_result* r);
/* The same, timing every profile's two stages into c. */
int scan_run_timed(scan_result* r, scan_cost* c);

/* r as one line of text (NUL-terminated) in out[0, cap), the same on every platform. */
void scan_format(const scan_result* r, char* out, unsigned cap);

#endif
