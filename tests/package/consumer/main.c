/* Installed-package consumer, C: the C ABI. */
#include <stdio.h>

#include "seamstream/seamstream.h"

int main(void) {
  static unsigned char mem[1 << 20] __attribute__((aligned(16)));
  ss_config cfg;
  ss_budget bud;
  ss_instance* s;
  ss_point line[100];
  ss_out_point out[64];
  ss_scanline_header h = {0, 0, 0, 0.0, 0};
  ss_stats st;
  int k, i;
  size_t got = 0, n;
  ss_default_config(&cfg);
  ss_default_budget(&bud);
  cfg.cell_mm = 2.0f;
  if (ss_init(mem, sizeof mem, &cfg, &bud, &s) != SS_OK) return 1;
  for (k = 0; k < 50; ++k) {
    for (i = 0; i < 100; ++i) {
      line[i].x_mm = 0.25f * (float)k;
      line[i].y_mm = 0.1f * (float)i;
      line[i].z_mm = 0;
      line[i].intensity = 0;
      line[i].tag = (uint32_t)i;
    }
    if (ss_push(s, &h, line, 100) != SS_OK) return 2;
    while ((n = ss_poll_points(s, out, 64)) != 0) got += n;
  }
  if (ss_flush(s) != SS_OK) return 3;
  while ((n = ss_poll_points(s, out, 64)) != 0) got += n;
  ss_get_stats(s, &st);
  printf("c %s %llu %zu\n", ss_version(), (unsigned long long)st.points_in, got);
  return got == st.kept_flat + st.kept_steep && got > 0 ? 0 : 4;
}
