/* A minimal firmware image: the C API over a small embedded scan, results left in memory for a
 * debugger (and checked: the image ends in an endless loop either way). No heap, no stdio. */
#include <stdint.h>

#include "../../examples/c_api/scan_c.h"
#include "seamstream/seamstream.h"

#define SS_ARENA_BYTES (600u * 1024u)

static unsigned char g_arena[SS_ARENA_BYTES] __attribute__((aligned(16)));
static ss_point g_line[SCAN_C_POINTS];
static ss_out_point g_out[64];
volatile uint32_t g_result;      /* 1: the counters add up */
volatile uint64_t g_points_in, g_kept, g_polled;

int main(void) {
  ss_config cfg;
  ss_budget bud;
  ss_instance* s;
  ss_stats st;
  ss_scanline_header h = {0, 0, 0, 0.0, 0};
  unsigned k;
  size_t n;
  uint64_t polled = 0;
  ss_default_config(&cfg);
  ss_default_budget(&bud);
  if (ss_required_bytes(&cfg, &bud) > sizeof g_arena) return 1;
  if (ss_init(g_arena, sizeof g_arena, &cfg, &bud, &s) != SS_OK) return 2;
  for (k = 0; k < 120; ++k) {
    scan_c_profile(k, g_line);
    h.sequence = k;
    while (ss_push(s, &h, g_line, SCAN_C_POINTS) == SS_ERR_OUTPUT_FULL)
      while ((n = ss_poll_points(s, g_out, 64)) != 0) polled += n;
    while ((n = ss_poll_points(s, g_out, 64)) != 0) polled += n;
  }
  while (ss_flush(s) == SS_ERR_OUTPUT_FULL)
    while ((n = ss_poll_points(s, g_out, 64)) != 0) polled += n;
  while ((n = ss_poll_points(s, g_out, 64)) != 0) polled += n;
  ss_get_stats(s, &st);
  g_points_in = st.points_in;
  g_kept = st.kept_flat + st.kept_steep;
  g_polled = polled;
  g_result = (st.points_in == st.kept_flat + st.kept_steep + st.represented + st.rejected_nonfinite + st.rejected_outside +
                                 st.rejected_late + st.rejected_budget) &&
             polled == g_kept;
  return 0;
}
