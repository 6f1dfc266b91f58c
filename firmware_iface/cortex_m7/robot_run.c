/* The robot correction's workload (robot_run.h). */
#include "robot_run.h"

#include <math.h>
#include <string.h>

#define ROBOT_VERTICES 200
#define ROBOT_CYCLES 1000
#define ROBOT_LAG 2
#define ROBOT_STEP_MM 0.2

static unsigned char g_mem[32 * 1024] __attribute__((aligned(16)));
static double g_total[ROBOT_CYCLES][3]; /* the total the robot applied after each cycle */

static double seam_y(double x) { return 2.0 + 0.05 * x; }
static double seam_z(double x) { return 1.0 + 0.01 * x; }

static uint32_t elapsed(const robot_cost* c, uint32_t t0) { return (c->now() - t0) & c->wrap_mask; }

static int push_seam(ss_robot* r, robot_cost* c) {
  int i;
  for (i = 0; i < ROBOT_VERTICES; ++i) {
    ss_seam_vertex v;
    uint32_t t0 = 0, dt;
    memset(&v, 0, sizeof v);
    v.side = -1;
    v.joints = 12;
    v.travel_mm = (double)i;
    v.root[0] = (float)i;
    v.root[1] = (float)seam_y((double)i);
    v.root[2] = (float)seam_z((double)i);
    v.dir[2] = 1.0f;
    v.tangent[0] = 0.99874f;
    v.tangent[1] = 0.04994f;
    v.tangent[2] = 0.00999f;
    if (c->now) t0 = c->now();
    if (ss_robot_push_vertex(r, &v) != SS_OK) return 1;
    if (c->now) {
      dt = elapsed(c, t0);
      c->push_total += dt;
      if (dt > c->push_max) c->push_max = dt;
      ++c->pushes;
    }
  }
  return 0;
}

int robot_run(robot_result* res, robot_cost* c) {
  ss_robot_config cfg;
  ss_robot* r = 0;
  double sum2 = 0;
  long samples = 0;
  int n, i;
  memset(res, 0, sizeof *res);
  ss_robot_default_config(&cfg);
  cfg.vertex_capacity = 256;
  cfg.quantum_mm = 1e-4; /* RSI's 4 decimals */
  if (ss_robot_required_bytes(&cfg) > sizeof g_mem) return res->status = 2;
  res->status = (int)ss_robot_init(g_mem, sizeof g_mem, &cfg, &r);
  if (res->status != 0) return res->status;
  if (push_seam(r, c) != 0 || ss_robot_end_of_source(r) != SS_OK) return res->status = 1;
  for (n = 0; n < ROBOT_CYCLES; ++n) {
    double tcp[3];
    const int j = n - 1 - ROBOT_LAG;
    ss_robot_output o;
    uint32_t t0 = 0, dt;
    tcp[0] = ROBOT_STEP_MM * n;
    tcp[1] = 0.0;
    tcp[2] = 0.0;
    if (j >= 0)
      for (i = 0; i < 3; ++i) tcp[i] += g_total[j][i];
    /* RIst as RSI prints it: 4 decimals. */
    for (i = 0; i < 3; ++i) tcp[i] = floor(tcp[i] * 1e4 + 0.5) / 1e4;
    if (tcp[0] >= 20.0 && tcp[0] <= ROBOT_VERTICES - 2) { /* past the first 20 mm, where the seam is */
      const double dy = tcp[1] - seam_y(tcp[0]), dz = tcp[2] - seam_z(tcp[0]);
      const double e = sqrt(dy * dy + dz * dz);
      if (e > res->max_err_mm) res->max_err_mm = e;
      sum2 += e * e;
      ++samples;
    }
    if (c->now) t0 = c->now();
    if (ss_robot_cycle(r, tcp, (uint64_t)n * 4000000u, &o) != SS_OK) return res->status = 1;
    if (c->now) {
      dt = elapsed(c, t0);
      c->cycle_total += dt;
      if (dt > c->cycle_max) c->cycle_max = dt;
      ++c->cycles;
    }
    for (i = 0; i < 3; ++i) g_total[n][i] = (n > 0 ? g_total[n - 1][i] : 0.0) + o.corr_mm[i];
    res->lag = o.lag;
  }
  res->rms_err_mm = samples ? sqrt(sum2 / (double)samples) : 0.0;
  ss_robot_get_stats(r, &res->stats);
  return 0;
}

static char* put_u(char* o, const char* end, const char* name, uint64_t v) {
  char t[21];
  int k = 0;
  while (*name && o < end) *o++ = *name++;
  do {
    t[k++] = (char)('0' + (int)(v % 10u));
    v /= 10u;
  } while (v != 0u);
  while (k > 0 && o < end) *o++ = t[--k];
  return o;
}

char* robot_format(const robot_result* r, char* out, unsigned long cap) {
  char* o = out;
  const char* end = out + cap - 1;
  o = put_u(o, end, "status=", (uint64_t)r->status);
  o = put_u(o, end, " lag=", (uint64_t)(r->lag < 0 ? 99 : r->lag));
  o = put_u(o, end, " cycles=", r->stats.cycles);
  o = put_u(o, end, " tracking=", r->stats.tracking);
  o = put_u(o, end, " held_no_motion=", r->stats.held_no_motion);
  o = put_u(o, end, " held_lag=", r->stats.held_lag);
  o = put_u(o, end, " held_ended=", r->stats.held_ended);
  o = put_u(o, end, " clamped=", r->stats.clamped_step + r->stats.clamped_total);
  o = put_u(o, end, " max_err_nm=", (uint64_t)(r->max_err_mm * 1e6 + 0.5));
  o = put_u(o, end, " rms_err_nm=", (uint64_t)(r->rms_err_mm * 1e6 + 0.5));
  o = put_u(o, end, " largest_um=", (uint64_t)(r->stats.largest_mm * 1e3 + 0.5));
  *o = 0;
  return out;
}
