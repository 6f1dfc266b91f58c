/* See scan_run.h. */
#include "scan_run.h"

#include "scan_c.h"
#include "seamstream/seamstream.h"
#include "seamstream/seamstream_filter.h"
#include "seamstream/seamstream_seam.h"
#include "seamstream/seamstream_split.h"

#if SCAN_C_POINTS <= 400
#define SS_ARENA_BYTES (784u * 1024u) /* the split pass: an instance (696 KB) and its ring (80 KB) */
#define SEAM_ARENA_BYTES (24u * 1024u)
#define FILTER_ARENA_BYTES (40u * 1024u)
#else /* longer profiles (QEMU's board has 4 MiB of RAM; the firmware image stays at 400 points) */
#define SS_ARENA_BYTES (2048u * 1024u)
#define SEAM_ARENA_BYTES (96u * 1024u)
#define FILTER_ARENA_BYTES (128u * 1024u)
#endif
#define SCAN_PROFILES 120u

static unsigned char g_arena[SS_ARENA_BYTES] __attribute__((aligned(16)));
static ss_point g_line[SCAN_C_POINTS];
static ss_out_point g_out[64];
static uint8_t g_frame[1100];
static unsigned char g_seam_arena[SEAM_ARENA_BYTES] __attribute__((aligned(16)));
static ss_seam_vertex g_vertex[8];
static unsigned char g_filter_arena[FILTER_ARENA_BYTES] __attribute__((aligned(16)));

/* The default budget, its scanline widened to the profile where the profile is longer (1,280). */
static void scan_budget(ss_budget* bud) {
  ss_default_budget(bud);
  if (bud->max_scanline < SCAN_C_POINTS) {
    bud->max_scanline = SCAN_C_POINTS;
    bud->output_points = bud->window_points + bud->max_scanline;
  }
}

/* Bitwise CRC-32C (reflected 0x82F63B78), kept apart from the library's own table-driven one. */
static uint32_t crc_add(uint32_t crc, const uint8_t* d, unsigned n) {
  unsigned i, b;
  crc = ~crc;
  for (i = 0; i < n; ++i) {
    crc ^= d[i];
    for (b = 0; b < 8; ++b) crc = (crc >> 1) ^ (0x82F63B78u & (0u - (crc & 1u)));
  }
  return ~crc;
}

static void put_u32(uint8_t* o, uint32_t v) {
  o[0] = (uint8_t)v;
  o[1] = (uint8_t)(v >> 8);
  o[2] = (uint8_t)(v >> 16);
  o[3] = (uint8_t)(v >> 24);
}

static uint32_t float_bits(float f) {
  union {
    float f;
    uint32_t u;
  } x;
  x.f = f;
  return x.u;
}

static uint64_t since(const scan_cost* c, uint32_t t0) { return c ? (uint64_t)((c->clock() - t0) & c->mask) : 0u; }
static uint32_t clock_now(const scan_cost* c) { return c ? c->clock() : 0u; }

/* The check's own work, the bitwise CRC-32Cs over what came out (about 43 instructions a byte on the
 * Cortex-M7, 13 bytes a polled point), is not the library's: it is clocked around each batch into g_check_ticks
 * (and scan_cost.check_total) and taken off the stage it ran inside. What stays in a stage: the
 * library's calls (ss_push, ss_poll_points, ss_poll_frame, ...) and the loop that calls them. */
static scan_cost* g_cost;
static uint64_t g_check_ticks;
static uint32_t check_start(void) { return clock_now(g_cost); }
static void check_stop(uint32_t t0) { g_check_ticks += since(g_cost, t0); }

typedef struct {
  uint32_t t0;
  uint64_t check0;
} stage_clock;
static stage_clock stage_start(const scan_cost* c) {
  stage_clock s;
  s.check0 = g_check_ticks;
  s.t0 = clock_now(c);
  return s;
}
/* The ticks since s, less the check's inside them. */
static uint64_t stage_ticks(const scan_cost* c, stage_clock s) {
  const uint64_t all = since(c, s.t0), check = g_check_ticks - s.check0;
  return all > check ? all - check : 0u;
}

