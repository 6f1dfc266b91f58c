/* The two-core C ABI (seamstream_split.h), in C99 with two POSIX threads playing the two cores:
 * its output (points and frames, byte for byte) equals ss_push's path for the same input, with and
 * without random delays between the threads; a full ring refuses (counted) and loses nothing; no
 * allocation while the two cores run (tests/c/split_alloc.cpp). Exit code 0 = pass. */
#define _POSIX_C_SOURCE 200809L
#include <pthread.h>
#include <sched.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "../../firmware_iface/cortex_m7/scan_c.h"
#include "seamstream/seamstream.h"
#include "seamstream/seamstream_split.h"

/* tests/c/split_alloc.cpp: the allocation counter (tests/alloc_counter.hpp) seen from C; a
 * sanitizer build has none (its runtime interposes malloc itself) and says so. */
#ifdef SPLIT_NO_ALLOC_COUNTER
static void split_alloc_arm(int on) { (void)on; }
static long split_alloc_count(void) { return 0; }
#else
void split_alloc_arm(int on);
long split_alloc_count(void);
#endif

#include "check.h"

#define LINES 240  /* a scan: 240 profiles of 400 points, two sensors alternating */
#define SCANS 2    /* two scans, each ended by a flush */
#define OUT_CAP (4u << 20)

static unsigned char mem[3u << 20] __attribute__((aligned(16)));
static ss_point scan[LINES][SCAN_C_POINTS];

/* Everything polled, serialised field by field (no struct padding): points, then frames as they come. */
typedef struct {
  unsigned char* buf;
  size_t len;
  uint64_t points, frames;
} sink;

static void put(sink* o, const void* p, size_t n) {
  if (o->len + n > OUT_CAP) {
    fprintf(stderr, "output buffer full\n");
    exit(2);
  }
  memcpy(o->buf + o->len, p, n);
  o->len += n;
}

/* Polls every point and frame the instance has (the same calls in both paths). */
static void drain(ss_instance* s, sink* o) {
  ss_out_point pts[64];
  uint8_t frame[2048];
  size_t n, i, len;
  while ((n = ss_poll_points(s, pts, 64)) != 0) {
    for (i = 0; i < n; ++i) {
      put(o, &pts[i].p.x_mm, 4 * sizeof(float));
      put(o, &pts[i].p.tag, sizeof(uint32_t));
      put(o, &pts[i].steep, 1);
    }
    o->points += n;
  }
  while (ss_poll_frame(s, frame, sizeof frame, &len) == SS_OK) {
    put(o, &len, sizeof len);
    put(o, frame, len);
    ++o->frames;
  }
}

static void setup(ss_config* c, ss_budget* b) {
  ss_default_config(c);
  ss_default_budget(b);
  c->frames = 1;
  c->frame_bytes = 1024;
  b->max_scanline = SCAN_C_POINTS;
  b->output_points = b->window_points + b->max_scanline;
  b->output_frames = 64;
}

static void header(unsigned k, ss_scanline_header* h) {
  memset(h, 0, sizeof *h);
  h->sensor_id = k % 2u;
  h->sequence = k;
  h->timestamp_ns = 1000000ull * k;
  h->travel_mm = 0.25 * (double)k;
}

/* The single-core path: ss_push and ss_flush, polling after each call. */
static void reference(sink* o) {
  ss_config c;
  ss_budget b;
  ss_instance* s;
  ss_scanline_header h;
  unsigned scan_i, k;
  setup(&c, &b);
  CHECK(ss_required_bytes(&c, &b) <= sizeof mem);
  CHECK(ss_init(mem, sizeof mem, &c, &b, &s) == SS_OK);
  for (scan_i = 0; scan_i < SCANS; ++scan_i) {
    for (k = 0; k < LINES; ++k) {
      header(k, &h);
      while (ss_push(s, &h, scan[k], SCAN_C_POINTS) == SS_ERR_OUTPUT_FULL) drain(s, o);
      drain(s, o);
    }
    while (ss_flush(s) == SS_ERR_OUTPUT_FULL) drain(s, o);
    drain(s, o);
  }
}

