/* Tests of the core's C ABI itself, in C99: bad arguments, too little and misaligned memory, calls
 * out of order, and a full run whose counters add up. Exit code 0 = pass; prints what failed. */
#include <stdio.h>
#include <string.h>

#include "../../firmware_iface/cortex_m7/scan_c.h"
#include "seamstream/seamstream.h"
#include "seamstream/seamstream_rx.h"
#include "seamstream/seamstream_filter.h"
#include "seamstream/seamstream_seam.h"

#include "check.h"

static unsigned char mem[1 << 20] __attribute__((aligned(16)));
static unsigned char seam_mem[1 << 18] __attribute__((aligned(16)));
static unsigned char link_mem[1 << 20] __attribute__((aligned(16)));
static unsigned char rx_mem[SS_RX_MEMORY_BYTES] __attribute__((aligned(16)));

/* What the robot decoded of the seam frames. */
static ss_seam_vertex g_rx[256];
static size_t g_rx_n;
static void on_rx_seam(void* ctx, const ss_seam_vertex* v, uint32_t seq) {
  (void)ctx;
  (void)seq;
  if (g_rx_n < 256) g_rx[g_rx_n++] = *v;
}
static size_t g_rx_points, g_rx_steep;
static void on_rx_points(void* ctx, const ss_rx_point* p, size_t n, uint32_t seq) {
  size_t i;
  (void)ctx;
  (void)seq;
  g_rx_points += n;
  for (i = 0; i < n; ++i) g_rx_steep += p[i].steep;
}

/* The stream filters (0.4): a spike on every profile is an outlier, a limit cuts the web's top;
 * what comes out is what the counters say. */
static size_t g_filtered, g_filtered_lines;
static float g_filtered_zmax;
static void on_filtered(void* ctx, const ss_scanline_header* h, const ss_point* p, size_t n) {
  size_t i;
  (void)ctx;
  (void)h;
  g_filtered += n;
  ++g_filtered_lines;
  for (i = 0; i < n; ++i)
    if (p[i].z_mm > g_filtered_zmax) g_filtered_zmax = p[i].z_mm;
}
static unsigned char filter_mem[1 << 16] __attribute__((aligned(16)));
static void filter_abi(void) {
  ss_filter_config c;
  ss_filter* f;
  ss_filter_stats st;
  ss_scanline_header h;
  ss_point line[SCAN_C_POINTS];
  unsigned k, i, above = 0;
  ss_filter_default_config(&c);
  c.max_scanline = SCAN_C_POINTS;
  c.sor_k = 8;
  c.sor_mult = 1.0f;
  c.limits[0].axis = 2;
  c.limits[0].lo = -1.0f;
  c.limits[0].hi = 30.0f;
  c.n_limits = 1;
  CHECK(ss_filter_required_bytes(&c) > 0 && ss_filter_required_bytes(&c) <= sizeof filter_mem);
  CHECK(ss_filter_init(filter_mem + 8, sizeof filter_mem - 8, &c, on_filtered, NULL, &f) == SS_ERR_MISALIGNED);
  CHECK(ss_filter_init(filter_mem, 64, &c, on_filtered, NULL, &f) == SS_ERR_TOO_SMALL);
  c.sor_k = 65;
  CHECK(ss_filter_required_bytes(&c) == 0);
  CHECK(ss_filter_init(filter_mem, sizeof filter_mem, &c, on_filtered, NULL, &f) == SS_ERR_ARGUMENT);
  c.sor_k = 8;
  /* Six limits fit the struct's array, a seventh does not (and is never read). */
  for (i = 1; i < 6; ++i) {
    c.limits[i].axis = i % 3;
    c.limits[i].lo = -1e6f;
    c.limits[i].hi = 1e6f;
  }
  c.n_limits = 6;
  CHECK(ss_filter_required_bytes(&c) > 0);
  c.n_limits = 7;
  CHECK(ss_filter_required_bytes(&c) == 0);
  CHECK(ss_filter_init(filter_mem, sizeof filter_mem, &c, on_filtered, NULL, &f) == SS_ERR_ARGUMENT);
  c.n_limits = 1;
  CHECK(ss_filter_init(filter_mem, sizeof filter_mem, &c, on_filtered, NULL, &f) == SS_OK);
  CHECK(ss_filter_push(NULL, &h, line, 1) == SS_ERR_STATE);
  memset(&h, 0, sizeof h);
  for (k = 0; k < 100; ++k) {
    scan_c_profile(k, line);
    line[100].z_mm += 3.0f; /* a spike 3 mm above the flange */
    for (i = 0; i < SCAN_C_POINTS; ++i) above += line[i].z_mm > 30.0f;
    h.sequence = k;
    CHECK(ss_filter_push(f, &h, line, SCAN_C_POINTS) == SS_OK);
  }
  CHECK(ss_filter_flush(f) == SS_OK);
  ss_filter_get_stats(f, &st);
  CHECK(st.in == 100u * SCAN_C_POINTS);
  CHECK(st.in == st.out + st.outside + st.outliers);
  CHECK(st.out == g_filtered && g_filtered_lines == 100);
  CHECK(st.outside == above && above > 0); /* counted here, point by point */
  CHECK(st.outliers >= 100);               /* every spike */
  CHECK(st.outliers < 200);                /* and hardly anything else */
  CHECK(g_filtered_zmax <= 30.0f);
  printf("filter: %llu in, %llu outside the limit, %llu outliers\n", (unsigned long long)st.in, (unsigned long long)st.outside,
         (unsigned long long)st.outliers);
}