/* Every point the instance has ready: CRC-32C over x, y, z and class into *crc; how many into
 * *polled and, of them, how many from steep cells into *steep. */
static void poll_points(ss_instance* s, uint32_t* crc, uint64_t* polled, uint64_t* steep) {
  size_t n, i;
  uint8_t rec[13];
  while ((n = ss_poll_points(s, g_out, 64)) != 0) {
    const uint32_t t0 = check_start();
    for (i = 0; i < n; ++i) {
      put_u32(rec, float_bits(g_out[i].p.x_mm));
      put_u32(rec + 4, float_bits(g_out[i].p.y_mm));
      put_u32(rec + 8, float_bits(g_out[i].p.z_mm));
      rec[12] = g_out[i].steep;
      *crc = crc_add(*crc, rec, 13);
      *steep += g_out[i].steep;
    }
    check_stop(t0);
    *polled += n;
  }
}

static void drain(ss_instance* s, scan_result* r) {
  size_t len;
  uint64_t steep = 0;
  poll_points(s, &r->crc_points, &r->polled, &steep);
  while (ss_poll_frame(s, g_frame, sizeof g_frame, &len) == SS_OK) {
    const uint32_t t0 = check_start();
    r->crc_frames = crc_add(r->crc_frames, g_frame, (unsigned)len);
    check_stop(t0);
    r->frame_bytes += len;
    ++r->frames;
  }
}

/* The feature instance's points. */
static void drain_feature(ss_instance* s, scan_result* r) { poll_points(s, &r->crc_feature, &r->feature_kept, &r->feature_points); }

/* Paper 002's feature mode (SS_MODE_FEATURE) on one sensor's profiles: one line ring, line stride
 * up to 2, the profile's points a line; the reach given (scan_c's noise is a sawtooth). It runs
 * after the octree pass, in the same arena: a 1 MiB part holds one instance or the other. */
static ss_instance* feature_init(scan_result* r) {
  ss_config cfg;
  ss_budget bud;
  ss_instance* s;
  ss_default_config(&cfg);
  scan_budget(&bud);
  cfg.mode = SS_MODE_FEATURE;
  cfg.target_keep = 0.15f;
  cfg.feature_reach_mm = 2.0f;
  bud.max_scanline = SCAN_C_POINTS;
  bud.window_points = 4096; /* half the default window: the line rings take the room */
  bud.live_cells = 256;
  bud.output_points = bud.window_points + bud.feature_rings * (3u * bud.feature_line_stride + 1u) * bud.max_scanline +
                      bud.max_scanline;
  r->feature_bytes = ss_required_bytes(&cfg, &bud);
  if (r->feature_bytes == 0 || r->feature_bytes > sizeof g_arena) return 0;
  return ss_init(g_arena, sizeof g_arena, &cfg, &bud, &s) == SS_OK ? s : 0;
}

static void drain_seam(ss_seam* sm, ss_instance* s, scan_result* r) {
  size_t n, i;
  uint8_t rec[34];
  while ((n = ss_seam_poll(sm, g_vertex, 8)) != 0) {
    for (i = 0; i < n; ++i) {
      const ss_seam_vertex* v = &g_vertex[i];
      const uint32_t t0 = check_start();
      rec[0] = (uint8_t)v->side;
      rec[1] = v->events;
      put_u32(rec + 2, float_bits((float)v->travel_mm));
      put_u32(rec + 6, float_bits(v->root[0]));
      put_u32(rec + 10, float_bits(v->root[1]));
      put_u32(rec + 14, float_bits(v->root[2]));
      put_u32(rec + 18, float_bits(v->leg_flange_mm));
      put_u32(rec + 22, float_bits(v->leg_web_mm));
      put_u32(rec + 26, float_bits(v->dir[1]));
      put_u32(rec + 30, float_bits(v->quality));
      r->crc_seam = crc_add(r->crc_seam, rec, 34);
      check_stop(t0);
      (void)ss_send_seam(s, v); /* to the robot with the cloud's frames */
    }
    r->seam_vertices += n;
  }
}

