/* A small embedded scan for the firmware image, its host reference, the ABI test and the C example: a flat plate with a 90-degree
 * web and a round fillet between them, as laser profiles across the travel axis x. */
#ifndef SEAMSTREAM_SCAN_C_H
#define SEAMSTREAM_SCAN_C_H

#include "seamstream/seamstream.h"

#ifndef SCAN_C_POINTS
#define SCAN_C_POINTS 400 /* points a profile; the 1,280-point images build with -DSCAN_C_POINTS=1280 */
#endif

/* sin and cos on [0, pi/2] by their Taylor series in float: the same bits from every C library
 * (newlib's sinf and glibc's may differ in the last place), so the firmware image and the host
 * build see the very same scan and their results can be compared exactly. */
static inline float scan_c_sin(float a) {
  const float a2 = a * a;
  return a * (1.0f - a2 / 6.0f * (1.0f - a2 / 20.0f * (1.0f - a2 / 42.0f * (1.0f - a2 / 72.0f * (1.0f - a2 / 110.0f)))));
}
static inline float scan_c_cos(float a) {
  const float a2 = a * a;
  return 1.0f - a2 / 2.0f * (1.0f - a2 / 12.0f * (1.0f - a2 / 30.0f * (1.0f - a2 / 56.0f * (1.0f - a2 / 90.0f))));
}

/* Profile k (travel x = 0.25 k mm): flange y in [-30, 0), a fillet of radius 5, the web z up. */
static inline void scan_c_profile(unsigned k, ss_point* out) {
  unsigned i;
  const float x = 0.25f * (float)k;
  for (i = 0; i < SCAN_C_POINTS; ++i) {
    const float s = (float)i / (float)(SCAN_C_POINTS - 1) * 60.0f; /* arc length along the profile */
    float y, z;
    if (s < 25.0f) { /* flange */
      y = -30.0f + s;
      z = 0.0f;
    } else if (s < 25.0f + 7.85398f) { /* quarter-circle fillet */
      const float a = (s - 25.0f) / 5.0f;
      y = -5.0f + 5.0f * scan_c_sin(a);
      z = 5.0f - 5.0f * scan_c_cos(a);
    } else { /* web */
      y = 0.0f;
      z = 5.0f + (s - 25.0f - 7.85398f);
    }
    out[i].x_mm = x;
    out[i].y_mm = y;
    out[i].z_mm = z + 0.003f * (float)((i * 7919u + k * 104729u) % 11u); /* a little deterministic noise */
    out[i].intensity = 100.0f;
    out[i].tag = k * SCAN_C_POINTS + i;
  }
}

#endif