/* The same scan in varint and in packed frames (0.4): the robot's decoder gets every kept point
 * either way; packed frames are kind 3 and smaller. Returns the frames' bytes. */
static uint64_t coded_scan(int packed) {
  ss_config cfg;
  ss_budget bud;
  ss_instance* s;
  ss_rx* rx;
  ss_stats st;
  ss_scanline_header h;
  ss_point line[SCAN_C_POINTS];
  ss_out_point out[64];
  static uint8_t frame[2048];
  size_t len, kept = 0, n, steep = 0, i;
  int k, kinds_ok = 1;
  ss_default_config(&cfg);
  ss_default_budget(&bud);
  cfg.frames = 1;
  bud.output_frames = 64; /* what a flush may emit at once */
  memset(&h, 0, sizeof h);
  CHECK(ss_required_bytes(&cfg, &bud) <= sizeof link_mem);
  /* Any int where the ABI says ss_mode or ss_frame_coding is refused (C lets a caller put one there). */
  {
    ss_config bad = cfg;
    ss_instance* none = NULL;
    bad.mode = (ss_mode)99;
    CHECK(ss_init(link_mem, sizeof link_mem, &bad, &bud, &none) == SS_ERR_ARGUMENT && none == NULL);
    bad.mode = (ss_mode)-1;
    CHECK(ss_init(link_mem, sizeof link_mem, &bad, &bud, &none) == SS_ERR_ARGUMENT && none == NULL);
  }
  CHECK(ss_init(link_mem, sizeof link_mem, &cfg, &bud, &s) == SS_OK);
  CHECK(ss_set_frame_coding(s, (ss_frame_coding)7) == SS_ERR_ARGUMENT);
  CHECK(ss_set_frame_coding(s, (ss_frame_coding)-3) == SS_ERR_ARGUMENT);
  if (packed) CHECK(ss_set_frame_coding(s, SS_FRAME_PACKED) == SS_OK);
  CHECK(ss_rx_create(rx_mem, sizeof rx_mem, NULL, on_rx_points, NULL, &rx) == SS_OK);
  g_rx_points = g_rx_steep = 0;
  for (k = 0; k <= 200; ++k) {
    ss_status r;
    if (k < 200) {
      scan_c_profile(k, line);
      h.sequence = (uint32_t)k;
      while ((r = ss_push(s, &h, line, SCAN_C_POINTS)) == SS_ERR_OUTPUT_FULL)
        while ((n = ss_poll_points(s, out, 64)) != 0)
          for (i = 0, kept += n; i < n; ++i) steep += out[i].steep;
      CHECK(r == SS_OK);
      if (k == 0) CHECK(ss_set_frame_coding(s, SS_FRAME_VARINT) == SS_ERR_STATE); /* too late: points came in */
    } else {
      while ((r = ss_flush(s)) == SS_ERR_OUTPUT_FULL)
        while ((n = ss_poll_points(s, out, 64)) != 0)
          for (i = 0, kept += n; i < n; ++i) steep += out[i].steep;
      CHECK(r == SS_OK);
    }
    while ((n = ss_poll_points(s, out, 64)) != 0) {
      kept += n;
      for (i = 0; i < n; ++i) steep += out[i].steep;
    }
    while (ss_poll_frame(s, frame, sizeof frame, &len) == SS_OK) {
      CHECK(ss_rx_frame(rx, frame, len) == SS_RX_OK);
      if (((frame[5] >> 1) & 3) != (packed ? 3 : 0)) kinds_ok = 0;
    }
  }
  ss_get_stats(s, &st);
  CHECK(kinds_ok);
  CHECK(st.frames_dropped == 0);
  CHECK(kept == st.kept_flat + st.kept_steep && kept > 1000);
  CHECK(g_rx_points == kept);
  CHECK(g_rx_steep == steep);
  return st.frame_bytes;
}