static void account(uint64_t d, uint64_t* total, uint64_t* max) {
  *total += d;
  if (d > *max) *max = d;
}

int scan_run(scan_result* r) { return scan_run_timed(r, 0); }

/* The third pass: the octree scan of the first through the two-core ABI (seamstream_split.h), in
 * the arena the feature pass is done with. One core here (QEMU's board has one), so the loop plays
 * both: core 0's ss_split_push, then core 1's ss_split_step and its polls; the points must be the
 * first pass's, bit for bit (its frames differ: the first pass's carry the seam's vertices too;
 * tests/c/split_test.c compares frames byte for byte). Timed apart: the hand-over on core 0 (ss_split_push) and
 * core 1's step with its polls (the first pass's ss_push with its polls, plus taking the entry). */
static int split_pass(scan_result* r, scan_cost* c) {
  ss_config cfg;
  ss_budget bud;
  ss_split_budget sb;
  ss_split* sp;
  ss_scanline_header h = {0, 0, 0, 0.0, 0};
  scan_result o = {0};
  unsigned k;
  ss_status e;
  ss_default_config(&cfg);
  scan_budget(&bud);
  cfg.frames = 1;
  cfg.frame_bytes = 1024;
  ss_split_default_budget(&bud, &sb);
  if (ss_split_required_bytes(&cfg, &bud, &sb) > sizeof g_arena) return 18;
  if (ss_split_init(g_arena, sizeof g_arena, &cfg, &bud, &sb, &sp) != SS_OK) return 19;
  if (ss_set_frame_coding(ss_split_instance(sp), SS_FRAME_PACKED) != SS_OK) return 20;
  for (k = 0; k <= SCAN_PROFILES; ++k) {
    stage_clock t0 = stage_start(c);
    if (k < SCAN_PROFILES) {
      scan_c_profile(k, g_line);
      h.sequence = k;
      h.travel_mm = 0.25 * k;
      h.timestamp_ns = 1000000ull * k;
      t0 = stage_start(c);
      e = ss_split_push(sp, &h, g_line, SCAN_C_POINTS);
    } else {
      e = ss_split_flush(sp);
    }
    if (c) account(stage_ticks(c, t0), &c->split_push_total, &c->split_push_max);
    if (e != SS_OK) return 21; /* a ring of 4 lines, stepped after every push: never full */
    t0 = stage_start(c);
    while ((e = ss_split_step(sp)) == SS_ERR_OUTPUT_FULL) drain(ss_split_instance(sp), &o);
    if (e != SS_OK) return 22;
    drain(ss_split_instance(sp), &o);
    if (c && k < SCAN_PROFILES) account(stage_ticks(c, t0), &c->split_step_total, &c->split_step_max);
  }
  if (o.polled != r->polled) return 23;
  if (o.crc_points != r->crc_points) return 24;
  return 0;
}

/* The fourth and fifth passes: the first pass's configuration with a target of 15% (frames on,
 * packed; no seam vertices sent), flat_stream off and then on (C ABI 0.8), in the same arena: the
 * points kept, a CRC-32C over them, the most points stored after a profile of the scan's second
 * half, and with it on the points not stored. Built without flat_stream, ss_init must refuse it
 * (SS_ERR_ARGUMENT) and the fifth pass ends there. */
