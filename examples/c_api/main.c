/* seamstream from plain C99: a small scan through the C ABI, reduced points and frames polled. */
#include <stdio.h>
#include <stdlib.h>

#include "scan_c.h"
#include "seamstream/seamstream.h"

int main(void) {
  static unsigned char mem[1 << 20] __attribute__((aligned(16)));
  static ss_point line[SCAN_C_POINTS];
  static ss_out_point out[256];
  static uint8_t frame[2048];
  ss_config cfg;
  ss_budget bud;
  ss_instance* s;
  ss_stats st;
  ss_scanline_header h = {0, 0, 0, 0.0, 0};
  unsigned k;
  size_t need, n, len, polled = 0, frames = 0;
  ss_status r;

  ss_default_config(&cfg);
  ss_default_budget(&bud);
  cfg.frames = 1;
  need = ss_required_bytes(&cfg, &bud);
  printf("%s: instance %zu bytes\n", ss_version(), need);
  if (need == 0 || need > sizeof mem) return 1;
  if ((r = ss_init(mem, sizeof mem, &cfg, &bud, &s)) != SS_OK) {
    fprintf(stderr, "ss_init: %s\n", ss_status_name(r));
    return 1;
  }
  for (k = 0; k < 400; ++k) {
    scan_c_profile(k, line);
    h.sequence = k;
    h.travel_mm = 0.25 * k;
    while ((r = ss_push(s, &h, line, SCAN_C_POINTS)) == SS_ERR_OUTPUT_FULL)
      while ((n = ss_poll_points(s, out, 256)) != 0) polled += n;
    if (r != SS_OK) return 2;
    while ((n = ss_poll_points(s, out, 256)) != 0) polled += n;
    while (ss_poll_frame(s, frame, sizeof frame, &len) == SS_OK) ++frames;
  }
  while (ss_flush(s) == SS_ERR_OUTPUT_FULL)
    while ((n = ss_poll_points(s, out, 256)) != 0) polled += n;
  while ((n = ss_poll_points(s, out, 256)) != 0) polled += n;
  while (ss_poll_frame(s, frame, sizeof frame, &len) == SS_OK) ++frames;
  ss_get_stats(s, &st);
  printf("points in %llu, kept %llu (%llu steep), represented %llu, rejected %llu; polled %zu points, %zu frames; cell %.2f mm\n",
         (unsigned long long)st.points_in, (unsigned long long)(st.kept_flat + st.kept_steep), (unsigned long long)st.kept_steep,
         (unsigned long long)st.represented,
         (unsigned long long)(st.rejected_nonfinite + st.rejected_outside + st.rejected_late + st.rejected_budget), polled, frames,
         (double)st.cell_mm);
  return st.points_in == st.kept_flat + st.kept_steep + st.represented + st.rejected_nonfinite + st.rejected_outside +
                             st.rejected_late + st.rejected_budget &&
                 polled == st.kept_flat + st.kept_steep
             ? 0
             : 3;
}