static float fabs_(float v) { return v < 0 ? -v : v; }

/* The seam of scan_c's profiles (a web at y = 0 on a flange at z = 0, a fillet of radius 5 on the
 * -y side): by hand, the root is (x, 0, 0) plus the scan's mean noise (0.015 mm up), the side -1,
 * a vertex every millimetre from 0 to 49 (200 profiles, 0.25 mm apart). Then the robot link: the
 * vertices through seam frames, decoded by the C receiver at 0.01 mm. */
static void seam_abi(void) {
  ss_seam_config c;
  ss_seam* sm = NULL;
  ss_seam_vertex v[64];
  ss_seam_stats st;
  ss_scanline_header h;
  ss_point line[SCAN_C_POINTS];
  size_t got = 0, n, i, need;
  unsigned k;
  ss_config cfg;
  ss_budget bud;
  ss_instance* s = NULL;
  ss_rx* rx = NULL;
  ss_rx_seam_stats rs;
  static ss_seam_vertex all[128];
  static uint8_t frame[4096];
  size_t len;

  memset(&h, 0, sizeof h);
  ss_seam_default_config(&c);
  CHECK(ss_seam_required_bytes(NULL) == 0);
  need = ss_seam_required_bytes(&c);
  CHECK(need > 0 && need <= sizeof seam_mem);
  CHECK(ss_seam_create(seam_mem + 8, sizeof seam_mem - 8, &c, &sm) == SS_ERR_MISALIGNED);
  CHECK(ss_seam_create(seam_mem, need - 16, &c, &sm) == SS_ERR_TOO_SMALL);
  CHECK(ss_seam_create(NULL, sizeof seam_mem, &c, &sm) == SS_ERR_ARGUMENT);
  c.queue = 0;
  CHECK(ss_seam_create(seam_mem, sizeof seam_mem, &c, &sm) == SS_ERR_ARGUMENT);
  ss_seam_default_config(&c);
  CHECK(ss_seam_create(seam_mem, sizeof seam_mem, &c, &sm) == SS_OK);
  /* A bad handle is SS_ERR_STATE, as from ss_push and ss_filter_push. */
  CHECK(ss_seam_push_line(NULL, &h, line, SCAN_C_POINTS) == SS_ERR_STATE);
  CHECK(ss_push(NULL, &h, line, SCAN_C_POINTS) == SS_ERR_STATE);
  CHECK(ss_filter_push(NULL, &h, line, SCAN_C_POINTS) == SS_ERR_STATE);
  CHECK(ss_seam_push_line(sm, NULL, line, SCAN_C_POINTS) == SS_ERR_ARGUMENT);
  CHECK(ss_seam_finish(NULL) == SS_ERR_STATE);
  for (k = 0; k < 200; ++k) {
    scan_c_profile(k, line);
    h.sequence = k;
    h.timestamp_ns = 1000000ull * k;
    CHECK(ss_seam_push_line(sm, &h, line, SCAN_C_POINTS) == SS_OK);
    while ((n = ss_seam_poll(sm, v, 64)) != 0)
      for (i = 0; i < n && got < 128; ++i) all[got++] = v[i];
  }
  CHECK(ss_seam_finish(sm) == SS_OK);
  while ((n = ss_seam_poll(sm, v, 64)) != 0)
    for (i = 0; i < n && got < 128; ++i) all[got++] = v[i];
  ss_seam_get_stats(sm, &st);
  CHECK(got == 50);
  CHECK(st.vertices == 50 && st.profiles == 200 && st.profiles_with_joint == 200 && st.vertices_dropped == 0);
  for (i = 0; i < got; ++i) {
    CHECK(all[i].side == -1);
    CHECK(fabs_((float)all[i].travel_mm - (float)i) < 1e-4f);
    CHECK(fabs_(all[i].root[0] - (float)i) < 1e-4f);
    CHECK(fabs_(all[i].root[1]) < 0.02f);
    CHECK(fabs_(all[i].root[2] - 0.015f) < 0.02f);
  }
  CHECK((all[0].events & SS_SEAM_START) != 0 && (all[got - 1].events & SS_SEAM_END) != 0);

  /* Nobody polls a queue of 8: the 50 vertices leave the newest 8 (42..49 mm, the end among them), and
   * the 42 overwritten are counted. */
  ss_seam_default_config(&c);
  c.queue = 8;
  CHECK(ss_seam_create(seam_mem, sizeof seam_mem, &c, &sm) == SS_OK);
  for (k = 0; k < 200; ++k) {
    scan_c_profile(k, line);
    h.sequence = k;
    h.timestamp_ns = 1000000ull * k;
    CHECK(ss_seam_push_line(sm, &h, line, SCAN_C_POINTS) == SS_OK);
  }
  CHECK(ss_seam_finish(sm) == SS_OK);
  n = ss_seam_poll(sm, v, 64);
  ss_seam_get_stats(sm, &st);
  CHECK(n == 8 && st.vertices == 50 && st.vertices_dropped == 42);
  for (i = 0; i < n; ++i) CHECK(fabs_((float)v[i].travel_mm - (float)(42 + i)) < 1e-4f);
  CHECK((v[7].events & SS_SEAM_END) != 0);
  CHECK(ss_seam_poll(sm, v, 64) == 0);

  /* The receiver's start (ss_rx_create, since 0.6; ss_rx_init was removed in 0.7): what it refuses,
   * and its instance decodes. */
  CHECK(ss_rx_required_bytes() > 0 && ss_rx_required_bytes() <= sizeof rx_mem);
  {
    static const uint8_t junk[3] = {1, 2, 3};
    ss_rx_mac no_compute;
    ss_rx_stats rs;
    no_compute.compute = NULL;
    no_compute.ctx = NULL;
    no_compute.key_check = 0;
    CHECK(ss_rx_create(rx_mem + 8, sizeof rx_mem - 8, NULL, on_rx_points, NULL, &rx) == SS_ERR_MISALIGNED);
    CHECK(ss_rx_create(rx_mem, ss_rx_required_bytes() - 16, NULL, on_rx_points, NULL, &rx) == SS_ERR_TOO_SMALL);
    CHECK(ss_rx_create(NULL, sizeof rx_mem, NULL, on_rx_points, NULL, &rx) == SS_ERR_ARGUMENT);
    CHECK(ss_rx_create(rx_mem, sizeof rx_mem, NULL, on_rx_points, NULL, NULL) == SS_ERR_ARGUMENT);
    CHECK(ss_rx_create(rx_mem, sizeof rx_mem, &no_compute, on_rx_points, NULL, &rx) == SS_ERR_ARGUMENT);
    rx = NULL;
    CHECK(ss_rx_create(rx_mem, ss_rx_required_bytes(), NULL, on_rx_points, NULL, &rx) == SS_OK && rx != NULL);
    CHECK(ss_rx_frame(rx, junk, sizeof junk) == SS_RX_TOO_SHORT);
    ss_rx_get_stats(rx, &rs);
    CHECK(rs.frames == 1 && rs.too_short == 1 && rs.accepted == 0);
  }

  /* To the robot: seam frames from an instance with frames on, decoded by the C receiver. */
  ss_default_config(&cfg);
  ss_default_budget(&bud);
  cfg.frames = 1;
  CHECK(ss_init(link_mem, sizeof link_mem, &cfg, &bud, &s) == SS_OK);
  CHECK(ss_init(mem, sizeof mem, &cfg, &bud, NULL) == SS_ERR_ARGUMENT);
  CHECK(ss_rx_create(rx_mem, sizeof rx_mem, NULL, on_rx_points, NULL, &rx) == SS_OK);
  ss_rx_set_seam_callback(rx, on_rx_seam, NULL);
  CHECK(ss_send_seam(s, NULL) == SS_ERR_ARGUMENT);
  for (i = 0; i < got; ++i) {
    CHECK(ss_send_seam(s, &all[i]) == SS_OK);
    while (ss_poll_frame(s, frame, sizeof frame, &len) == SS_OK) CHECK(ss_rx_frame(rx, frame, len) == SS_RX_OK);
  }
  ss_rx_get_seam_stats(rx, &rs);
  CHECK(rs.seam_frames == got && rs.seam_vertices == got && g_rx_n == got);
  for (i = 0; i < g_rx_n; ++i) {
    CHECK(g_rx[i].side == all[i].side && g_rx[i].events == all[i].events && g_rx[i].joints == all[i].joints);
    CHECK(g_rx[i].timestamp_ns == all[i].timestamp_ns);
    for (k = 0; k < 3; ++k) CHECK(fabs_(g_rx[i].root[k] - all[i].root[k]) <= 0.0051f);
    CHECK(fabs_(g_rx[i].leg_flange_mm - all[i].leg_flange_mm) <= 0.0051f);
  }
}