static int target_pass(scan_result* r, scan_cost* c, int flat) {
  ss_config cfg;
  ss_budget bud;
  ss_instance* s;
  ss_stats st;
  ss_scanline_header h = {0, 0, 0, 0.0, 0};
  scan_result o = {0};
  uint64_t late = 0;
  unsigned k;
  ss_status e;
  ss_default_config(&cfg);
  scan_budget(&bud);
  cfg.frames = 1;
  cfg.frame_bytes = 1024;
  cfg.target_keep = 0.15f;
  cfg.flat_stream = flat;
  if (flat && !r->flat_built) return ss_init(g_arena, sizeof g_arena, &cfg, &bud, &s) == SS_ERR_ARGUMENT ? 0 : 25;
  if (ss_required_bytes(&cfg, &bud) > sizeof g_arena) return 26;
  if (ss_init(g_arena, sizeof g_arena, &cfg, &bud, &s) != SS_OK) return 27;
  if (ss_set_frame_coding(s, SS_FRAME_PACKED) != SS_OK) return 28;
  for (k = 0; k <= SCAN_PROFILES; ++k) {
    const stage_clock t0 = stage_start(c);
    if (k < SCAN_PROFILES) {
      scan_c_profile(k, g_line);
      h.sequence = k;
      h.travel_mm = 0.25 * k;
      h.timestamp_ns = 1000000ull * k;
      while ((e = ss_push(s, &h, g_line, SCAN_C_POINTS)) == SS_ERR_OUTPUT_FULL) drain(s, &o);
    } else {
      while ((e = ss_flush(s)) == SS_ERR_OUTPUT_FULL) drain(s, &o);
    }
    if (e != SS_OK) return 29;
    drain(s, &o);
    if (c && k < SCAN_PROFILES)
      account(stage_ticks(c, t0), flat ? &c->flat_total : &c->target_total, flat ? &c->flat_max : &c->target_max);
    ss_get_stats(s, &st); /* untimed */
    if (k >= SCAN_PROFILES / 2 && k < SCAN_PROFILES && st.live_points > late) late = st.live_points;
  }
  if (st.points_in != st.kept_flat + st.kept_steep + st.represented + st.rejected_nonfinite + st.rejected_outside +
                          st.rejected_late + st.rejected_budget ||
      o.polled != st.kept_flat + st.kept_steep || st.thinned_points > st.represented || (flat != 0) != (st.thinned_points != 0))
    return 30;
  if (flat) {
    r->flat_kept = o.polled;
    r->crc_flat = o.crc_points;
    r->flat_thinned = st.thinned_points;
    r->stored_late_on = late;
  } else {
    r->target_kept = o.polled;
    r->crc_target = o.crc_points;
    r->stored_late_off = late;
  }
  return 0;
}

static void on_filtered(void* ctx, const ss_scanline_header* h, const ss_point* p, size_t n) {
  scan_result* r = (scan_result*)ctx;
  size_t i;
  uint8_t rec[12];
  const uint32_t t0 = check_start();
  (void)h;
  for (i = 0; i < n; ++i) {
    put_u32(rec, float_bits(p[i].x_mm));
    put_u32(rec + 4, float_bits(p[i].y_mm));
    put_u32(rec + 8, float_bits(p[i].z_mm));
    r->crc_filter = crc_add(r->crc_filter, rec, 12);
  }
  check_stop(t0);
  r->filtered += n;
}

