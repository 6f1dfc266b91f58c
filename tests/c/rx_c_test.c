/* The receiver's C ABI from plain C99: decodes the length-prefixed SSRF frames in FILE (written
 * by the C++ test beside it) and prints "frames accepted points steep" for it to check. */
#include <stdio.h>
#include <stdlib.h>

#include "seamstream/seamstream_rx.h"

static unsigned long long g_points, g_steep;

static void on_points(void* ctx, const ss_rx_point* pts, size_t n, uint32_t seq) {
  size_t i;
  (void)ctx;
  (void)seq;
  g_points += n;
  for (i = 0; i < n; ++i) g_steep += pts[i].steep;
}

int main(int argc, char** argv) {
  static unsigned char mem[1 << 16] __attribute__((aligned(16)));
  static unsigned char buf[65536];
  ss_rx* rx = NULL;
  ss_rx_stats st;
  FILE* f;
  unsigned char lenb[2];
  if (argc != 2) return 2;
  if (ss_rx_required_bytes() > sizeof mem) return 3;
  if (ss_rx_create(mem + 1, sizeof mem - 1, NULL, on_points, NULL, &rx) != SS_ERR_MISALIGNED) return 4;
  /* 16-byte alignment (the header's "alignment 16"), not just a word's. */
  if (ss_rx_create(mem + 8, sizeof mem - 8, NULL, on_points, NULL, &rx) != SS_ERR_MISALIGNED) return 4;
  if (ss_rx_create(mem, 8, NULL, on_points, NULL, &rx) != SS_ERR_TOO_SMALL) return 5;
  if (ss_rx_create(mem, sizeof mem, NULL, on_points, NULL, &rx) != SS_OK) return 6;
  f = fopen(argv[1], "rb");
  if (f == NULL) return 7;
  while (fread(lenb, 1, 2, f) == 2) {
    size_t len = (size_t)lenb[0] | ((size_t)lenb[1] << 8);
    if (fread(buf, 1, len, f) != len) return 8;
    ss_rx_frame(rx, buf, len);
  }
  fclose(f);
  ss_rx_get_stats(rx, &st);
  printf("%llu %llu %llu %llu\n", (unsigned long long)st.frames, (unsigned long long)st.accepted, g_points, g_steep);
  return 0;
}