/* SS_MODE_FEATURE (0.5) on scan_c's 200 profiles, one sensor: the fillet (radius 5 mm, y in
 * [-5, 0], z in [0, 5]) and its two toes are the scan's only shape, and its ends (the flange's
 * edge at y = -30, the web's top, the first and last profiles) its only boundary; so every feature
 * point lies within a reach of those, and the feature cells keep every feature point (no target). The output queue must also
 * take the line rings. */
static void feature_abi(void) {
  ss_config cfg;
  ss_budget bud;
  ss_instance* s;
  ss_stats st;
  ss_scanline_header h;
  ss_point line[SCAN_C_POINTS];
  ss_out_point out[64];
  size_t n, i, kept = 0, steep = 0, stray = 0;
  unsigned k;
  ss_status r;
  uint64_t rings;
  float margin = 0.0f;
  ss_default_config(&cfg);
  ss_default_budget(&bud);
  cfg.mode = SS_MODE_FEATURE;
  cfg.flat_keep = 0.1f;
  /* scan_c's "noise" is a sawtooth, a ramp along the line that second differences cannot see, so
   * the derived reach would be the 2-spacing floor (0.3 mm) and every tooth a crease: given. */
  cfg.feature_reach_mm = 2.0f;
  bud.max_scanline = SCAN_C_POINTS;
  rings = (uint64_t)bud.feature_rings * (3u * bud.feature_line_stride + 1u) * bud.max_scanline;
  bud.output_points = (uint32_t)(bud.window_points + rings + bud.max_scanline - 1u);
  CHECK(ss_required_bytes(&cfg, &bud) == 0); /* one point short of the rings' room */
  bud.output_points += 1u;
  CHECK(ss_required_bytes(&cfg, &bud) > 0 && ss_required_bytes(&cfg, &bud) <= sizeof link_mem);
  cfg.feature_potential = 1.5f;
  CHECK(ss_init(link_mem, sizeof link_mem, &cfg, &bud, &s) == SS_ERR_ARGUMENT);
  cfg.feature_potential = 0.5f;
  CHECK(ss_init(link_mem, sizeof link_mem, &cfg, &bud, &s) == SS_OK);
  memset(&h, 0, sizeof h);
  for (k = 0; k <= 200; ++k) {
    if (k < 200) {
      scan_c_profile(k, line);
      h.sequence = k;
      while ((r = ss_push(s, &h, line, SCAN_C_POINTS)) == SS_ERR_OUTPUT_FULL) CHECK(0);
      CHECK(r == SS_OK);
    } else {
      CHECK(ss_flush(s) == SS_OK);
    }
    ss_get_stats(s, &st);
    margin = 2.0f * st.feature_reach_mm + 0.5f; /* a potential point neighbours a valley-ridge point */
    while ((n = ss_poll_points(s, out, 64)) != 0)
      for (i = 0, kept += n; i < n; ++i) {
        const float x = out[i].p.x_mm, y = out[i].p.y_mm, z = out[i].p.z_mm;
        const int near_fillet = y > -5.0f - margin && z < 5.0f + margin;
        const int near_end = y < -30.0f + margin || z > 5.0f + (60.0f - 32.85398f) - margin || x < margin ||
                             x > 0.25f * 199.0f - margin;
        steep += out[i].steep;
        if (out[i].steep && !near_fillet && !near_end) ++stray;
      }
  }
  ss_get_stats(s, &st);
  CHECK(st.points_in == st.kept_flat + st.kept_steep + st.represented + st.rejected_nonfinite + st.rejected_outside +
                            st.rejected_late + st.rejected_budget + st.live_points);
  CHECK(st.live_points == 0);
  CHECK(kept == st.kept_flat + st.kept_steep);
  CHECK(st.features_ridge > 0 && st.features_edge > 0);
  CHECK(st.kept_steep == st.features_edge + st.features_ridge + st.features_potential);
  CHECK(steep == st.kept_steep);
  CHECK(stray == 0);
  CHECK(st.feature_reach_mm == 2.0f);
  printf("feature: %llu in, %llu kept (%llu feature points: %llu edge, %llu valley-ridge, %llu potential; reach %.2f mm)\n",
         (unsigned long long)st.points_in, (unsigned long long)kept, (unsigned long long)st.kept_steep,
         (unsigned long long)st.features_edge, (unsigned long long)st.features_ridge, (unsigned long long)st.features_potential,
         (double)st.feature_reach_mm);
}