int scan_run_timed(scan_result* r, scan_cost* c) {
  ss_config cfg;
  ss_budget bud;
  ss_instance* s;
  ss_stats st;
  ss_scanline_header h = {0, 0, 0, 0.0, 0};
  unsigned k;
  ss_status e;
  ss_seam_config sc;
  ss_seam* sm;
  ss_filter_config fc;
  ss_filter* flt;
  ss_filter_stats fst;
  ss_instance* fs;
  *r = (scan_result){0};
  g_cost = c;
  g_check_ticks = 0;
  ss_seam_default_config(&sc);
  sc.max_points = SCAN_C_POINTS;
  sc.capacity = 48;
  sc.queue = 8;
  if (ss_seam_required_bytes(&sc) > sizeof g_seam_arena) return r->status = 6;
  if (ss_seam_create(g_seam_arena, sizeof g_seam_arena, &sc, &sm) != SS_OK) return r->status = 7;
  ss_filter_default_config(&fc);
  fc.sor_k = 8;
  fc.sor_mult = 1.0f;
  fc.max_scanline = SCAN_C_POINTS;
  if (ss_filter_required_bytes(&fc) > sizeof g_filter_arena) return r->status = 10;
  if (ss_filter_init(g_filter_arena, sizeof g_filter_arena, &fc, on_filtered, r, &flt) != SS_OK) return r->status = 11;
  ss_default_config(&cfg);
  scan_budget(&bud);
  cfg.frames = 1;
  cfg.frame_bytes = 1024;
  if (ss_required_bytes(&cfg, &bud) > sizeof g_arena) return r->status = 1;
  if (ss_init(g_arena, sizeof g_arena, &cfg, &bud, &s) != SS_OK) return r->status = 2;
  if (ss_set_frame_coding(s, SS_FRAME_PACKED) != SS_OK) return r->status = 9; /* the range coder, bit for bit */
  for (k = 0; k < SCAN_PROFILES; ++k) {
    scan_c_profile(k, g_line);
    h.sequence = k;
    h.travel_mm = 0.25 * k;
    h.timestamp_ns = 1000000ull * k;
    {
      stage_clock t0 = stage_start(c);
      if (ss_seam_push_line(sm, &h, g_line, SCAN_C_POINTS) != SS_OK) return r->status = 8;
      drain_seam(sm, s, r);
      if (c) account(stage_ticks(c, t0), &c->seam_total, &c->seam_max);
      t0 = stage_start(c);
      while ((e = ss_push(s, &h, g_line, SCAN_C_POINTS)) == SS_ERR_OUTPUT_FULL) drain(s, r);
      if (e != SS_OK) return r->status = 3;
      drain(s, r);
      if (c) {
        account(stage_ticks(c, t0), &c->core_total, &c->core_max);
        ++c->profiles;
      }
      t0 = stage_start(c);
      if (ss_filter_push(flt, &h, g_line, SCAN_C_POINTS) != SS_OK) return r->status = 12;
      if (c) account(stage_ticks(c, t0), &c->filter_total, &c->filter_max);

    }
  }
  (void)ss_seam_finish(sm);
  drain_seam(sm, s, r);
  (void)ss_filter_flush(flt);
  ss_filter_get_stats(flt, &fst);
  r->outliers = fst.outliers;
  if (fst.in != fst.out + fst.outside + fst.outliers || fst.out != r->filtered) return r->status = 13;
  while ((e = ss_flush(s)) == SS_ERR_OUTPUT_FULL) drain(s, r);
  if (e != SS_OK) return r->status = 4;
  drain(s, r);
  ss_get_stats(s, &st);
  r->points_in = st.points_in;
  r->kept = st.kept_flat + st.kept_steep;
  r->represented = st.represented;
  r->rejected = st.rejected_nonfinite + st.rejected_outside + st.rejected_late + st.rejected_budget;
  r->balanced = r->points_in == r->kept + r->represented + r->rejected && r->polled == r->kept;
  if (!r->balanced) return r->status = 5;
  /* The second pass: the feature mode, in the arena the octree instance is done with. */
  if ((fs = feature_init(r)) == 0) return r->status = 14;
  for (k = 0; k < SCAN_PROFILES; ++k) {
    stage_clock t0;
    scan_c_profile(k, g_line);
    h.sequence = k;
    h.travel_mm = 0.25 * k;
    h.timestamp_ns = 1000000ull * k;
    t0 = stage_start(c);
    if (ss_push(fs, &h, g_line, SCAN_C_POINTS) != SS_OK) return r->status = 15;
    drain_feature(fs, r);
    if (c) account(stage_ticks(c, t0), &c->feature_total, &c->feature_max);
  }
  if (ss_flush(fs) != SS_OK) return r->status = 16;
  drain_feature(fs, r);
  ss_get_stats(fs, &st);
  if (st.points_in != st.kept_flat + st.kept_steep + st.represented + st.rejected_nonfinite + st.rejected_outside +
                          st.rejected_late + st.rejected_budget ||
      r->feature_kept != st.kept_flat + st.kept_steep || r->feature_points != st.kept_steep)
    return r->status = 17;
  {
    const int split_status = split_pass(r, c);
    if (split_status != 0) return r->status = split_status;
  }
  r->flat_built = (uint32_t)ss_flat_stream_built();
  {
    int pass_status = target_pass(r, c, 0);
    if (pass_status == 0) pass_status = target_pass(r, c, 1);
    if (pass_status != 0) return r->status = pass_status;
  }
  if (c) c->check_total = g_check_ticks;
  return 0;
}

