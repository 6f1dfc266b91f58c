/* Tests of the core's C ABI itself, in C99: bad arguments, too little and misaligned memory, calls
 * out of order, and a full run whose counters add up. Exit code 0 = pass; prints what failed. */
#include <stdio.h>
#include <string.h>

#include "../../examples/c_api/scan_c.h"
#include "seamstream/seamstream.h"

static int failures;
#define CHECK(c)                                                   \
  do {                                                             \
    if (!(c)) {                                                    \
      fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #c); \
      ++failures;                                                  \
    }                                                              \
  } while (0)

static unsigned char mem[1 << 20] __attribute__((aligned(16)));

int main(void) {
  ss_config cfg;
  ss_budget bud;
  ss_instance* s = NULL;
  ss_scanline_header h;
  ss_point line[SCAN_C_POINTS];
  ss_out_point out[64];
  ss_stats st;
  uint8_t buf[16];
  size_t need, len, polled = 0, n;
  unsigned k;
  ss_status r;

  memset(&h, 0, sizeof h);
  ss_default_config(&cfg);
  ss_default_budget(&bud);
  need = ss_required_bytes(&cfg, &bud);
  CHECK(need > 0 && need <= sizeof mem);
  CHECK(ss_version_number() == ((SS_VERSION_MAJOR << 16) | (SS_VERSION_MINOR << 8) | SS_VERSION_PATCH));
  CHECK(strstr(ss_version(), "seamstream") != NULL);

  /* Bad arguments. */
  CHECK(ss_required_bytes(NULL, &bud) == 0);
  CHECK(ss_init(NULL, sizeof mem, &cfg, &bud, &s) == SS_ERR_ARGUMENT);
  CHECK(ss_init(mem, sizeof mem, &cfg, &bud, NULL) == SS_ERR_ARGUMENT);
  cfg.flat_keep = 2.0f;
  CHECK(ss_init(mem, sizeof mem, &cfg, &bud, &s) == SS_ERR_ARGUMENT);
  ss_default_config(&cfg);
  bud.travel_slabs = 100; /* not a power of two */
  CHECK(ss_required_bytes(&cfg, &bud) == 0);
  CHECK(ss_init(mem, sizeof mem, &cfg, &bud, &s) == SS_ERR_ARGUMENT);
  ss_default_budget(&bud);
  /* An output queue that could not take one push's worth even when empty (issue #8: it used to be
   * accepted, and ss_push then returned SS_ERR_OUTPUT_FULL forever). The bound is
   * max(window_points, calib_points) + max_scanline = 8192 + 1024 for the default budget. */
  bud.output_points = 512;
  CHECK(ss_required_bytes(&cfg, &bud) == 0);
  CHECK(ss_init(mem, sizeof mem, &cfg, &bud, &s) == SS_ERR_ARGUMENT);
  bud.output_points = 8192 + 1024 - 1;
  CHECK(ss_required_bytes(&cfg, &bud) == 0);
  bud.output_points = 8192 + 1024;
  CHECK(ss_required_bytes(&cfg, &bud) > 0);
  ss_default_budget(&bud);
  cfg.frames = 1;
  cfg.frame_bytes = 10; /* too small for a frame */
  CHECK(ss_required_bytes(&cfg, &bud) == 0);
  ss_default_config(&cfg);

  /* Too little and misaligned memory. */
  CHECK(ss_init(mem, need - 1, &cfg, &bud, &s) == SS_ERR_TOO_SMALL);
  CHECK(ss_init(mem + 8, sizeof mem - 8, &cfg, &bud, &s) == SS_ERR_MISALIGNED);

  /* Calls out of order: on memory that holds no instance, and frames that were not enabled. */
  memset(mem, 0, 4096);
  CHECK(ss_push((ss_instance*)mem, &h, line, 1) == SS_ERR_STATE);
  CHECK(ss_flush((ss_instance*)mem) == SS_ERR_STATE);
  CHECK(ss_push(NULL, &h, line, 1) == SS_ERR_STATE);
  CHECK(ss_poll_points(NULL, out, 64) == 0);
  CHECK(ss_init(mem, sizeof mem, &cfg, &bud, &s) == SS_OK);
  CHECK(ss_poll_frame(s, buf, sizeof buf, &len) == SS_ERR_STATE); /* frames are off */
  CHECK(ss_push(s, NULL, line, 1) == SS_ERR_ARGUMENT);
  CHECK(ss_push(s, &h, NULL, 5) == SS_ERR_ARGUMENT);
  CHECK(ss_poll_points(s, out, 64) == 0); /* nothing yet */

  /* A full run; the output queue refuses a push it might not hold, and nothing is lost. */
  for (k = 0; k < 200; ++k) {
    scan_c_profile(k, line);
    h.sequence = k;
    r = ss_push(s, &h, line, SCAN_C_POINTS);
    if (r == SS_ERR_OUTPUT_FULL) {
      while ((n = ss_poll_points(s, out, 64)) != 0) polled += n;
      r = ss_push(s, &h, line, SCAN_C_POINTS);
    }
    CHECK(r == SS_OK);
    if (k % 3 == 0) /* poll only now and then, so the queue fills */
      while ((n = ss_poll_points(s, out, 64)) != 0) polled += n;
  }
  while ((r = ss_flush(s)) == SS_ERR_OUTPUT_FULL)
    while ((n = ss_poll_points(s, out, 64)) != 0) polled += n;
  CHECK(r == SS_OK);
  while ((n = ss_poll_points(s, out, 64)) != 0) polled += n;
  ss_get_stats(s, &st);
  CHECK(st.points_in == 200u * SCAN_C_POINTS);
  CHECK(st.live_points == 0);
  CHECK(st.points_in == st.kept_flat + st.kept_steep + st.represented + st.rejected_nonfinite + st.rejected_outside +
                            st.rejected_late + st.rejected_budget);
  CHECK(polled == st.kept_flat + st.kept_steep);
  CHECK(st.kept_steep > 0); /* the fillet and the web corner */

  /* Frames on: they can be polled, and a too small buffer is refused without losing the frame. */
  cfg.frames = 1;
  need = ss_required_bytes(&cfg, &bud);
  CHECK(ss_init(mem, sizeof mem, &cfg, &bud, &s) == SS_OK);
  for (k = 0; k < 100; ++k) {
    scan_c_profile(k, line);
    while (ss_push(s, &h, line, SCAN_C_POINTS) == SS_ERR_OUTPUT_FULL)
      while (ss_poll_points(s, out, 64) != 0) {
      }
    while (ss_poll_points(s, out, 64) != 0) {
    }
  }
  while (ss_flush(s) == SS_ERR_OUTPUT_FULL)
    while (ss_poll_points(s, out, 64) != 0) {
    }
  CHECK(ss_poll_frame(s, buf, sizeof buf, &len) == SS_ERR_BUFFER);
  {
    static uint8_t big[2048];
    CHECK(ss_poll_frame(s, big, sizeof big, &len) == SS_OK);
    CHECK(len > 40 && memcmp(big, "SSRF", 4) == 0);
    /* Frames nobody polls: the queue of 8 keeps the newest, and the rest are counted as dropped. */
    ss_get_stats(s, &st);
    CHECK(st.frames > 9);
    CHECK(st.frames_dropped == st.frames - 8);
    CHECK(st.frames_queued == 7); /* one was polled above */
  }
  if (failures == 0) printf("1 passed, 0 failed\n");
  return failures == 0 ? 0 : 1;
}