/* flat_stream (0.8): the scan with and without it, the same target. Returns the stats of the run. */
static unsigned char flat_mem[4 << 20] __attribute__((aligned(16)));
/* *late_peak: the most points stored after a push in the scan's second half (the peak is the
 * window's start, before any cell behind has finished: the same with and without). */
static void flat_run(int on, ss_stats* st, size_t* polled, uint64_t* late_peak) {
  ss_config cfg;
  ss_budget bud;
  ss_instance* s = NULL;
  ss_scanline_header h;
  ss_point line[SCAN_C_POINTS];
  ss_out_point out[64];
  size_t n;
  unsigned k;
  ss_status r;
  ss_default_config(&cfg);
  ss_default_budget(&bud);
  cfg.target_keep = 0.15f;
  cfg.cell_mm = 4.0f; /* no calibration buffer: the peak is the window's (a derived cell's would be the buffer's) */
  cfg.flat_stream = on;
  /* A window that holds the scan's need, so the peak is what the cells stored, not the budget. */
  bud.window_points = 24576;
  bud.live_cells = 1024;
  bud.output_points = bud.window_points + bud.max_scanline;
  CHECK(ss_required_bytes(&cfg, &bud) > 0 && ss_required_bytes(&cfg, &bud) <= sizeof flat_mem);
  *polled = 0;
  *late_peak = 0;
  memset(&h, 0, sizeof h);
  memset(st, 0, sizeof *st);
  CHECK(ss_init(flat_mem, sizeof flat_mem, &cfg, &bud, &s) == SS_OK);
  if (s == NULL) return;
  for (k = 0; k < 200; ++k) {
    scan_c_profile(k, line);
    h.sequence = k;
    while ((r = ss_push(s, &h, line, SCAN_C_POINTS)) == SS_ERR_OUTPUT_FULL)
      while ((n = ss_poll_points(s, out, 64)) != 0) *polled += n;
    CHECK(r == SS_OK);
    while ((n = ss_poll_points(s, out, 64)) != 0) *polled += n;
    ss_get_stats(s, st);
    if (k >= 100 && st->live_points > *late_peak) *late_peak = st->live_points;
  }
  while ((r = ss_flush(s)) == SS_ERR_OUTPUT_FULL)
    while ((n = ss_poll_points(s, out, 64)) != 0) *polled += n;
  CHECK(r == SS_OK);
  while ((n = ss_poll_points(s, out, 64)) != 0) *polled += n;
  ss_get_stats(s, st);
}