/* No printf on bare metal: a small writer of decimal and hex fields. */
static unsigned put_str(char* o, unsigned at, unsigned cap, const char* s) {
  while (*s && at + 1 < cap) o[at++] = *s++;
  o[at] = 0;
  return at;
}
static unsigned put_dec(char* o, unsigned at, unsigned cap, uint64_t v) {
  char t[24];
  int n = 0;
  do {
    t[n++] = (char)('0' + (int)(v % 10u));
    v /= 10u;
  } while (v);
  while (n && at + 1 < cap) o[at++] = t[--n];
  o[at] = 0;
  return at;
}
static unsigned put_hex(char* o, unsigned at, unsigned cap, uint32_t v) {
  int i;
  for (i = 7; i >= 0 && at + 1 < cap; --i) o[at++] = "0123456789abcdef"[(v >> (4 * i)) & 0xFu];
  o[at] = 0;
  return at;
}

void scan_format(const scan_result* r, char* o, unsigned cap) {
  unsigned a = 0;
  a = put_str(o, a, cap, "points_in=");
  a = put_dec(o, a, cap, r->points_in);
  a = put_str(o, a, cap, " kept=");
  a = put_dec(o, a, cap, r->kept);
  a = put_str(o, a, cap, " represented=");
  a = put_dec(o, a, cap, r->represented);
  a = put_str(o, a, cap, " rejected=");
  a = put_dec(o, a, cap, r->rejected);
  a = put_str(o, a, cap, " frames=");
  a = put_dec(o, a, cap, r->frames);
  a = put_str(o, a, cap, " frame_bytes=");
  a = put_dec(o, a, cap, r->frame_bytes);
  a = put_str(o, a, cap, " crc_points=");
  a = put_hex(o, a, cap, r->crc_points);
  a = put_str(o, a, cap, " crc_frames=");
  a = put_hex(o, a, cap, r->crc_frames);
  a = put_str(o, a, cap, " seam_vertices=");
  a = put_dec(o, a, cap, r->seam_vertices);
  a = put_str(o, a, cap, " crc_seam=");
  a = put_hex(o, a, cap, r->crc_seam);
  a = put_str(o, a, cap, " filtered=");
  a = put_dec(o, a, cap, r->filtered);
  a = put_str(o, a, cap, " outliers=");
  a = put_dec(o, a, cap, r->outliers);
  a = put_str(o, a, cap, " crc_filter=");
  a = put_hex(o, a, cap, r->crc_filter);
  a = put_str(o, a, cap, " feature_kept=");
  a = put_dec(o, a, cap, r->feature_kept);
  a = put_str(o, a, cap, " feature_points=");
  a = put_dec(o, a, cap, r->feature_points);
  a = put_str(o, a, cap, " crc_feature=");
  a = put_hex(o, a, cap, r->crc_feature);
  a = put_str(o, a, cap, " target_kept=");
  a = put_dec(o, a, cap, r->target_kept);
  a = put_str(o, a, cap, " crc_target=");
  a = put_hex(o, a, cap, r->crc_target);
  a = put_str(o, a, cap, " flat_built=");
  a = put_dec(o, a, cap, r->flat_built);
  a = put_str(o, a, cap, " flat_kept=");
  a = put_dec(o, a, cap, r->flat_kept);
  a = put_str(o, a, cap, " flat_thinned=");
  a = put_dec(o, a, cap, r->flat_thinned);
  a = put_str(o, a, cap, " crc_flat=");
  a = put_hex(o, a, cap, r->crc_flat);
  a = put_str(o, a, cap, " stored_late=");
  a = put_dec(o, a, cap, r->stored_late_on);
  a = put_str(o, a, cap, "/");
  a = put_dec(o, a, cap, r->stored_late_off);
  a = put_str(o, a, cap, " balanced=");
  a = put_dec(o, a, cap, r->balanced);
  a = put_str(o, a, cap, " status=");
  a = put_dec(o, a, cap, (uint64_t)r->status);
  (void)put_str(o, a, cap, "\n");
}
