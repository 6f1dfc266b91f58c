/* A small embedded scan for C examples and the firmware image: a flat plate with a 90-degree
 * web and a round fillet between them, as laser profiles across the travel axis x. */
#ifndef SEAMSTREAM_SCAN_C_H
#define SEAMSTREAM_SCAN_C_H

#include <math.h>

#include "seamstream/seamstream.h"

#define SCAN_C_POINTS 400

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
      y = -5.0f + 5.0f * sinf(a);
      z = 5.0f - 5.0f * cosf(a);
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