/* The two cores. Core 0 pushes every line and the flushes (retrying while the ring is full); core 1
 * steps until it has taken them all. delay_us > 0: each side sleeps 0..delay_us at random before
 * each call, from its own seed. */
typedef struct {
  ss_split* sp;
  unsigned delay_us;
  unsigned seed;
  pthread_barrier_t* start;
  uint64_t full_retries;
} core0_args;

static void nap(unsigned* seed, unsigned delay_us) {
  struct timespec t;
  unsigned r;
  if (delay_us == 0) return;
  *seed = *seed * 1103515245u + 12345u;
  r = (*seed >> 8) % (delay_us + 1u);
  if (r % 3u == 0) return; /* a third of the calls without a pause */
  t.tv_sec = 0;
  t.tv_nsec = (long)r * 1000L;
  nanosleep(&t, NULL);
}

static double now_s(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static void* core0(void* arg) {
  core0_args* a = (core0_args*)arg;
  ss_scanline_header h;
  unsigned scan_i, k;
  ss_status st;
  pthread_barrier_wait(a->start);
  for (scan_i = 0; scan_i < SCANS; ++scan_i) {
    for (k = 0; k < LINES; ++k) {
      header(k, &h);
      nap(&a->seed, a->delay_us);
      while ((st = ss_split_push(a->sp, &h, scan[k], SCAN_C_POINTS)) == SS_ERR_OUTPUT_FULL) {
        ++a->full_retries;
        sched_yield(); /* back-pressure: the machine is shared */
      }
      if (st != SS_OK) fprintf(stderr, "ss_split_push: %s\n", ss_status_name(st));
    }
    while (ss_split_flush(a->sp) == SS_ERR_OUTPUT_FULL) {
      ++a->full_retries;
      sched_yield();
    }
  }
  return NULL;
}

/* Runs the split with a ring of ring_lines x ring_points; returns the split's counters. */
static void two_cores(sink* o, uint32_t ring_lines, uint32_t ring_points, unsigned delay_us, unsigned seed,
                      long* allocs, ss_split_stats* stats) {
  ss_config c;
  ss_budget b;
  ss_split_budget sb;
  ss_split* sp;
  pthread_t t;
  pthread_barrier_t start;
  core0_args a;
  unsigned seed1 = seed ^ 0x9e3779b9u;
  const uint64_t want = (uint64_t)SCANS * (LINES + 1u);
  uint64_t done = 0;
  double last;
  ss_status st;
  setup(&c, &b);
  sb.ring_lines = ring_lines;
  sb.ring_points = ring_points;
  CHECK(ss_split_required_bytes(&c, &b, &sb) > 0 && ss_split_required_bytes(&c, &b, &sb) <= sizeof mem);
  CHECK(ss_split_init(mem, sizeof mem, &c, &b, &sb, &sp) == SS_OK);
  a.sp = sp;
  a.delay_us = delay_us;
  a.seed = seed;
  a.start = &start;
  a.full_retries = 0;
  pthread_barrier_init(&start, NULL, 2);
  if (pthread_create(&t, NULL, core0, &a) != 0) {
    fprintf(stderr, "pthread_create failed\n");
    exit(2);
  }
  split_alloc_arm(1);
  pthread_barrier_wait(&start);
  last = now_s();
  while (done < want) {
    nap(&seed1, delay_us);
    st = ss_split_step(sp);
    if (st == SS_OK) {
      ++done;
      last = now_s();
    } else {
      CHECK(st == SS_ERR_EMPTY || st == SS_ERR_OUTPUT_FULL);
      if (now_s() - last > 20.0) { /* an entry lost on the way: say so rather than wait for ever */
        fprintf(stderr, "core 1: no entry for 20 s, %llu of %llu taken\n", (unsigned long long)done,
                (unsigned long long)want);
        exit(1);
      }
    }
    drain(ss_split_instance(sp), o);
  }
  pthread_join(t, NULL);
  split_alloc_arm(0);
  *allocs = split_alloc_count();
  pthread_barrier_destroy(&start);
  ss_split_get_stats(sp, stats);
  CHECK(stats->ring_full == a.full_retries);
  CHECK(ss_split_step(sp) == SS_ERR_EMPTY);
}

static int same(const sink* a, const sink* b) { return a->len == b->len && memcmp(a->buf, b->buf, a->len) == 0; }

static void equal_output(const sink* ref) {
  static const struct {
    uint32_t lines, points;
    unsigned delay_us;
  } runs[] = {
      {4, 4 * SCAN_C_POINTS, 0},  /* the default ring */
      {64, 64 * SCAN_C_POINTS, 0}, /* a deep ring */
      {4, 4 * SCAN_C_POINTS, 40}, /* random delays on both sides */
      {2, SCAN_C_POINTS, 20},     /* one line's points: full almost always */
  };
  sink got;
  unsigned r;
  long allocs;
  ss_split_stats st;
  got.buf = (unsigned char*)malloc(OUT_CAP);
  for (r = 0; r < sizeof runs / sizeof runs[0]; ++r) {
    got.len = 0;
    got.points = got.frames = 0;
    two_cores(&got, runs[r].lines, runs[r].points, runs[r].delay_us, 1234u + r, &allocs, &st);
    if (!same(&got, ref))
      fprintf(stderr, "run %u: %zu bytes (%llu points, %llu frames) against ss_push's %zu (%llu, %llu)\n", r, got.len,
              (unsigned long long)got.points, (unsigned long long)got.frames, ref->len, (unsigned long long)ref->points,
              (unsigned long long)ref->frames);
    CHECK(same(&got, ref));
    CHECK(allocs == 0);
    CHECK(st.lines_in == (uint64_t)SCANS * LINES && st.lines_stepped == st.lines_in);
    CHECK(st.points_in == (uint64_t)SCANS * LINES * SCAN_C_POINTS);
    CHECK(st.flushes_in == SCANS && st.flushes_stepped == SCANS);
    CHECK(st.lines_refused == 0 && st.points_refused == 0);
    printf("run %u: ring %u lines / %u points, delay %u us: %llu refusals of a full ring, %llu points, %llu frames, "
           "%ld allocations\n",
           r, runs[r].lines, runs[r].points, runs[r].delay_us, (unsigned long long)st.ring_full,
           (unsigned long long)got.points, (unsigned long long)got.frames, allocs);
    if (r == 3) CHECK(st.ring_full > 0); /* a one-line pool behind a slower core 1 */
  }
  free(got.buf);
}

/* A full ring, on one thread: refused and counted, nothing taken; taken once core 1 has stepped. */
static void full_ring(void) {
  ss_config c;
  ss_budget b;
  ss_split_budget sb;
  ss_split* sp;
  ss_scanline_header h;
  ss_split_stats st;
  setup(&c, &b);
  sb.ring_lines = 3;
  sb.ring_points = 2 * SCAN_C_POINTS;
  CHECK(ss_split_init(mem, sizeof mem, &c, &b, &sb, &sp) == SS_OK);
  header(0, &h);
  CHECK(ss_split_push(sp, &h, scan[0], SCAN_C_POINTS) == SS_OK);
  header(1, &h);
  CHECK(ss_split_push(sp, &h, scan[1], SCAN_C_POINTS) == SS_OK);
  header(2, &h);
  CHECK(ss_split_push(sp, &h, scan[2], SCAN_C_POINTS) == SS_ERR_OUTPUT_FULL); /* the points' pool */
  CHECK(ss_split_flush(sp) == SS_OK);                                           /* no points: the third entry */
  CHECK(ss_split_flush(sp) == SS_ERR_OUTPUT_FULL);                              /* the entries */
  ss_split_get_stats(sp, &st);
  CHECK(st.ring_full == 2 && st.lines_in == 2 && st.points_in == 2 * SCAN_C_POINTS && st.flushes_in == 1);
  CHECK(st.lines_stepped == 0);
  CHECK(ss_split_step(sp) == SS_OK); /* line 0 */
  CHECK(ss_split_push(sp, &h, scan[2], SCAN_C_POINTS) == SS_OK);
  CHECK(ss_split_step(sp) == SS_OK); /* line 1 */
  CHECK(ss_split_step(sp) == SS_OK); /* the flush */
  CHECK(ss_split_step(sp) == SS_OK); /* line 2 */
  CHECK(ss_split_step(sp) == SS_ERR_EMPTY);
  ss_split_get_stats(sp, &st);
  CHECK(st.lines_stepped == 3 && st.flushes_stepped == 1 && st.ring_full == 2);
  {
    ss_stats core;
    ss_get_stats(ss_split_instance(sp), &core);
    CHECK(core.scanlines == 3 && core.points_in == 3 * SCAN_C_POINTS);
  }
}

/* Core 1 not polling: its step is refused with the entry kept (counted), the ring backs up to core
 * 0, and once core 1 polls every point comes out. */
static void instance_full(const sink* ref) {
  ss_config c;
  ss_budget b;
  ss_split_budget sb;
  ss_split* sp;
  ss_scanline_header h;
  ss_split_stats st;
  sink got;
  unsigned k = 0, refused = 0, scan_i;
  setup(&c, &b);
  c.frames = 0;
  sb.ring_lines = 4;
  sb.ring_points = 4 * SCAN_C_POINTS;
  CHECK(ss_split_init(mem, sizeof mem, &c, &b, &sb, &sp) == SS_OK);
  got.buf = (unsigned char*)malloc(OUT_CAP);
  got.len = 0;
  got.points = got.frames = 0;
  for (scan_i = 0; scan_i < SCANS; ++scan_i) {
    for (k = 0; k < LINES; ++k) {
      header(k, &h);
      while (ss_split_push(sp, &h, scan[k], SCAN_C_POINTS) == SS_ERR_OUTPUT_FULL) {
        ss_status s = ss_split_step(sp);
        if (s == SS_ERR_OUTPUT_FULL) {
          ++refused;
          drain(ss_split_instance(sp), &got); /* only when refused */
        }
      }
    }
    while (ss_split_flush(sp) == SS_ERR_OUTPUT_FULL)
      if (ss_split_step(sp) == SS_ERR_OUTPUT_FULL) drain(ss_split_instance(sp), &got);
  }
  for (;;) {
    ss_status s = ss_split_step(sp);
    if (s == SS_ERR_EMPTY) break;
    if (s == SS_ERR_OUTPUT_FULL) {
      ++refused;
      drain(ss_split_instance(sp), &got);
    }
  }
  drain(ss_split_instance(sp), &got);
  ss_split_get_stats(sp, &st);
  CHECK(refused > 0 && st.step_output_full >= refused);
  CHECK(st.lines_stepped == (uint64_t)SCANS * LINES && st.flushes_stepped == SCANS);
  CHECK(got.points == ref->points); /* the same points as ss_push's path: none lost */
  printf("instance full: %u refused steps, %llu points (ss_push: %llu)\n", refused, (unsigned long long)got.points,
         (unsigned long long)ref->points);
  free(got.buf);
}

static void bad_arguments(void) {
  ss_config c;
  ss_budget b;
  ss_split_budget sb;
  ss_split* sp;
  ss_scanline_header h;
  ss_split_stats st;
  size_t need;
  setup(&c, &b);
  ss_split_default_budget(&b, &sb);
  CHECK(sb.ring_lines == 4 && sb.ring_points == 4 * SCAN_C_POINTS);
  need = ss_split_required_bytes(&c, &b, &sb);
  CHECK(need > ss_required_bytes(&c, &b) + 4 * SCAN_C_POINTS * sizeof(ss_point));
  CHECK(ss_split_required_bytes(NULL, &b, &sb) == 0 && ss_split_required_bytes(&c, NULL, &sb) == 0 &&
        ss_split_required_bytes(&c, &b, NULL) == 0);
  sb.ring_points = SCAN_C_POINTS - 1; /* below max_scanline */
  CHECK(ss_split_required_bytes(&c, &b, &sb) == 0);
  CHECK(ss_split_init(mem, sizeof mem, &c, &b, &sb, &sp) == SS_ERR_ARGUMENT);
  sb.ring_points = SCAN_C_POINTS;
  sb.ring_lines = 0;
  CHECK(ss_split_required_bytes(&c, &b, &sb) == 0);
  sb.ring_lines = 65537;
  CHECK(ss_split_required_bytes(&c, &b, &sb) == 0);
  sb.ring_lines = 2;
  b.output_points = 1; /* an invalid instance budget */
  CHECK(ss_split_required_bytes(&c, &b, &sb) == 0);
  b.output_points = b.window_points + b.max_scanline;
  need = ss_split_required_bytes(&c, &b, &sb);
  /* flat_stream (0.8) through ss_init: its hint table counted, a bad slack refused. */
  {
    const size_t inst_off = ss_required_bytes(&c, &b);
    c.flat_stream = 1;
    if (ss_flat_stream_built()) {
      CHECK(ss_required_bytes(&c, &b) > inst_off);
      CHECK(ss_split_required_bytes(&c, &b, &sb) == need + (ss_required_bytes(&c, &b) - inst_off));
      c.flat_stream_slack = 0.0f;
    }
  }
  CHECK(ss_split_required_bytes(&c, &b, &sb) == 0); /* a slack of 0, or not built */
  CHECK(ss_split_init(mem, sizeof mem, &c, &b, &sb, &sp) == SS_ERR_ARGUMENT);
  setup(&c, &b);
  b.output_points = b.window_points + b.max_scanline;
  CHECK(ss_split_required_bytes(&c, &b, &sb) == need);
  CHECK(ss_split_init(mem + 8, sizeof mem - 8, &c, &b, &sb, &sp) == SS_ERR_MISALIGNED);
  CHECK(ss_split_init(mem, need - 16, &c, &b, &sb, &sp) == SS_ERR_TOO_SMALL);
  CHECK(ss_split_init(mem, need, &c, &b, &sb, &sp) == SS_OK);
  CHECK(ss_split_push(NULL, &h, scan[0], 1) == SS_ERR_STATE && ss_split_step(NULL) == SS_ERR_STATE &&
        ss_split_flush(NULL) == SS_ERR_STATE && ss_split_instance(NULL) == NULL);
  header(0, &h);
  CHECK(ss_split_push(sp, NULL, scan[0], 1) == SS_ERR_ARGUMENT);
  CHECK(ss_split_push(sp, &h, NULL, 5) == SS_ERR_ARGUMENT);
  CHECK(ss_split_push(sp, &h, &scan[0][0], SCAN_C_POINTS + 1) == SS_ERR_ARGUMENT); /* over ring_points */
  ss_split_get_stats(sp, &st);
  CHECK(st.lines_refused == 2 && st.points_refused == 5 + SCAN_C_POINTS + 1 && st.lines_in == 0 && st.ring_full == 0);
  CHECK(ss_split_step(sp) == SS_ERR_EMPTY);
}

int main(void) {
  sink ref;
  unsigned k;
  for (k = 0; k < LINES; ++k) scan_c_profile(k, scan[k]);
  CHECK(strcmp(ss_version(), "seamstream C ABI 0.8.0") == 0 && SS_VERSION_MINOR == 8);
  ref.buf = (unsigned char*)malloc(OUT_CAP);
  ref.len = 0;
  ref.points = ref.frames = 0;
  reference(&ref);
  printf("ss_push: %llu points, %llu frames, %zu bytes\n", (unsigned long long)ref.points,
         (unsigned long long)ref.frames, ref.len);
  CHECK(ref.points > 1000 && ref.frames > 10);
#ifdef SPLIT_NO_ALLOC_COUNTER
  printf("allocations not counted (sanitizer build: no allocation counter)\n");
#endif
  equal_output(&ref);
  full_ring();
  instance_full(&ref);
  bad_arguments();
  free(ref.buf);
  if (failures) fprintf(stderr, "%d check(s) failed\n", failures);
  else printf("split C ABI: all checks passed\n");
  return failures ? 1 : 0;
}