static void flat_stream_abi(void) {
  ss_config cfg;
  ss_budget bud;
  ss_instance* s = NULL;
  ss_stats on, off;
  size_t polled_on, polled_off, need_off, need_on;
  uint64_t late_on, late_off;
  const float bad[] = {0.0f, -1.0f, 0.999f, 1000.5f};
  unsigned i;
  volatile float zero = 0.0f;
  ss_default_config(&cfg);
  ss_default_budget(&bud);
  CHECK(cfg.flat_stream == 0 && cfg.flat_stream_slack == 4.0f); /* off, Config::flat_stream_slack's 4 */
  need_off = ss_required_bytes(&cfg, &bud);
  cfg.flat_stream = 1;
  need_on = ss_required_bytes(&cfg, &bud);
  if (!ss_flat_stream_built()) {
    /* Compiled out (SEAMSTREAM_FLAT_STREAM=OFF): refused, never ignored; off still runs. */
    printf("flat_stream: not built, refused\n");
    CHECK(need_on == 0);
    CHECK(ss_init(link_mem, sizeof link_mem, &cfg, &bud, &s) == SS_ERR_ARGUMENT);
    flat_run(0, &off, &polled_off, &late_off);
    CHECK(off.points_in == 200u * SCAN_C_POINTS && polled_off == off.kept_flat + off.kept_steep);
    return;
  }
  /* The hint table: 32 B a slot (24 before 2026-12-25's plane screen), 1,024 slots (the power of
   * two >= 2 x 512 live cells). */
  CHECK(need_on == need_off + 32u * 1024u);
  for (i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
    cfg.flat_stream_slack = bad[i];
    CHECK(ss_required_bytes(&cfg, &bud) == 0);
    CHECK(ss_init(link_mem, sizeof link_mem, &cfg, &bud, &s) == SS_ERR_ARGUMENT);
  }
  cfg.flat_stream_slack = zero / zero; /* NaN */
  CHECK(ss_required_bytes(&cfg, &bud) == 0);
  CHECK(ss_init(link_mem, sizeof link_mem, &cfg, &bud, &s) == SS_ERR_ARGUMENT);
  cfg.flat_stream = 0; /* off: the slack is not read (a 0.7 caller's zeroed field) */
  CHECK(ss_required_bytes(&cfg, &bud) == need_off);
  CHECK(ss_init(link_mem, sizeof link_mem, &cfg, &bud, &s) == SS_OK);

  flat_run(0, &off, &polled_off, &late_off);
  flat_run(1, &on, &polled_on, &late_on);
  CHECK(off.thinned_points == 0 && off.cells_thinned == 0);
  CHECK(on.points_in == 200u * SCAN_C_POINTS && on.live_points == 0);
  CHECK(on.points_in == on.kept_flat + on.kept_steep + on.represented + on.rejected_nonfinite + on.rejected_outside +
                            on.rejected_late + on.rejected_budget);
  CHECK(polled_on == on.kept_flat + on.kept_steep);
  CHECK(on.cells_thinned > 0 && on.thinned_points > 0);
  CHECK(on.thinned_points + on.cell_overflow_points <= on.represented); /* not stored, so represented */
  CHECK(on.thinned_steep <= on.cells_thinned);
  CHECK(on.kept_steep > 0);
  CHECK(on.peak_live_points > 0 && on.peak_live_points <= off.peak_live_points);
  CHECK(late_on > 0 && 4 * late_on < 3 * late_off); /* the window stores under 3/4 of its points */
  CHECK(on.forced_finishes == 0 && off.forced_finishes == 0); /* the window was never full */
  printf("flat_stream: stored points, second half's peak %llu (off %llu), the scan's %llu (off %llu), %llu cells thinned (%llu proved steep), %llu points not stored; "
         "kept %llu (off %llu); %llu bytes (off %llu)\n",
         (unsigned long long)late_on, (unsigned long long)late_off, (unsigned long long)on.peak_live_points,
         (unsigned long long)off.peak_live_points, (unsigned long long)on.cells_thinned, (unsigned long long)on.thinned_steep, (unsigned long long)on.thinned_points,
         (unsigned long long)polled_on, (unsigned long long)polled_off, (unsigned long long)need_on,
         (unsigned long long)need_off);
}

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
  {
    /* The string names the same ABI version as the numbers (it once said 0.3.0 at ABI 0.6). */
    char want[48];
    snprintf(want, sizeof want, "seamstream C ABI %d.%d.%d", SS_VERSION_MAJOR, SS_VERSION_MINOR, SS_VERSION_PATCH);
    CHECK(strcmp(ss_version(), want) == 0);
  }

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
  seam_abi();
  filter_abi();
  feature_abi();
  flat_stream_abi();
  {
    const uint64_t varint = coded_scan(0), packed = coded_scan(1);
    CHECK(packed > 0 && (double)packed < 0.7 * (double)varint);
    printf("frames: varint %llu bytes, packed %llu\n", (unsigned long long)varint, (unsigned long long)packed);
  }
  if (failures == 0) printf("1 passed, 0 failed\n");
  return failures == 0 ? 0 : 1;
}
